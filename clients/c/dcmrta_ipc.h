/* DC-MRTA message layouts, schema version 6. Generated from the Rust crate
 * ipc-schema by ipc_schema::c_header() — do not edit; regenerate with
 *   DCMRTA_BLESS=1 cargo test -p ipc-schema checked_in
 * Every struct is what iceoryx2 carries in shared memory (see docs/clients.md): the `state-K`
 * services carry one dcmrta_agent_state per sample; the `snapshot` service carries a
 * dcmrta_snapshot_header as its user header and a slice of dcmrta_body, one per robot. Sizes
 * and offsets are asserted below against the Rust compiler's. */
#ifndef DCMRTA_IPC_H
#define DCMRTA_IPC_H

#include <stddef.h>
#include <stdint.h>

#define DCMRTA_SCHEMA_VERSION 6u
#define DCMRTA_MAX_ROBOTS 16384u
#define DCMRTA_MAX_OPEN_TASKS 64u
#define DCMRTA_MAX_GRID_CELLS 4096u
#define DCMRTA_NO_TASK 0xffffffffu
#define DCMRTA_NO_ROBOT 0xffffffffu
#define DCMRTA_NO_CELL 0xffffffffu
#define DCMRTA_BODY_STALE 1u
#define DCMRTA_BODY_PAUSED 2u

/* iceoryx2 type name "dcmrta::AgentState::v6" */
struct dcmrta_agent_state {
    uint32_t schema_version;
    uint32_t robot_id;
    uint64_t tick;
    uint32_t pid;
    uint8_t status;
    uint8_t reserved[3];
    float cmd_velocity[2];
    uint32_t claim_task;
    float claim_eta_s;
    uint64_t claim_tick;
    uint32_t decision_us;
    float busy_s;
    uint64_t scenario_digest;
    uint32_t hold_cell;
    uint32_t nav_priority;
    uint64_t moves;
    uint64_t run_token;
};
_Static_assert(sizeof(struct dcmrta_agent_state) == 88, "size of dcmrta_agent_state");
_Static_assert(offsetof(struct dcmrta_agent_state, schema_version) == 0, "offset of dcmrta_agent_state.schema_version");
_Static_assert(offsetof(struct dcmrta_agent_state, robot_id) == 4, "offset of dcmrta_agent_state.robot_id");
_Static_assert(offsetof(struct dcmrta_agent_state, tick) == 8, "offset of dcmrta_agent_state.tick");
_Static_assert(offsetof(struct dcmrta_agent_state, pid) == 16, "offset of dcmrta_agent_state.pid");
_Static_assert(offsetof(struct dcmrta_agent_state, status) == 20, "offset of dcmrta_agent_state.status");
_Static_assert(offsetof(struct dcmrta_agent_state, reserved) == 21, "offset of dcmrta_agent_state.reserved");
_Static_assert(offsetof(struct dcmrta_agent_state, cmd_velocity) == 24, "offset of dcmrta_agent_state.cmd_velocity");
_Static_assert(offsetof(struct dcmrta_agent_state, claim_task) == 32, "offset of dcmrta_agent_state.claim_task");
_Static_assert(offsetof(struct dcmrta_agent_state, claim_eta_s) == 36, "offset of dcmrta_agent_state.claim_eta_s");
_Static_assert(offsetof(struct dcmrta_agent_state, claim_tick) == 40, "offset of dcmrta_agent_state.claim_tick");
_Static_assert(offsetof(struct dcmrta_agent_state, decision_us) == 48, "offset of dcmrta_agent_state.decision_us");
_Static_assert(offsetof(struct dcmrta_agent_state, busy_s) == 52, "offset of dcmrta_agent_state.busy_s");
_Static_assert(offsetof(struct dcmrta_agent_state, scenario_digest) == 56, "offset of dcmrta_agent_state.scenario_digest");
_Static_assert(offsetof(struct dcmrta_agent_state, hold_cell) == 64, "offset of dcmrta_agent_state.hold_cell");
_Static_assert(offsetof(struct dcmrta_agent_state, nav_priority) == 68, "offset of dcmrta_agent_state.nav_priority");
_Static_assert(offsetof(struct dcmrta_agent_state, moves) == 72, "offset of dcmrta_agent_state.moves");
_Static_assert(offsetof(struct dcmrta_agent_state, run_token) == 80, "offset of dcmrta_agent_state.run_token");

