"""Python client of the DC-MRTA runtime: find a run and read its snapshots over iceoryx2.

The layouts (`layouts.py`) are generated from the Rust crate ipc-schema; see docs/clients.md.
"""

from .run import Run, find_runs, run_config
from .layouts import SCHEMA_VERSION

__all__ = ["Run", "find_runs", "run_config", "SCHEMA_VERSION"]
