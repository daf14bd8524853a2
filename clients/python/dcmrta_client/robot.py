"""A robot of a run written in Python: it joins as robot K under the same rules as the Rust
agents (hello, one answer per snapshot, claims settled by the world's claim rule) and drives
with whatever brain the caller gives it. See docs/clients.md, "Joining as a robot"."""

import ctypes
import json
import mmap
import os
import platform
import time
from typing import Callable, Optional

import iceoryx2 as iox

from .layouts import SCHEMA_VERSION, AgentState
from .run import FINISHED, RUNNING, Run, Snapshot, run_space

# `ipc_schema`: "no task", and the body statuses.
NO_TASK = 0xFFFF_FFFF
NO_CELL = 0xFFFF_FFFF
WAITING, IDLE, TO_PICKUP, TO_DELIVERY, FAILED, LEFT = 0, 1, 2, 3, 4, 5
# `ipc_transport::STATE_SHARDS`: robot K publishes on `state-(K mod 16)`.
STATE_SHARDS = 16
# How often a robot not yet admitted repeats its hello; seconds.
HELLO_PERIOD_S = 0.1
# Byte offsets of the tick bell's words (docs/clients.md, "Ticks").
_RINGS_OFFSET, _ANSWERS_OFFSET, _WANT_OFFSET = 64, 128, 192
_SEQ_CST = 5
_SYS_FUTEX = {"x86_64": 202, "aarch64": 98}.get(platform.machine())
_FUTEX_WAIT = 0


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


class TickBell:
    """The run's tick bell: wait on its ring counter with FUTEX_WAIT (where the platform's futex
    number is known) instead of polling. Mapped shared and writable because ctypes takes
    addresses of writable buffers only; nothing here writes to it."""

    def __init__(self, run_id: str):
        path = os.path.join(run_space(), run_id, "tick.bell")
        with open(path, "r+b") as f:
            self._map = mmap.mmap(f.fileno(), 4096, mmap.MAP_SHARED)
        self._rings = ctypes.c_uint32.from_buffer(self._map, _RINGS_OFFSET)
        self._answers = ctypes.c_uint32.from_buffer(self._map, _ANSWERS_OFFSET)
        self._want = ctypes.c_uint32.from_buffer(self._map, _WANT_OFFSET)
        self._libc = ctypes.CDLL(None, use_errno=True)
        # CPython has no atomic add on shared memory; GCC's libatomic has one. Without it the
        # robot's answers go uncounted and the world finds them after a quiet spell (2 ms).
        try:
            # getattr: a name with two leading underscores would be mangled inside the class.
            self._fetch_add = getattr(ctypes.CDLL("libatomic.so.1"), "__atomic_fetch_add_4")
            self._fetch_add.restype = ctypes.c_uint32
            self._fetch_add.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int]
        except OSError:
            self._fetch_add = None

    def counts_answers(self) -> bool:
        """Whether this robot counts its answers on the bell (libatomic was found)."""
        return self._fetch_add is not None

    def answered(self) -> bool:
        """Counts one published answer; True when it reaches the world's mark, so the caller
        sends the `ready` event (what `AgentPorts::send` does in Rust)."""
        if self._fetch_add is None:
            return False
        n = (self._fetch_add(ctypes.addressof(self._answers), 1, _SEQ_CST) + 1) & 0xFFFF_FFFF
        return n == self._want.value

    def rings(self) -> int:
        """Snapshots published so far (read it before looking for a new snapshot)."""
        return int(self._rings.value)

    def wait(self, seen: int, timeout_s: float) -> None:
        """Returns once the ring count differs from `seen`, or after `timeout_s`."""
        if _SYS_FUTEX is None:
            time.sleep(min(timeout_s, 0.0005))
            return
        ts = _Timespec(int(timeout_s), int((timeout_s % 1.0) * 1e9))
        self._libc.syscall(
            ctypes.c_long(_SYS_FUTEX),
            ctypes.c_void_p(ctypes.addressof(self._rings)),
            ctypes.c_int(_FUTEX_WAIT),
            ctypes.c_uint32(seen),
            ctypes.byref(ts),
            None,
            ctypes.c_int(0),
        )


