//! What every topvnav evaluation shares, whoever drives it (`topvnav eval` on the built-in
//! simulator, the Python bindings, the habitat-lab runner): the configuration (defaults,
//! the paper's setup as a preset, and the ablation presets) ([`config`]), building the agent it describes
//! ([`assemble`]), and the episode records and summaries they all write ([`record`]), and the paired
//! statistics that compare two runs ([`stats`]).

pub mod assemble;
pub mod config;
pub mod pictures;
pub mod ranges;
pub mod record;
pub mod run;
pub mod run_dir;
pub mod stats;

pub use config::{ConfigError, DetectorConfig, DetectorKind, EvalConfig, ReasonerConfig, ReasonerKind, PRESETS};
pub use record::{
    episode_dir, episode_dir_name, load_finished, read_records, record_of, repair_for_resume, summarise, EpisodeRecord,
    Loaded, Means, Summary, Timing,
};
