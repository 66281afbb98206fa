//! The evaluation loop, one for every runner: `topvnav eval` on the built-in simulator and
//! the habitat-lab runner (`python -m topvnav.habitat`, through the extension) both go
//! through it, so they share the lock, the resume, the configuration check, the records,
//! the summary, the warnings and the progress bar, and write the same files.
//!
//! * [`environment`]: what an episode's world must offer the loop ([`Environment`]): an
//!   observation, a step, the agent's position, and how the episode went;
//! * [`episode`]: one episode: the agent (or the oracle, or a replay) acts until the
//!   environment says the episode is over; its trajectory, decisions and record;
//! * [`session`]: the run folder around the episodes: lock, resume, configuration check,
//!   records appended as they finish, warnings, progress, summary;
//! * [`builtin`]: the built-in simulator as an [`Environment`], and the parallel run of a
//!   split over it (`topvnav eval`).

pub mod builtin;
pub mod environment;
pub mod episode;
pub mod session;

pub use environment::{EnvError, Environment, Outcome};
pub use episode::{run_episode, Policy, TrajectoryFile, Watcher};
pub use session::{RunError, Session, SessionOptions};
