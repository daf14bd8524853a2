//! How far an episode has got, as the world reports it while it runs, and the one-line form in
//! which the world process hands it to `dcmrta run` (whose progress bar draws it).
//!
//! The line is [`EpisodeProgress::LINE_PREFIX`] followed by the figures as one JSON object, so
//! it is unmistakable among log lines and parsed with the same serde derive that writes it.

use serde::{Deserialize, Serialize};

use crate::referee::World;

/// Figures of a running episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeProgress {
    /// Ticks simulated.
    pub tick: u64,
    /// Simulated time; seconds.
    pub time_s: f64,
    /// Tasks delivered so far.
    pub delivered: usize,
    /// Tasks in the episode.
    pub total: usize,
    /// Robots alive (admitted and not failed).
    pub alive: usize,
    /// Ticks per wall-clock second since the first tick.
    pub ticks_per_s: f64,
    /// Answers that missed their tick so far (`deadline_misses` in the summary).
    #[serde(default)]
    pub late: u64,
}

impl EpisodeProgress {
    /// What starts a progress line on the world's stderr.
    pub const LINE_PREFIX: &'static str = "dcmrta-progress ";

    /// The figures of `world`, whose tick loop has run for `wall_s` seconds.
    pub fn of(world: &World, wall_s: f64) -> Self {
        Self {
            tick: world.tick(),
            time_s: world.time_s(),
            delivered: world.task_figures().delivered,
            total: world.book().total(),
            alive: world.active_count(),
            ticks_per_s: if wall_s > 0.0 {
                world.tick() as f64 / wall_s
            } else {
                0.0
            },
            late: world.metrics().deadline_misses,
        }
    }

    /// The progress line (without a line break).
    pub fn line(&self) -> String {
        // Serialising plain numbers cannot fail.
        Self::LINE_PREFIX.to_string() + &serde_json::to_string(self).unwrap_or_default()
    }

    /// The figures of a progress line; `None` for any other line.
    pub fn parse(line: &str) -> Option<Self> {
        serde_json::from_str(line.trim_end().strip_prefix(Self::LINE_PREFIX)?).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_round_trips_and_other_lines_are_not_progress() {
        let p = EpisodeProgress {
            tick: 12,
            time_s: 3.0,
            delivered: 4,
            total: 50,
            alive: 9,
            ticks_per_s: 250.5,
            late: 3,
        };
        assert_eq!(EpisodeProgress::parse(&(p.line() + "\n")), Some(p));
        assert_eq!(
            EpisodeProgress::parse("2025-01-01T00:00:00Z  INFO world: started"),
            None
        );
        assert_eq!(EpisodeProgress::parse("dcmrta-progress {\"tick\":1}"), None);
    }
}
