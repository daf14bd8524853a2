"""DC-MRTA message layouts, schema version 6, as ctypes structures.

Generated from the Rust crate ipc-schema by ipc_schema::python_layouts(); do not edit. Regenerate
with DCMRTA_BLESS=1 cargo test -p ipc-schema checked_in. Sizes and offsets are checked against the
Rust compiler's at import.
"""

import ctypes

SCHEMA_VERSION = 6
MAX_ROBOTS = 16384
MAX_OPEN_TASKS = 64
MAX_GRID_CELLS = 4096
NO_TASK = 0xffffffff
NO_ROBOT = 0xffffffff
NO_CELL = 0xffffffff
BODY_STALE = 1
BODY_PAUSED = 2


class AgentState(ctypes.Structure):
    """C `struct dcmrta_agent_state`."""

    _fields_ = [
        ("schema_version", ctypes.c_uint32),
        ("robot_id", ctypes.c_uint32),
        ("tick", ctypes.c_uint64),
        ("pid", ctypes.c_uint32),
        ("status", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8 * 3),
        ("cmd_velocity", ctypes.c_float * 2),
        ("claim_task", ctypes.c_uint32),
        ("claim_eta_s", ctypes.c_float),
        ("claim_tick", ctypes.c_uint64),
        ("decision_us", ctypes.c_uint32),
        ("busy_s", ctypes.c_float),
        ("scenario_digest", ctypes.c_uint64),
        ("hold_cell", ctypes.c_uint32),
        ("nav_priority", ctypes.c_uint32),
        ("moves", ctypes.c_uint64),
        ("run_token", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "dcmrta::AgentState::v6"


assert ctypes.sizeof(AgentState) == 88, "size of AgentState"
assert AgentState.schema_version.offset == 0, "offset of AgentState.schema_version"
assert AgentState.robot_id.offset == 4, "offset of AgentState.robot_id"
assert AgentState.tick.offset == 8, "offset of AgentState.tick"
assert AgentState.pid.offset == 16, "offset of AgentState.pid"
assert AgentState.status.offset == 20, "offset of AgentState.status"
assert AgentState.reserved.offset == 21, "offset of AgentState.reserved"
assert AgentState.cmd_velocity.offset == 24, "offset of AgentState.cmd_velocity"
assert AgentState.claim_task.offset == 32, "offset of AgentState.claim_task"
assert AgentState.claim_eta_s.offset == 36, "offset of AgentState.claim_eta_s"
assert AgentState.claim_tick.offset == 40, "offset of AgentState.claim_tick"
assert AgentState.decision_us.offset == 48, "offset of AgentState.decision_us"
assert AgentState.busy_s.offset == 52, "offset of AgentState.busy_s"
assert AgentState.scenario_digest.offset == 56, "offset of AgentState.scenario_digest"
assert AgentState.hold_cell.offset == 64, "offset of AgentState.hold_cell"
assert AgentState.nav_priority.offset == 68, "offset of AgentState.nav_priority"
assert AgentState.moves.offset == 72, "offset of AgentState.moves"
assert AgentState.run_token.offset == 80, "offset of AgentState.run_token"


class Body(ctypes.Structure):
    """C `struct dcmrta_body`."""

    _fields_ = [
        ("id", ctypes.c_uint32),
        ("status", ctypes.c_uint8),
        ("flags", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8 * 2),
        ("position", ctypes.c_float * 2),
        ("velocity", ctypes.c_float * 2),
        ("radius", ctypes.c_float),
        ("task_id", ctypes.c_uint32),
        ("claim_task", ctypes.c_uint32),
        ("claim_eta_s", ctypes.c_float),
        ("claim_tick", ctypes.c_uint64),
        ("busy_s", ctypes.c_float),
        ("hold_cell", ctypes.c_uint32),
        ("moves", ctypes.c_uint64),
        ("nav_priority", ctypes.c_uint32),
        ("next_in_cell", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "dcmrta::Body::v6"


assert ctypes.sizeof(Body) == 72, "size of Body"
assert Body.id.offset == 0, "offset of Body.id"
assert Body.status.offset == 4, "offset of Body.status"
assert Body.flags.offset == 5, "offset of Body.flags"
assert Body.reserved.offset == 6, "offset of Body.reserved"
assert Body.position.offset == 8, "offset of Body.position"
assert Body.velocity.offset == 16, "offset of Body.velocity"
assert Body.radius.offset == 24, "offset of Body.radius"
assert Body.task_id.offset == 28, "offset of Body.task_id"
assert Body.claim_task.offset == 32, "offset of Body.claim_task"
assert Body.claim_eta_s.offset == 36, "offset of Body.claim_eta_s"
assert Body.claim_tick.offset == 40, "offset of Body.claim_tick"
assert Body.busy_s.offset == 48, "offset of Body.busy_s"
assert Body.hold_cell.offset == 52, "offset of Body.hold_cell"
assert Body.moves.offset == 56, "offset of Body.moves"
assert Body.nav_priority.offset == 64, "offset of Body.nav_priority"
assert Body.next_in_cell.offset == 68, "offset of Body.next_in_cell"


class TaskEntry(ctypes.Structure):
    """C `struct dcmrta_task_entry`."""

    _fields_ = [
        ("id", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("origin", ctypes.c_float * 2),
        ("destination", ctypes.c_float * 2),
        ("release_s", ctypes.c_float),
        ("reserved2", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "dcmrta::TaskEntry::v6"


assert ctypes.sizeof(TaskEntry) == 32, "size of TaskEntry"
assert TaskEntry.id.offset == 0, "offset of TaskEntry.id"
assert TaskEntry.reserved.offset == 4, "offset of TaskEntry.reserved"
assert TaskEntry.origin.offset == 8, "offset of TaskEntry.origin"
assert TaskEntry.destination.offset == 16, "offset of TaskEntry.destination"
assert TaskEntry.release_s.offset == 24, "offset of TaskEntry.release_s"
assert TaskEntry.reserved2.offset == 28, "offset of TaskEntry.reserved2"


class GridIndex(ctypes.Structure):
    """C `struct dcmrta_grid_index`."""

    _fields_ = [
        ("origin", ctypes.c_float * 2),
        ("cell_size", ctypes.c_float),
        ("cols", ctypes.c_uint32),
        ("rows", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("cell_head", ctypes.c_uint32 * 4096),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "dcmrta::GridIndex::v6"


assert ctypes.sizeof(GridIndex) == 16408, "size of GridIndex"
assert GridIndex.origin.offset == 0, "offset of GridIndex.origin"
assert GridIndex.cell_size.offset == 8, "offset of GridIndex.cell_size"
assert GridIndex.cols.offset == 12, "offset of GridIndex.cols"
assert GridIndex.rows.offset == 16, "offset of GridIndex.rows"
assert GridIndex.reserved.offset == 20, "offset of GridIndex.reserved"
assert GridIndex.cell_head.offset == 24, "offset of GridIndex.cell_head"


class SnapshotHeader(ctypes.Structure):
    """C `struct dcmrta_snapshot_header`."""

    _fields_ = [
        ("schema_version", ctypes.c_uint32),
        ("episode", ctypes.c_uint8),
        ("reserved", ctypes.c_uint8 * 3),
        ("tick", ctypes.c_uint64),
        ("time_s", ctypes.c_double),
        ("dt", ctypes.c_float),
        ("n_bodies", ctypes.c_uint32),
        ("n_tasks", ctypes.c_uint32),
        ("world_pid", ctypes.c_uint32),
        ("scenario_digest", ctypes.c_uint64),
        ("tasks", TaskEntry * 64),
        ("grid", GridIndex),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name."""
        return "dcmrta::SnapshotHeader::v6"


assert ctypes.sizeof(SnapshotHeader) == 18504, "size of SnapshotHeader"
assert SnapshotHeader.schema_version.offset == 0, "offset of SnapshotHeader.schema_version"
assert SnapshotHeader.episode.offset == 4, "offset of SnapshotHeader.episode"
assert SnapshotHeader.reserved.offset == 5, "offset of SnapshotHeader.reserved"
assert SnapshotHeader.tick.offset == 8, "offset of SnapshotHeader.tick"
assert SnapshotHeader.time_s.offset == 16, "offset of SnapshotHeader.time_s"
assert SnapshotHeader.dt.offset == 24, "offset of SnapshotHeader.dt"
assert SnapshotHeader.n_bodies.offset == 28, "offset of SnapshotHeader.n_bodies"
assert SnapshotHeader.n_tasks.offset == 32, "offset of SnapshotHeader.n_tasks"
assert SnapshotHeader.world_pid.offset == 36, "offset of SnapshotHeader.world_pid"
assert SnapshotHeader.scenario_digest.offset == 40, "offset of SnapshotHeader.scenario_digest"
assert SnapshotHeader.tasks.offset == 48, "offset of SnapshotHeader.tasks"
assert SnapshotHeader.grid.offset == 2096, "offset of SnapshotHeader.grid"
