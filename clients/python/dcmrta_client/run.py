"""A run of this user: its iceoryx2 configuration, and its snapshots as numpy arrays."""

import ctypes
import os
import time
from typing import Dict, List, Optional

import iceoryx2 as iox
import numpy as np

from .layouts import SCHEMA_VERSION, Body, SnapshotHeader


def run_space() -> str:
    """This user's run space, `/dev/shm/dcmrta-<uid>`."""
    return f"/dev/shm/dcmrta-{os.getuid()}"


def find_runs() -> List[Dict[str, str]]:
    """The runs with a world's card, as `dcmrta ls` reads them: id, pid, mode, robots, scenario."""
    runs = []
    base = run_space()
    for run_id in sorted(os.listdir(base)) if os.path.isdir(base) else []:
        try:
            with open(os.path.join(base, run_id, "run.card"), encoding="utf-8") as f:
                card = dict(line.rstrip("\n").split("=", 1) for line in f if "=" in line)
        except OSError:
            continue
        card["id"] = run_id
        runs.append(card)
    return runs


def run_config(run_id: str) -> "iox.config.Config":
    """The iceoryx2 configuration every process of run `run_id` uses, from the file its world
    writes into the run's folder (`iceoryx2.toml`, docs/clients.md)."""
    path = os.path.join(run_space(), run_id, "iceoryx2.toml")
    if not os.path.exists(path):
        raise FileNotFoundError(f"run {run_id}: no {path} (no world of this run is up)")
    return iox.config.from_file(iox.FilePath.new(path))


# `ipc_schema::EpisodeState`: the world waits for agents (every snapshot is tick 0), ticks run,
# the episode is over.
STARTING, RUNNING, FINISHED = 0, 1, 2


class Snapshot:
    """One snapshot, copied out of shared memory: the header's fields and the bodies as arrays."""

    def __init__(self, header: SnapshotHeader, bodies: np.ndarray):
        self.tick = int(header.tick)
        self.time_s = float(header.time_s)
        self.episode = int(header.episode)
        self.n_bodies = int(header.n_bodies)
        self.scenario_digest = int(header.scenario_digest)
        self.world_pid = int(header.world_pid)
        self.tasks = [header.tasks[i] for i in range(int(header.n_tasks))]
        self.bodies = bodies
        self.positions = np.stack([bodies["position"][:, 0], bodies["position"][:, 1]], axis=1)
        self.status = bodies["status"].copy()


class Run:
    """A live run, opened read-only as a watcher of its `snapshot` service."""

    def __init__(self, run_id: str, node_name: str = "py-watch"):
        self.run_id = run_id
        iox.set_log_level_from_env_or(iox.LogLevel.Error)
        self.node = (
            iox.NodeBuilder.new()
            .name(iox.NodeName.new(node_name))
            .config(run_config(run_id))
            .signal_handling_mode(iox.SignalHandlingMode.Disabled)
            .create(iox.ServiceType.Ipc)
        )
        service = (
            self.node.service_builder(iox.ServiceName.new(f"dcmrta/{run_id}/snapshot"))
            .publish_subscribe(iox.Slice[Body])
            .user_header(SnapshotHeader)
            .open()
        )
        self.subscriber = service.subscriber_builder().create()
        self._dtype = np.dtype(
            {
                "names": [name for name, _ in Body._fields_],
                "formats": [_np_format(t) for _, t in Body._fields_],
                "offsets": [getattr(Body, name).offset for name, _ in Body._fields_],
                "itemsize": ctypes.sizeof(Body),
            }
        )

    def receive(self) -> Optional[Snapshot]:
        """The newest snapshot, copied, or None if none arrived since the last one."""
        sample = self.subscriber.receive()
        if sample is None:
            return None
        header = SnapshotHeader.from_buffer_copy(
            ctypes.string_at(sample.user_header(), ctypes.sizeof(SnapshotHeader))
        )
        if header.schema_version != SCHEMA_VERSION:
            raise RuntimeError(
                f"run {self.run_id}: schema version {header.schema_version}, this client reads {SCHEMA_VERSION}"
            )
        payload = sample.payload()
        n = min(int(header.n_bodies), payload.len())
        raw = ctypes.string_at(payload.as_ptr(), n * ctypes.sizeof(Body))
        # The sample is released here: the service lets a subscriber borrow one at a time.
        sample.delete()
        return Snapshot(header, np.frombuffer(raw, dtype=self._dtype, count=n))

    def snapshots(self, count: int, timeout_s: float = 30.0, running_only: bool = True):
        """Yields up to `count` snapshots as they come (polling every millisecond). With
        `running_only` (the default) only those of running ticks: while agents join, the world
        publishes tick 0 again and again (episode `STARTING`)."""
        deadline = time.monotonic() + timeout_s
        got = 0
        while got < count and time.monotonic() < deadline:
            s = self.receive()
            if s is None:
                time.sleep(0.001)
                continue
            if running_only and s.episode != RUNNING:
                continue
            got += 1
            yield s


def _np_format(t) -> object:
    """The numpy format of a ctypes field type (scalars and one-level arrays)."""
    if hasattr(t, "_length_"):
        return (_np_format(t._type_), (t._length_,))
    return np.dtype(t)
