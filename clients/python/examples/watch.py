"""Watch a live run: `python examples/watch.py [RUN_ID] [--snapshots N]`.

Prints one line per snapshot (tick, robots, mean speed) and, at the end, a JSON line with the
ticks seen and how far the robots moved. Without RUN_ID it takes the only live run.
"""

import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from dcmrta_client import Run, find_runs  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("run_id", nargs="?")
    ap.add_argument("--snapshots", type=int, default=100)
    ap.add_argument("--quiet", action="store_true")
    a = ap.parse_args()
    run_id = a.run_id
    if run_id is None:
        runs = find_runs()
        if len(runs) != 1:
            print(f"watch: {len(runs)} runs; name one of {[r['id'] for r in runs]}", file=sys.stderr)
            return 2
        run_id = runs[0]["id"]
    run = Run(run_id)
    ticks, first, last = [], None, None
    for s in run.snapshots(a.snapshots):
        ticks.append(s.tick)
        first = s.positions if first is None else first
        last = s.positions
        if not a.quiet:
            speed = np.linalg.norm(s.bodies["velocity"], axis=1).mean() if s.n_bodies else 0.0
            print(f"tick {s.tick}: {s.n_bodies} robots, mean speed {speed:.2f} m/s")
    moved = float(np.linalg.norm(last - first, axis=1).max()) if ticks else 0.0
    print(json.dumps({"run_id": run_id, "ticks": ticks, "max_displacement_m": moved}))
    return 0 if len(ticks) == a.snapshots else 1


if __name__ == "__main__":
    sys.exit(main())