/* iceoryx2 type name "dcmrta::Body::v6" */
struct dcmrta_body {
    uint32_t id;
    uint8_t status;
    uint8_t flags;
    uint8_t reserved[2];
    float position[2];
    float velocity[2];
    float radius;
    uint32_t task_id;
    uint32_t claim_task;
    float claim_eta_s;
    uint64_t claim_tick;
    float busy_s;
    uint32_t hold_cell;
    uint64_t moves;
    uint32_t nav_priority;
    uint32_t next_in_cell;
};
_Static_assert(sizeof(struct dcmrta_body) == 72, "size of dcmrta_body");
_Static_assert(offsetof(struct dcmrta_body, id) == 0, "offset of dcmrta_body.id");
_Static_assert(offsetof(struct dcmrta_body, status) == 4, "offset of dcmrta_body.status");
_Static_assert(offsetof(struct dcmrta_body, flags) == 5, "offset of dcmrta_body.flags");
_Static_assert(offsetof(struct dcmrta_body, reserved) == 6, "offset of dcmrta_body.reserved");
_Static_assert(offsetof(struct dcmrta_body, position) == 8, "offset of dcmrta_body.position");
_Static_assert(offsetof(struct dcmrta_body, velocity) == 16, "offset of dcmrta_body.velocity");
_Static_assert(offsetof(struct dcmrta_body, radius) == 24, "offset of dcmrta_body.radius");
_Static_assert(offsetof(struct dcmrta_body, task_id) == 28, "offset of dcmrta_body.task_id");
_Static_assert(offsetof(struct dcmrta_body, claim_task) == 32, "offset of dcmrta_body.claim_task");
_Static_assert(offsetof(struct dcmrta_body, claim_eta_s) == 36, "offset of dcmrta_body.claim_eta_s");
_Static_assert(offsetof(struct dcmrta_body, claim_tick) == 40, "offset of dcmrta_body.claim_tick");
_Static_assert(offsetof(struct dcmrta_body, busy_s) == 48, "offset of dcmrta_body.busy_s");
_Static_assert(offsetof(struct dcmrta_body, hold_cell) == 52, "offset of dcmrta_body.hold_cell");
_Static_assert(offsetof(struct dcmrta_body, moves) == 56, "offset of dcmrta_body.moves");
_Static_assert(offsetof(struct dcmrta_body, nav_priority) == 64, "offset of dcmrta_body.nav_priority");
_Static_assert(offsetof(struct dcmrta_body, next_in_cell) == 68, "offset of dcmrta_body.next_in_cell");

/* iceoryx2 type name "dcmrta::TaskEntry::v6" */
struct dcmrta_task_entry {
    uint32_t id;
    uint32_t reserved;
    float origin[2];
    float destination[2];
    float release_s;
    uint32_t reserved2;
};
_Static_assert(sizeof(struct dcmrta_task_entry) == 32, "size of dcmrta_task_entry");
_Static_assert(offsetof(struct dcmrta_task_entry, id) == 0, "offset of dcmrta_task_entry.id");
_Static_assert(offsetof(struct dcmrta_task_entry, reserved) == 4, "offset of dcmrta_task_entry.reserved");
_Static_assert(offsetof(struct dcmrta_task_entry, origin) == 8, "offset of dcmrta_task_entry.origin");
_Static_assert(offsetof(struct dcmrta_task_entry, destination) == 16, "offset of dcmrta_task_entry.destination");
_Static_assert(offsetof(struct dcmrta_task_entry, release_s) == 24, "offset of dcmrta_task_entry.release_s");
_Static_assert(offsetof(struct dcmrta_task_entry, reserved2) == 28, "offset of dcmrta_task_entry.reserved2");

