//! What crosses the network: the Zenoh keys of a run and the bytes of its two messages. Both are
//! the `#[repr(C)]` layouts of `ipc-schema` as they lie in shared memory, so a host reads them
//! exactly as a local process would, and every reader checks length and schema version.
//!
//! | key | from → to | payload |
//! |---|---|---|
//! | `dcmrta/<domain>/<run-id>/snapshot` | world host → agent hosts | [`SnapshotHeader`] then `n_bodies` × [`Body`] |
//! | `dcmrta/<domain>/<run-id>/state/<host>` | agent host `<host>` → world host | one [`AgentState`] |
//! | `dcmrta/<domain>/<run-id>/alive/<host>` | agent host `<host>` → world host | empty, every [`HEARTBEAT`] |
//!
//! The domain keeps fleets apart like a ROS 2 domain id; the run id keeps runs apart.
//!
//! Every publication is reliable but drops rather than blocks when Zenoh's queue is full
//! (`CongestionControl::Drop`): that happens only while a link is down, and a bridge blocked in
//! a send could not tell that its peer has gone silent. A snapshot lost that way is a missed
//! tick for the robots behind that link, counted by the world as any late answer.

use std::mem::size_of;
use std::time::Duration;

use ipc_schema::{AgentState, Body, SCHEMA_VERSION, SnapshotBuffer, SnapshotHeader};

/// How often an agent host says it is there, answers or not.
pub const HEARTBEAT: Duration = Duration::from_millis(200);

/// The key prefix of run `run_id` in `domain`.
pub fn prefix(domain: &str, run_id: &str) -> String {
    format!("dcmrta/{domain}/{run_id}")
}

/// The bytes of `value`, a plain `#[repr(C)]` message of `ipc-schema`.
fn bytes_of<T: Copy>(value: &T) -> &[u8] {
    // SAFETY: T is one of ipc-schema's messages: integers, floats and arrays of them with
    // explicit reserved fields, no pointers; reading its bytes is reading plain data.
    unsafe { std::slice::from_raw_parts((value as *const T).cast::<u8>(), size_of::<T>()) }
}

/// A value of `T` copied out of `bytes` (exactly `size_of::<T>()` of them).
fn read<T: Copy + Default>(bytes: &[u8]) -> Option<T> {
    if bytes.len() != size_of::<T>() {
        return None;
    }
    let mut out = T::default();
    // SAFETY: as in `bytes_of`; every bit pattern is a valid value of these plain types, and
    // the lengths match.
    unsafe {
        std::ptr::copy_nonoverlapping(
            bytes.as_ptr(),
            (&mut out as *mut T).cast::<u8>(),
            size_of::<T>(),
        )
    };
    Some(out)
}

/// The payload of a snapshot: its header, then its used bodies.
pub fn encode_snapshot(header: &SnapshotHeader, bodies: &[Body]) -> Vec<u8> {
    let n = (header.n_bodies as usize).min(bodies.len());
    let mut out = Vec::with_capacity(size_of::<SnapshotHeader>() + n * size_of::<Body>());
    out.extend_from_slice(bytes_of(header));
    for b in &bodies[..n] {
        out.extend_from_slice(bytes_of(b));
    }
    out
}

/// Why a payload was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum BadPayload {
    /// Not the size of the message (or of a header and whole bodies).
    Length(usize),
    /// Another schema version than this build's.
    Schema(u32),
}

impl std::fmt::Display for BadPayload {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Length(n) => write!(f, "{n} bytes is not a whole message"),
            Self::Schema(v) => write!(f, "schema version {v}, this build speaks {SCHEMA_VERSION}"),
        }
    }
}

/// A snapshot payload read into `into` (its bodies resized to the snapshot's).
pub fn decode_snapshot(bytes: &[u8], into: &mut SnapshotBuffer) -> Result<(), BadPayload> {
    let h = size_of::<SnapshotHeader>();
    if bytes.len() < h || !(bytes.len() - h).is_multiple_of(size_of::<Body>()) {
        return Err(BadPayload::Length(bytes.len()));
    }
    // SAFETY: as in `read`; the header is large, so it is copied in place instead of through
    // a value on the stack.
    unsafe {
        std::ptr::copy_nonoverlapping(
            bytes.as_ptr(),
            (&mut *into.header as *mut SnapshotHeader).cast::<u8>(),
            h,
        )
    };
    if into.header.schema_version != SCHEMA_VERSION {
        return Err(BadPayload::Schema(into.header.schema_version));
    }
    let n = (bytes.len() - h) / size_of::<Body>();
    if into.header.n_bodies as usize != n {
        return Err(BadPayload::Length(bytes.len()));
    }
    into.bodies.clear();
    into.bodies.extend(
        bytes[h..]
            .chunks_exact(size_of::<Body>())
            .map(|c| read::<Body>(c).expect("a whole body")),
    );
    Ok(())
}

/// The payload of an agent state.
pub fn encode_state(state: &AgentState) -> Vec<u8> {
    bytes_of(state).to_vec()
}

/// An agent state payload.
pub fn decode_state(bytes: &[u8]) -> Result<AgentState, BadPayload> {
    let s = read::<AgentState>(bytes).ok_or(BadPayload::Length(bytes.len()))?;
    if s.schema_version != SCHEMA_VERSION {
        return Err(BadPayload::Schema(s.schema_version));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_snapshot_and_a_state_read_back_exactly() {
        let mut s = SnapshotBuffer::new(3);
        s.header.schema_version = SCHEMA_VERSION;
        s.header.tick = 42;
        s.header.n_bodies = 3;
        s.header.n_tasks = 1;
        s.header.tasks[0].id = 7;
        for (i, b) in s.bodies.iter_mut().enumerate() {
            b.id = i as u32;
            b.position = [i as f32, 0.5];
        }
        let bytes = encode_snapshot(&s.header, &s.bodies);
        let mut back = SnapshotBuffer::new(0);
        decode_snapshot(&bytes, &mut back).unwrap();
        assert_eq!(*back.header, *s.header);
        assert_eq!(back.bodies, s.bodies);

        let state = AgentState {
            robot_id: 5,
            tick: 9,
            cmd_velocity: [0.25, -1.0],
            ..AgentState::default()
        };
        assert_eq!(decode_state(&encode_state(&state)).unwrap(), state);
    }

    #[test]
    fn short_or_foreign_payloads_are_refused() {
        assert_eq!(decode_state(&[0; 10]), Err(BadPayload::Length(10)));
        let mut bytes = encode_state(&AgentState::default());
        bytes[0] = 99; // schema_version, little-endian
        assert_eq!(decode_state(&bytes), Err(BadPayload::Schema(99)));
        let mut s = SnapshotBuffer::new(0);
        assert!(decode_snapshot(&[1, 2, 3], &mut s).is_err());
    }
}