class Answer:
    """What a brain answers for one snapshot."""

    def __init__(
        self,
        velocity=(0.0, 0.0),
        claim_task: int = NO_TASK,
        claim_eta_s: float = 0.0,
        busy_s: float = 0.0,
    ):
        self.velocity = velocity
        self.claim_task = claim_task
        self.claim_eta_s = claim_eta_s
        self.busy_s = busy_s


class Robot:
    """Robot `robot_id` of live run `run_id`, joined through the run's services."""

    def __init__(self, run_id: str, robot_id: int):
        self.run_id = run_id
        self.robot_id = robot_id
        self.run = Run(run_id, node_name=f"py-robot-{robot_id}")
        name = f"dcmrta/{run_id}/state-{robot_id % STATE_SHARDS}"
        service = (
            self.run.node.service_builder(iox.ServiceName.new(name))
            .publish_subscribe(AgentState)
            .open()
        )
        self.publisher = service.publisher_builder().create()
        ready = (
            self.run.node.service_builder(iox.ServiceName.new(f"dcmrta/{run_id}/ready"))
            .event()
            .open()
        )
        self.ready = ready.notifier_builder().default_event_id(iox.EventId.new(0)).create()
        self.bell = TickBell(run_id)
        with open(os.path.join(run_space(), run_id, "view.json"), encoding="utf-8") as f:
            self.view = json.load(f)
        secret = os.environ.get("DCMRTA_RUN_SECRET")
        self.run_token = int(secret, 16) if secret else 0

    def _send(self, tick: int, status: int, digest: int, a: Optional[Answer]) -> None:
        s = AgentState()
        s.schema_version = SCHEMA_VERSION
        s.robot_id = self.robot_id
        s.tick = tick
        s.pid = os.getpid()
        s.status = status
        s.claim_task = NO_TASK
        s.hold_cell = NO_CELL
        s.scenario_digest = digest
        s.run_token = self.run_token
        if a is not None:
            s.cmd_velocity[0], s.cmd_velocity[1] = float(a.velocity[0]), float(a.velocity[1])
            s.claim_task = a.claim_task
            s.claim_eta_s = a.claim_eta_s
            s.busy_s = a.busy_s
        self.publisher.send_copy(s)
        if self.bell.answered():
            self.ready.notify()

    def drive(self, brain: Callable[[Snapshot, int], Answer], world_timeout_s: float = 60.0) -> str:
        """Says hello until admitted, then answers every running snapshot with `brain(snapshot,
        robot_id)` until the episode ends. Returns why it stopped: `finished` or `world gone`."""
        last_hello = 0.0
        last_answered = None
        last_seen = time.monotonic()
        digest = 0
        while True:
            seen = self.bell.rings()
            s = self.run.receive()
            now = time.monotonic()
            if s is not None:
                last_seen = now
                digest = s.scenario_digest
                me = int(s.status[self.robot_id]) if self.robot_id < s.n_bodies else WAITING
                if s.episode == FINISHED:
                    return "finished"
                if s.episode == RUNNING and me in (IDLE, TO_PICKUP, TO_DELIVERY):
                    if last_answered != s.tick:
                        self._send(s.tick, me, digest, brain(s, self.robot_id))
                        last_answered = s.tick
                elif now - last_hello >= HELLO_PERIOD_S:
                    self._send(s.tick, WAITING, digest, None)
                    last_hello = now
            elif last_answered is None and digest and now - last_hello >= HELLO_PERIOD_S:
                self._send(0, WAITING, digest, None)
                last_hello = now
            if now - last_seen > world_timeout_s:
                return "world gone"
            self.bell.wait(seen, HELLO_PERIOD_S)
