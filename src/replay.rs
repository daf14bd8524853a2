//! `replay.html`: one self-contained page (no network, no external scripts) that plays an
//! episode back from its trajectory log (`world::trajectory`), written next to the log at the end
//! of every `run` and `sim`, and rebuilt by `dcmrta replay DIR`.
//!
//! The page is the template `assets/replay.html` with the episode embedded in two script tags:
//! `meta` (JSON: scenario, map rows, tasks, frame ticks, and the discrete state as change lists)
//! and `pos` (base64 of little-endian `u16` positions, quantised over the map's extent). To stay
//! smooth at 1024 robots × 10 000 ticks, frames are decimated evenly to at most
//! [`MAX_ROBOT_FRAMES`] robot positions (and [`MAX_FRAMES`] frames) and the page interpolates
//! between them; a robot's status, task and claim are stored only when they change between kept
//! frames, open tasks as intervals of kept frames, and events (collisions, failures, joins)
//! keep their exact ticks (collisions subsampled evenly beyond [`MAX_COLLISION_EVENTS`]).
//!
//! The page reads `#tick=N&play=0|1&speed=S&trails=0|1&labels=0|1` from its URL and exposes what it
//! shows as attributes of `<body>` (`data-tick`, `data-frame`, `data-robots`, `data-delivered`,
//! `data-collisions`, `data-failed`, `data-positions`, `data-ready`) for tests and scripts.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Serialize;
use world::trajectory::{EventKind, FILE_NAME, Frame, TrajectoryReader};

/// The page's file name inside a results folder.
pub const HTML_NAME: &str = "replay.html";
/// Most robot positions embedded in a page (2 × u16 each).
pub const MAX_ROBOT_FRAMES: usize = 2_000_000;
/// Most frames embedded in a page.
pub const MAX_FRAMES: usize = 20_000;
/// Most collision events embedded in a page (evenly subsampled above; the page's collision
/// counter stays exact at every kept frame). Failures and joins are always kept.
pub const MAX_COLLISION_EVENTS: usize = 50_000;

const TEMPLATE: &str = include_str!("../assets/replay.html");
const META_SLOT: &str = "__DCMRTA_META__";
const POS_SLOT: &str = "__DCMRTA_POS__";
/// The fleet drawing this page shares with `dcmrta watch` (`assets/fleet.js`).
pub(crate) const FLEET_JS: &str = include_str!("../assets/fleet.js");
/// Where a page template takes [`FLEET_JS`].
pub(crate) const FLEET_SLOT: &str = "__DCMRTA_FLEET_JS__";
/// The page layout this page shares with `dcmrta watch` (`assets/fleet.css`).
pub(crate) const FLEET_CSS: &str = include_str!("../assets/fleet.css");
/// Where a page template takes [`FLEET_CSS`].
pub(crate) const FLEET_CSS_SLOT: &str = "__DCMRTA_FLEET_CSS__";

/// What [`build`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    /// The page.
    pub path: PathBuf,
    /// Frames in the log.
    pub log_frames: usize,
    /// Frames embedded in the page.
    pub frames: usize,
    /// The page's size; bytes.
    pub bytes: usize,
    /// The log ended inside a frame (its host was stopped); the page shows what was whole.
    pub truncated: bool,
}

/// The episode as the page reads it (`meta`).
#[derive(Serialize)]
struct Meta<'a> {
    scenario: &'a str,
    scenario_file: &'a str,
    seed: u64,
    policy: &'a str,
    mode: &'a str,
    git_rev: &'a str,
    dt_s: f32,
    robots: usize,
    radius_m: f32,
    map: &'a world::trajectory::MapInfo,
    /// Metres covered by the u16 position range, x and y.
    extent_m: [f32; 2],
    /// `[ox, oy, dx, dy]` per task, flattened.
    tasks: Vec<f32>,
    tasks_total: usize,
    /// Tick of each kept frame.
    ticks: Vec<u32>,
    /// Delivered tasks at each kept frame.
    delivered: Vec<u32>,
    /// Collisions (robot–robot and robot–map episodes) begun up to each kept frame.
    collisions: Vec<u64>,
    /// `[frame, robot, status, task, claim]` flattened, `-1` for none; one row whenever one of
    /// the three changed at a kept frame.
    changes: Vec<i64>,
    /// `[task, first_frame, end_frame)` flattened: the task is open from its first kept frame
    /// up to, not including, its end frame.
    open: Vec<i64>,
    /// `[tick, kind, a, b]` flattened, `b = -1` for none (kinds as in the log); collisions
    /// every `collision_stride`-th only.
    events: Vec<i64>,
    collision_stride: usize,
    log_frames: usize,
    truncated: bool,
}

