//! Progress of the long commands (`run`, `sim`, `train`, `eval`) on stderr.
//!
//! On a terminal a live [`indicatif`] bar shows it and disappears when the work is done; when
//! stderr is a file or a pipe, plain lines at most every [`Reporter::lines_every`] take its place
//! (the last one always comes); with `--quiet` nothing is shown. Callers may call
//! [`Reporter::update`] as often as they like (every tick): it only formats anything when a
//! refresh is due, which costs one clock read otherwise.
//!
//! Every bar is drawn through one [`MultiProgress`], so log events can be written above it
//! ([`above_bars`], used by the log writer) without tearing it.

use std::io::IsTerminal as _;
use std::sync::LazyLock;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Display {
    /// A live bar (stderr is a terminal).
    Bar,
    /// Plain, rate-limited lines (stderr is a file or a pipe).
    Lines,
    /// Nothing (`--quiet`).
    Off,
}

impl Display {
    /// [`Display::Off`] when `quiet`, else a bar on a terminal and lines elsewhere.
    pub fn choose(quiet: bool) -> Self {
        if quiet {
            Self::Off
        } else if std::io::stderr().is_terminal() {
            Self::Bar
        } else {
            Self::Lines
        }
    }
}

static BARS: LazyLock<MultiProgress> = LazyLock::new(MultiProgress::new);
static BARS_SHOWN: AtomicUsize = AtomicUsize::new(0);

/// Runs `f` (which writes to stderr) with every live bar lifted off the screen, so its output
/// lands above them; just runs `f` when no bar is shown.
pub fn above_bars<R>(f: impl FnOnce() -> R) -> R {
    if BARS_SHOWN.load(Ordering::Acquire) > 0 {
        BARS.suspend(f)
    } else {
        f()
    }
}

/// How often a bar's figures are refreshed.
const BAR_REFRESH: Duration = Duration::from_millis(100);

/// What an update shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Status {
    /// Units done.
    pub position: u64,
    /// Units in all.
    pub length: u64,
    /// The bar's message, after the count and the ETA.
    pub message: String,
    /// The plain line shown instead of a bar.
    pub line: String,
}

/// The progress of one piece of work: `position` out of `length` units.
pub struct Reporter {
    bar: Option<ProgressBar>,
    lines: bool,
    lines_every: Duration,
    last: Option<Instant>,
}

impl Reporter {
    /// A reporter shown as `display`, counting `length` units (`unit`, e.g. "tasks") from
    /// `position`; `name` (e.g. "sim") heads the bar.
    pub fn new(display: Display, name: &str, unit: &str, length: u64, position: u64) -> Self {
        let bar = (display == Display::Bar).then(|| {
            let style = ProgressStyle::with_template(&format!(
                "{{prefix:.bold}} {{elapsed_precise}} {{wide_bar:.cyan/blue}} {{pos}}/{{len}} {unit} · eta {{eta}} · {{msg}}"
            ))
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("█▉▊▋▌▍▎▏ ");
            let bar = ProgressBar::new(length)
                .with_style(style)
                .with_prefix(name.to_string())
                .with_position(position);
            bar.reset_eta();
            BARS_SHOWN.fetch_add(1, Ordering::AcqRel);
            BARS.add(bar)
        });
        // A bar shows at once; the first plain line waits one period, so short work prints none.
        let last = (display == Display::Lines).then(Instant::now);
        Self {
            bar,
            lines: display == Display::Lines,
            lines_every: Duration::from_secs(2),
            last,
        }
    }

    /// Plain lines at most every `every` (default 2 s).
    pub fn lines_every(mut self, every: Duration) -> Self {
        self.lines_every = every;
        self
    }

    /// Whether a live bar is shown.
    pub fn has_bar(&self) -> bool {
        self.bar.is_some()
    }

    /// Whether anything is shown at all.
    pub fn is_shown(&self) -> bool {
        self.bar.is_some() || self.lines
    }

    fn due(&mut self, now: Instant, force: bool) -> bool {
        let period = if self.bar.is_some() {
            BAR_REFRESH
        } else {
            self.lines_every
        };
        let due = force || self.last.is_none_or(|t| now.duration_since(t) >= period);
        if due {
            self.last = Some(now);
        }
        due
    }

    /// When a refresh is due (or `force`, e.g. for the last step), asks `status` for the
    /// figures and shows them: on the bar, or as a plain line. Otherwise costs one clock read.
    pub fn update(&mut self, force: bool, status: impl FnOnce() -> Status) {
        if !self.is_shown() || !self.due(Instant::now(), force) {
            return;
        }
        let s = status();
        match &self.bar {
            Some(bar) => {
                bar.set_length(s.length);
                bar.set_position(s.position);
                bar.set_message(s.message);
            }
            None => eprintln!("{}", s.line),
        }
    }

    /// A line worth keeping (e.g. a validation result): above the bar, or as a plain line;
    /// nothing when quiet.
    pub fn note(&self, line: &str) {
        match &self.bar {
            Some(_) => {
                let _ = BARS.println(line);
            }
            None if self.lines => eprintln!("{line}"),
            None => {}
        }
    }

    /// Removes the bar from the screen.
    pub fn finish(mut self) {
        self.clear();
    }

    fn clear(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
            BARS.remove(&bar);
            BARS_SHOWN.fetch_sub(1, Ordering::AcqRel);
        }
    }
}

impl Drop for Reporter {
    fn drop(&mut self) {
        self.clear();
    }
}

/// The status of an episode (`sim`, `run`): tasks delivered of all, with tick, simulated time,
/// speed and, for `run`, the robots alive; the plain line reads
/// `[NAME] tick 1078 t=269.5s delivered 500/500 alive 100 late 0 307 ticks/s`.
pub fn episode_status(name: &str, p: &world::progress::EpisodeProgress) -> Status {
    let with_alive = name != "sim";
    let mut message = format!(
        "tick {} · t {:.1} s · {:.0} ticks/s",
        p.tick, p.time_s, p.ticks_per_s
    );
    let mut line = format!(
        "[{name}] tick {} t={:.1}s delivered {}/{}",
        p.tick, p.time_s, p.delivered, p.total
    );
    if with_alive {
        message += &format!(" · {} robots alive · {} answers late", p.alive, p.late);
        line += &format!(" alive {} late {}", p.alive, p.late);
    }
    line += &format!(" {:.0} ticks/s", p.ticks_per_s);
    Status {
        position: p.delivered as u64,
        length: p.total as u64,
        message,
        line,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_rate_limited_but_forced_ones_come() {
        let mut r = Reporter::new(Display::Lines, "t", "steps", 10, 0)
            .lines_every(Duration::from_secs(3600));
        let now = Instant::now();
        assert!(!r.due(now, false), "the first line waits a period");
        assert!(r.due(now, true), "unless forced");
        assert!(!r.due(now, false), "and not again within the period");
        assert!(
            r.due(now + Duration::from_secs(3600), false),
            "but after it"
        );
    }

    #[test]
    fn off_shows_nothing() {
        let mut r = Reporter::new(Display::Off, "t", "steps", 10, 0);
        assert!(!r.is_shown());
        r.update(true, || unreachable!());
        r.note("never printed");
    }
}
