//! [`Delays`]: robots that pause on their own (`[delays]`, LoRR 2026's execution delays). Each
//! tick every active robot that is not paused starts a pause with probability
//! `1 - exp(-rate * dt)`, of a length drawn from `min_s..=max_s` (uniform or clamped normal);
//! while it lasts the world holds the robot still whatever its agent commands. The draws use the episode's seed on
//! their own stream ([`DELAY_STREAM`]), in robot order, one per active robot per tick, so the
//! same episode pauses the same robots at the same ticks in `sim` and in a lockstep `run`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use scenario::{DelaysSection, PauseDuration};

use super::RobotSlot;

/// RNG stream of the pauses (see [`scenario::rng::rng_for`]).
pub const DELAY_STREAM: u64 = 3;

/// The pause draws of one episode.
#[derive(Clone, Debug)]
pub struct Delays {
    rng: ChaCha8Rng,
    /// Probability that a robot starts a pause in one tick.
    p_tick: f64,
    min_s: f64,
    max_s: f64,
    duration: PauseDuration,
    mean_ratio: f64,
    std_ratio: f64,
}

impl Delays {
    /// The pauses of an episode with `seed` and `[delays]` `d`, ticking every `dt` seconds;
    /// `None` when robots never pause.
    pub fn new(d: &DelaysSection, seed: u64, dt: f32) -> Option<Self> {
        d.enabled().then(|| Self {
            rng: scenario::rng::rng_for(seed, DELAY_STREAM),
            p_tick: 1.0 - (-d.rate_per_s * dt as f64).exp(),
            min_s: d.min_s,
            max_s: d.max_s,
            duration: d.duration,
            mean_ratio: d.mean_ratio,
            std_ratio: d.std_ratio,
        })
    }

    /// One tick of `dt` seconds: counts down running pauses and starts new ones. Returns the
    /// number of pauses started.
    pub fn tick(&mut self, robots: &mut [RobotSlot], dt: f32) -> u64 {
        let mut started = 0;
        for slot in robots.iter_mut() {
            if !slot.status.is_active() {
                slot.pause_s = 0.0;
                continue;
            }
            if slot.pause_s > 0.0 {
                slot.pause_s = (slot.pause_s - dt as f64).max(0.0);
                continue;
            }
            if self.rng.random::<f64>() < self.p_tick {
                slot.pause_s = self.length();
                started += 1;
            }
        }
        started
    }

    /// One pause's length; seconds.
    pub(super) fn length(&mut self) -> f64 {
        let span = self.max_s - self.min_s;
        match self.duration {
            PauseDuration::Uniform => self.min_s + span * self.rng.random::<f64>(),
            PauseDuration::Gaussian => {
                // Box-Muller on two uniform draws (the first kept away from 0).
                let u1 = self.rng.random::<f64>().max(f64::MIN_POSITIVE);
                let u2 = self.rng.random::<f64>();
                let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                let mean = self.min_s + self.mean_ratio * span;
                (mean + z * self.std_ratio * span).clamp(self.min_s, self.max_s)
            }
        }
    }
}
