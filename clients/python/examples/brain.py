"""A robot's brain in Python: `python examples/brain.py RUN_ID ROBOT_ID`.

Joins run RUN_ID as robot ROBOT_ID (a slot of the scenario no Rust agent takes: start the world
and the other agents by hand, `dcmrta world` / `dcmrta agent`, docs/clients.md) and drives until
the episode ends. The brain is deliberately small and deterministic (the same snapshots give the
same answers, so a lockstep run with it is reproducible):

- allocation: claim the open task whose origin is nearest in a straight line among those no
  other robot claims; keep a claim while its task is open; keep claiming a booked task (the
  world releases a booked task its robot stops claiming);
- navigation: A* on the map's cells (8-connected, no corner cutting) from the robot's cell to its
  goal's, followed cell centre by cell centre, slowing down on the last stretch and behind a robot
  close ahead. It does no ORCA of its own: the Rust robots around it avoid it.

At the end it prints one JSON line: why it stopped, ticks answered, tasks delivered.
"""

import argparse
import heapq
import json
import math
import os
import signal
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from dcmrta_client import Answer, Robot  # noqa: E402
from dcmrta_client.robot import IDLE, NO_TASK, TO_DELIVERY, TO_PICKUP  # noqa: E402

# Replan the path every this many ticks even when the goal stays (robots get pushed off it).
REPLAN_TICKS = 20
# A waypoint counts as reached this close; metres.
WAYPOINT_REACHED_M = 0.15


class Grid:
    """The map of the run's view: blocked cells, and A* between cells."""

    def __init__(self, view: dict):
        m = view["map"]
        self.w, self.h, self.cell = m["width"], m["height"], m["cell_size_m"]
        self.blocked = [[ch == "@" for ch in row] for row in m["rows"]]

    def cell_of(self, p):
        return (
            min(self.w - 1, max(0, int(p[0] / self.cell))),
            min(self.h - 1, max(0, int(p[1] / self.cell))),
        )

    def centre(self, c):
        return ((c[0] + 0.5) * self.cell, (c[1] + 0.5) * self.cell)

    def free(self, c):
        return 0 <= c[0] < self.w and 0 <= c[1] < self.h and not self.blocked[c[1]][c[0]]

    def path(self, start, goal):
        """Cells from `start` to `goal` (both included), or [] when there is no way."""
        if start == goal:
            return [goal]
        open_heap = [(0.0, 0, start)]
        came = {start: None}
        cost = {start: 0.0}
        order = 0
        while open_heap:
            _, _, c = heapq.heappop(open_heap)
            if c == goal:
                out = []
                while c is not None:
                    out.append(c)
                    c = came[c]
                return out[::-1]
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    if dx == 0 and dy == 0:
                        continue
                    n = (c[0] + dx, c[1] + dy)
                    if not self.free(n):
                        continue
                    # No corner cutting: both orthogonal neighbours of a diagonal step are free.
                    if dx and dy and not (self.free((c[0] + dx, c[1])) and self.free((c[0], c[1] + dy))):
                        continue
                    g = cost[c] + (math.sqrt(2.0) if dx and dy else 1.0)
                    if g < cost.get(n, math.inf):
                        cost[n], came[n] = g, c
                        hx, hy = abs(n[0] - goal[0]), abs(n[1] - goal[1])
                        h = max(hx, hy) + (math.sqrt(2.0) - 1.0) * min(hx, hy)
                        order += 1
                        heapq.heappush(open_heap, (g + h, order, n))
        return []


