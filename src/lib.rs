//! `dcmrta`, the front door of the DC-MRTA runtime: `run` (one world process and N agent
//! processes over iceoryx2), `sim` (the same code in one process), `clean`, and the hidden role
//! commands `world` and `agent` that `run` and `scripts/launch` start. [`import`] and
//! [`export`] connect it to other tools (League of Robot Runners problems in, Kei18's
//! mapf-visualizer plans out).
//!
//! `train` and `eval` write CSVs (and `calibrate-wait` places the wait gate's reach with `eval`) and draw them ([`plot`], also the `plot` command); long
//! commands show [`progress`] on stderr, and every process logs through [`logging`].
//!
//! `main.rs` only calls [`cli::main`] and maps errors to exit codes; [`cli`] holds the clap
//! table and one file per command; everything else is here.

pub mod calibrate;
pub mod clean;
pub mod cli;
pub mod eval;
pub mod export;
pub mod goal_sim;
pub mod host;
pub mod import;
pub mod launch;
pub mod logging;
pub mod ls;
pub mod malloc;
pub mod outdir;
pub mod plot;
pub mod policies;
pub mod progress;
pub mod replay;
pub mod sim;
pub mod train;
pub mod watch;

pub use policies::load_scenario;
