"""Python client of the DC-MRTA runtime: find a run, read its snapshots over iceoryx2, or join
it as a robot (`Robot`).

The layouts (`layouts.py`) are generated from the Rust crate ipc-schema; see docs/clients.md.
"""

from .run import Run, find_runs, run_config
from .layouts import SCHEMA_VERSION
from .robot import Answer, Robot

__all__ = ["Answer", "Robot", "Run", "find_runs", "run_config", "SCHEMA_VERSION"]
