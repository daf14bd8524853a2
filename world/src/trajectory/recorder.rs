//! The [`Recorder`]: the log writer as a host uses it, never a reason to stop an episode.

use std::io;
use std::path::{Path, PathBuf};

use super::format::{FILE_NAME, default_stride};
use super::writer::TrajectoryWriter;
use crate::referee::World;

/// The log writer as a host uses it: errors become one warning (a log event) and switch the log
/// off; the episode never stops because of its log.
pub struct Recorder {
    writer: Option<TrajectoryWriter>,
    path: PathBuf,
}

impl Recorder {
    /// Starts `dir/trajectory.bin` (creating `dir`) with the default stride; `None` records
    /// nothing.
    pub fn open(dir: Option<&Path>, world: &World, mode: &str) -> Self {
        let Some(dir) = dir else {
            return Self {
                writer: None,
                path: PathBuf::new(),
            };
        };
        let path = dir.join(FILE_NAME);
        let stride = default_stride(world.robots().len());
        let writer = std::fs::create_dir_all(dir)
            .and_then(|()| TrajectoryWriter::create(&path, world, mode, stride));
        let mut r = Self { writer: None, path };
        r.writer = r.check(writer);
        r
    }

    /// Records the state after a step.
    pub fn record(&mut self, world: &World) {
        if let Some(w) = &mut self.writer {
            let result = w.record(world);
            if self.check(result).is_none() {
                self.writer = None;
            }
        }
    }

    /// Writes the last frame and closes the log.
    pub fn finish(mut self, world: &World) {
        if let Some(w) = self.writer.take() {
            let result = w.finish(world);
            self.check(result);
        }
    }

    fn check<T>(&self, r: io::Result<T>) -> Option<T> {
        r.map_err(|e| {
            tracing::warn!(
                "trajectory log {}: {e}; the episode goes on without it",
                self.path.display()
            )
        })
        .ok()
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::super::test_support::{scratch, step_with, world};
    use super::*;

    #[test]
    fn recorder_warns_and_goes_on_when_the_folder_is_unusable() {
        let dir = scratch("unusable");
        let blocker = dir.join("file");
        std::fs::write(&blocker, b"x").unwrap();
        let mut w = world(1);
        let mut rec = Recorder::open(Some(&blocker.join("sub")), &w, "sim");
        step_with(&mut w, |_, _| Vec2::ZERO);
        rec.record(&w);
        rec.finish(&w);
    }
}