/// Rebuilds `dir/replay.html` from `dir/trajectory.bin`.
pub fn build(dir: &Path) -> Result<ReplayReport> {
    let log = dir.join(FILE_NAME);
    let open = || {
        TrajectoryReader::open(&log).with_context(|| format!("trajectory log {}", log.display()))
    };
    // Pass 1: count the frames, to decimate evenly.
    let mut reader = open()?;
    let mut frame = Frame::default();
    let mut log_frames = 0usize;
    let mut collisions_total = 0usize;
    while reader
        .next_frame(&mut frame)
        .with_context(|| format!("trajectory log {}", log.display()))?
    {
        log_frames += 1;
        collisions_total += frame.events.iter().filter(|e| is_collision(e.kind)).count();
    }
    anyhow::ensure!(
        log_frames > 0,
        "trajectory log {} has no frames",
        log.display()
    );

    // Pass 2: keep every `step`-th frame and the last one.
    let mut reader = open()?;
    let h = reader.header().clone();
    let n = h.robots;
    let keep = (MAX_ROBOT_FRAMES / n.max(1)).clamp(2, MAX_FRAMES);
    let step = log_frames.div_ceil(keep).max(1);
    let collision_stride = collisions_total.div_ceil(MAX_COLLISION_EVENTS).max(1);
    let extent = [
        h.map.width as f32 * h.map.cell_size_m,
        h.map.height as f32 * h.map.cell_size_m,
    ];
    let quant = |v: f32, e: f32| -> u16 {
        if v.is_finite() {
            (v / e * 65535.0).round().clamp(0.0, 65535.0) as u16
        } else {
            0
        }
    };
    let none = |v: u32| if v == u32::MAX { -1 } else { v as i64 };
    let mut ticks = Vec::new();
    let mut delivered = Vec::new();
    let mut collisions = Vec::new();
    let mut collisions_seen = 0usize;
    let mut pos: Vec<u8> = Vec::new();
    let mut changes = Vec::new();
    let mut events = Vec::new();
    let mut open_since: BTreeMap<u32, usize> = BTreeMap::new();
    let mut open = Vec::new();
    let mut last_state: Vec<Option<(u8, u32, u32)>> = vec![None; n];
    let mut index = 0usize;
    while reader.next_frame(&mut frame)? {
        for e in &frame.events {
            if is_collision(e.kind) {
                collisions_seen += 1;
                if !(collisions_seen - 1).is_multiple_of(collision_stride) {
                    continue;
                }
            }
            events.extend([e.tick as i64, e.kind as i64, e.a as i64, none(e.b)]);
        }
        let last = index + 1 == log_frames;
        if index.is_multiple_of(step) || last {
            let k = ticks.len();
            ticks.push(frame.tick);
            delivered.push(frame.delivered);
            collisions.push(collisions_seen as u64);
            for (id, r) in frame.robots.iter().enumerate() {
                pos.extend_from_slice(&quant(r.position[0], extent[0]).to_le_bytes());
                pos.extend_from_slice(&quant(r.position[1], extent[1]).to_le_bytes());
                let s = (r.status, r.task, r.claim);
                if last_state[id] != Some(s) {
                    last_state[id] = Some(s);
                    changes.extend([k as i64, id as i64, r.status as i64, none(r.task)]);
                    changes.push(none(r.claim));
                }
            }
            open_since.retain(|&task, &mut first| {
                let still = frame.open.binary_search(&task).is_ok();
                if !still {
                    open.extend([task as i64, first as i64, k as i64]);
                }
                still
            });
            for &t in &frame.open {
                open_since.entry(t).or_insert(k);
            }
        }
        index += 1;
    }
    let frames = ticks.len();
    for (task, first) in open_since {
        open.extend([task as i64, first as i64, frames as i64]);
    }
    let meta = Meta {
        scenario: &h.scenario,
        scenario_file: &h.scenario_file,
        seed: h.seed,
        policy: &h.policy,
        mode: &h.mode,
        git_rev: &h.git_rev,
        dt_s: h.dt_s,
        robots: n,
        radius_m: h.radius_m,
        map: &h.map,
        extent_m: extent,
        tasks: h.tasks.iter().flatten().copied().collect(),
        tasks_total: h.tasks_total,
        ticks,
        delivered,
        collisions,
        changes,
        open,
        events,
        collision_stride,
        log_frames,
        truncated: reader.truncated(),
    };
    // `<` only occurs inside JSON strings, where `\u003c` means the same: no `</script>`.
    let json = serde_json::to_string(&meta)?.replace('<', "\\u003c");
    let html = TEMPLATE
        .replacen(FLEET_CSS_SLOT, FLEET_CSS, 1)
        .replacen(FLEET_SLOT, FLEET_JS, 1)
        .replacen(META_SLOT, &json, 1)
        .replacen(POS_SLOT, &base64(&pos), 1);
    let path = dir.join(HTML_NAME);
    std::fs::write(&path, &html).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(ReplayReport {
        path,
        log_frames,
        frames,
        bytes: html.len(),
        truncated: meta.truncated,
    })
}