/* iceoryx2 type name "dcmrta::GridIndex::v6" */
struct dcmrta_grid_index {
    float origin[2];
    float cell_size;
    uint32_t cols;
    uint32_t rows;
    uint32_t reserved;
    uint32_t cell_head[4096];
};
_Static_assert(sizeof(struct dcmrta_grid_index) == 16408, "size of dcmrta_grid_index");
_Static_assert(offsetof(struct dcmrta_grid_index, origin) == 0, "offset of dcmrta_grid_index.origin");
_Static_assert(offsetof(struct dcmrta_grid_index, cell_size) == 8, "offset of dcmrta_grid_index.cell_size");
_Static_assert(offsetof(struct dcmrta_grid_index, cols) == 12, "offset of dcmrta_grid_index.cols");
_Static_assert(offsetof(struct dcmrta_grid_index, rows) == 16, "offset of dcmrta_grid_index.rows");
_Static_assert(offsetof(struct dcmrta_grid_index, reserved) == 20, "offset of dcmrta_grid_index.reserved");
_Static_assert(offsetof(struct dcmrta_grid_index, cell_head) == 24, "offset of dcmrta_grid_index.cell_head");

/* iceoryx2 type name "dcmrta::SnapshotHeader::v6" */
struct dcmrta_snapshot_header {
    uint32_t schema_version;
    uint8_t episode;
    uint8_t reserved[3];
    uint64_t tick;
    double time_s;
    float dt;
    uint32_t n_bodies;
    uint32_t n_tasks;
    uint32_t world_pid;
    uint64_t scenario_digest;
    struct dcmrta_task_entry tasks[64];
    struct dcmrta_grid_index grid;
};
_Static_assert(sizeof(struct dcmrta_snapshot_header) == 18504, "size of dcmrta_snapshot_header");
_Static_assert(offsetof(struct dcmrta_snapshot_header, schema_version) == 0, "offset of dcmrta_snapshot_header.schema_version");
_Static_assert(offsetof(struct dcmrta_snapshot_header, episode) == 4, "offset of dcmrta_snapshot_header.episode");
_Static_assert(offsetof(struct dcmrta_snapshot_header, reserved) == 5, "offset of dcmrta_snapshot_header.reserved");
_Static_assert(offsetof(struct dcmrta_snapshot_header, tick) == 8, "offset of dcmrta_snapshot_header.tick");
_Static_assert(offsetof(struct dcmrta_snapshot_header, time_s) == 16, "offset of dcmrta_snapshot_header.time_s");
_Static_assert(offsetof(struct dcmrta_snapshot_header, dt) == 24, "offset of dcmrta_snapshot_header.dt");
_Static_assert(offsetof(struct dcmrta_snapshot_header, n_bodies) == 28, "offset of dcmrta_snapshot_header.n_bodies");
_Static_assert(offsetof(struct dcmrta_snapshot_header, n_tasks) == 32, "offset of dcmrta_snapshot_header.n_tasks");
_Static_assert(offsetof(struct dcmrta_snapshot_header, world_pid) == 36, "offset of dcmrta_snapshot_header.world_pid");
_Static_assert(offsetof(struct dcmrta_snapshot_header, scenario_digest) == 40, "offset of dcmrta_snapshot_header.scenario_digest");
_Static_assert(offsetof(struct dcmrta_snapshot_header, tasks) == 48, "offset of dcmrta_snapshot_header.tasks");
_Static_assert(offsetof(struct dcmrta_snapshot_header, grid) == 2096, "offset of dcmrta_snapshot_header.grid");

#endif /* DCMRTA_IPC_H */