class NearestBrain:
    """Claims the nearest unclaimed open task and drives to it on an A* path."""

    def __init__(self, view: dict):
        self.grid = Grid(view)
        self.vmax = float(view["max_speed_mps"])
        self.dt = float(view["dt_s"])
        self.radius = float(view["radius_m"])
        self.tasks = view["tasks"]
        self.claim = NO_TASK
        self.goal = None
        self.waypoints = []
        self.planned_at = -REPLAN_TICKS
        self.ticks = 0
        self.delivered = 0
        self.last_task = NO_TASK
        self.last_status = IDLE

    def choose(self, s, me) -> int:
        """The task to claim: the booked one, the claimed one while open, else the nearest
        open one no other robot claims."""
        booked = int(s.bodies["task_id"][me])
        if booked != NO_TASK:
            return booked
        open_ids = [int(t.id) for t in s.tasks]
        if self.claim in open_ids:
            return self.claim
        others = {
            int(s.bodies["claim_task"][r])
            for r in range(s.n_bodies)
            if r != me and int(s.status[r]) in (IDLE, TO_PICKUP, TO_DELIVERY)
        }
        pos = s.positions[me]
        best, best_d = NO_TASK, math.inf
        for t in open_ids:
            if t in others:
                continue
            o = self.tasks[t]
            d = math.hypot(o[0] - pos[0], o[1] - pos[1])
            if d < best_d:
                best, best_d = t, d
        return best

    def __call__(self, s, me) -> Answer:
        self.ticks += 1
        status = int(s.status[me])
        booked = int(s.bodies["task_id"][me])
        # A carried task leaves the robot only by its delivery.
        if self.last_status == TO_DELIVERY and (status != TO_DELIVERY or booked != self.last_task):
            self.delivered += 1
        self.last_task, self.last_status = booked, status
        self.claim = self.choose(s, me)
        pos = (float(s.positions[me][0]), float(s.positions[me][1]))
        if self.claim == NO_TASK:
            self.goal = None
            return Answer()
        t = self.tasks[self.claim]
        goal = (t[2], t[3]) if status == TO_DELIVERY else (t[0], t[1])
        if goal != self.goal or s.tick - self.planned_at >= REPLAN_TICKS:
            cells = self.grid.path(self.grid.cell_of(pos), self.grid.cell_of(goal))
            self.waypoints = [self.grid.centre(c) for c in cells[1:-1]] + [goal]
            self.goal, self.planned_at = goal, s.tick
        while len(self.waypoints) > 1 and math.dist(pos, self.waypoints[0]) < WAYPOINT_REACHED_M:
            self.waypoints.pop(0)
        target = self.waypoints[0] if self.waypoints else goal
        dx, dy = target[0] - pos[0], target[1] - pos[1]
        d = math.hypot(dx, dy)
        remaining = d + sum(math.dist(a, b) for a, b in zip(self.waypoints, self.waypoints[1:]))
        speed = min(self.vmax, 0.8 * remaining / self.dt)
        # Slow down behind a robot close ahead; the others' ORCA makes way.
        if d > 1e-6:
            ux, uy = dx / d, dy / d
            for r in range(s.n_bodies):
                if r == me:
                    continue
                ox, oy = s.positions[r][0] - pos[0], s.positions[r][1] - pos[1]
                gap = math.hypot(ox, oy)
                if gap < 4.0 * self.radius and ox * ux + oy * uy > 0.5 * gap:
                    speed = min(speed, 0.3 * self.vmax)
        else:
            ux = uy = 0.0
        eta = remaining / self.vmax
        return Answer(
            velocity=(ux * speed, uy * speed),
            claim_task=self.claim,
            claim_eta_s=eta if status != TO_DELIVERY else 0.0,
            busy_s=eta,
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_id")
    ap.add_argument("robot_id", type=int)
    a = ap.parse_args()
    # SIGTERM leaves through the normal exit path, so the iceoryx2 node is released.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))
    # The run's services and files appear once its world is up: retry for a while.
    deadline = time.monotonic() + 30.0
    while True:
        try:
            robot = Robot(a.run_id, a.robot_id)
            break
        except Exception as e:  # noqa: BLE001 (iceoryx2 raises its own types)
            if time.monotonic() > deadline:
                print(f"brain: cannot join run {a.run_id}: {e}", file=sys.stderr)
                return 2
            time.sleep(0.2)
    brain = NearestBrain(robot.view)
    why = robot.drive(brain)
    print(json.dumps({"stopped": why, "robot": a.robot_id, "ticks": brain.ticks, "delivered": brain.delivered}))
    return 0 if why == "finished" else 1


if __name__ == "__main__":
    sys.exit(main())