fn is_collision(k: EventKind) -> bool {
    matches!(k, EventKind::AgentAgent | EventKind::AgentObstacle)
}

/// [`build`] for the hosts: a failure is one warning (a log event), never an error of the
/// episode.
pub fn build_or_warn(dir: &Path) -> Option<ReplayReport> {
    build(dir)
        .map_err(|e| tracing::warn!("no {HTML_NAME} in {}: {e:#}", dir.display()))
        .ok()
}

/// Standard base64 with padding.
fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let v = (c[0] as u32) << 16
            | (c.get(1).copied().unwrap_or(0) as u32) << 8
            | c.get(2).copied().unwrap_or(0) as u32;
        s.push(ABC[(v >> 18) as usize & 63] as char);
        s.push(ABC[(v >> 12) as usize & 63] as char);
        s.push(if c.len() > 1 {
            ABC[(v >> 6) as usize & 63] as char
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            ABC[v as usize & 63] as char
        } else {
            '='
        });
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        let cases = [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ];
        for (plain, coded) in cases {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
    }

    #[test]
    fn template_has_its_slots_and_no_network() {
        assert_eq!(TEMPLATE.matches(META_SLOT).count(), 1);
        assert_eq!(TEMPLATE.matches(POS_SLOT).count(), 1);
        assert_eq!(TEMPLATE.matches(FLEET_SLOT).count(), 1);
        assert_eq!(TEMPLATE.matches(FLEET_CSS_SLOT).count(), 1);
        for banned in ["http://", "https://", " src=", "@import", "url("] {
            assert!(!TEMPLATE.contains(banned), "template contains {banned:?}");
            assert!(!FLEET_JS.contains(banned), "fleet.js contains {banned:?}");
            assert!(!FLEET_CSS.contains(banned), "fleet.css contains {banned:?}");
        }
        for slot in [
            META_SLOT,
            POS_SLOT,
            FLEET_SLOT,
            FLEET_CSS_SLOT,
            "</script",
            "</style",
        ] {
            assert!(!FLEET_JS.contains(slot), "fleet.js contains {slot:?}");
            assert!(!FLEET_CSS.contains(slot), "fleet.css contains {slot:?}");
        }
    }

    #[test]
    fn missing_log_is_an_error_naming_it() {
        let dir = std::env::temp_dir().join(format!("dcmrta-replay-none-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = format!("{:#}", build(&dir).unwrap_err());
        assert!(e.contains("trajectory.bin"), "{e}");
    }
}
