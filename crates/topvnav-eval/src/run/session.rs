//! A run folder around its episodes, the same for every runner: the lock, links refused,
//! `--fresh`, the resume (finished episodes kept and never run again, torn or bad lines
//! repaired as [`crate::record::repair_for_resume`] does), the refusal to add episodes of
//! another configuration, `config.toml`, each record appended as its episode finishes, the
//! warnings (a model or a detector that mostly did not answer, a forced stop that counts),
//! the progress bar, and the summary.

use crate::config::{ConfigError, EvalConfig};
use crate::record::FALLBACK_WARNING;
use crate::record::{append_record, model_fallbacks, repair_for_resume, summarise, EpisodeRecord, Summary};
use crate::run_dir::{LockError, RunDir, RunLock};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::sync::Mutex;

/// Why a run stopped (the records finished before it are kept).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Another run holds the folder, or its lock could not be taken.
    #[error(transparent)]
    Lock(#[from] LockError),
    /// A file of the run could not be read or written.
    #[error(transparent)]
    File(#[from] topvnav_files::FileError),
    /// The records could not be read or written.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The configuration cannot run (or is not the one the folder's episodes ran with).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The environment could not go on.
    #[error(transparent)]
    Env(#[from] super::environment::EnvError),
    /// The model server did not answer the preflight question.
    #[error(transparent)]
    Preflight(#[from] topvnav_mllm::openai::preflight::PreflightError),
    /// The model server failed the first questions of an episode alike: the run stops.
    #[error("{0}")]
    ModelStop(String),
    /// Anything else, in words.
    #[error("{0}")]
    Other(String),
}

/// How a session runs.
#[derive(Debug, Clone, Copy, Default)]
pub struct SessionOptions {
    /// Discard earlier results (and a cache kept in the folder) instead of resuming.
    pub fresh: bool,
    /// No progress bar.
    pub quiet: bool,
}

/// Said at the start of a run that judges the step budget's forced stop as a stop.
pub const FORCED_STOP_WARNING: &str = "warning: sim.success.forced_stop_counts = true: an episode that runs out of steps is judged as if the agent had stopped (habitat-lab and the paper count it a failure); summary.json marks the run";

/// One run into one folder, from its start to its summary.
pub struct Session {
    run: RunDir,
    _lock: RunLock,
    forced_stop_counts: bool,
    split: String,
    label: String,
    /// The episodes asked for, in their order.
    wanted: Vec<String>,
    finished: Vec<EpisodeRecord>,
    done: HashSet<String>,
    writer: Mutex<std::fs::File>,
    bar: ProgressBar,
    counts: Counts,
    /// The model client's settings, for a run that asks a model server.
    model: Option<topvnav_mllm::OpenAiConfig>,
}

/// What finished episodes add up to so far, for the warnings said while the run goes on.
#[derive(Default)]
struct Counts {
    questions: AtomicU64,
    fallbacks: AtomicU64,
    model_warned: AtomicBool,
    frames: AtomicU64,
    missed: AtomicU64,
    detector_warned: AtomicBool,
}

impl Session {
    /// Takes the folder `out` for a run of `cfg` (labelled `label`) over the episodes
    /// `wanted` of split `split`: locks it, refuses links where its files belong, starts
    /// afresh or reads back what it holds (refusing records of another configuration), and
    /// writes `config.toml`.
    pub fn begin(
        cfg: &EvalConfig,
        split: &str,
        label: &str,
        wanted: Vec<String>,
        out: &Path,
        opts: SessionOptions,
    ) -> Result<Self, RunError> {
        let run = RunDir::new(out);
        let lock = run.lock(|pid| {
            eprintln!("taking over {}: the run that held it (process {pid}) is no longer running", out.display())
        })?;
        run.refuse_links()?;
        // Replies are cached in a folder: a file where it should be would cache nothing.
        if cfg.reasoner.kind == crate::ReasonerKind::Openai && cfg.reasoner.cache != topvnav_mllm::CacheMode::Off {
            let dir = cfg.reasoner.cache_dir.as_ref().map(std::path::PathBuf::from).unwrap_or_else(|| run.cache());
            if let Ok(m) = std::fs::metadata(&dir) {
                if !m.is_dir() {
                    return Err(RunError::Other(format!(
                        "[reasoner] cache_dir: {} is not a folder, so no reply could be cached: name a folder, or set `cache = \"off\"`",
                        dir.display()
                    )));
                }
            }
        }
        let jsonl = run.episodes();
        if opts.fresh {
            std::fs::remove_file(&jsonl).ok();
            // A fresh run asks the model afresh too (a cache named in the configuration is kept).
            if cfg.reasoner.cache_dir.is_none() {
                std::fs::remove_dir_all(run.cache()).ok();
            }
        }
        let loaded = repair_for_resume(&jsonl)?;
        if let Some(w) = loaded.warning(&jsonl) {
            eprintln!("{w} (unreadable lines moved to {})", run.rejected().display());
        }
        let finished = loaded.records;
        if !finished.is_empty() {
            same_configuration(&run, cfg, finished.len())?;
        }
        topvnav_files::write_atomic(&run.config(), toml::to_string(cfg).unwrap_or_default().as_bytes())?;
        if cfg.sim.success.forced_stop_counts {
            eprintln!("{FORCED_STOP_WARNING}");
        }
        let asked: HashSet<&str> = wanted.iter().map(String::as_str).collect();
        let done: HashSet<String> =
            finished.iter().map(|r| r.episode_id.clone()).filter(|id| asked.contains(id.as_str())).collect();
        if !done.is_empty() {
            eprintln!("resuming: {} of {} episodes already in {}", done.len(), wanted.len(), jsonl.display());
        }
        if done.len() < wanted.len() {
            preflight(cfg, &run)?;
        }
        let writer = Mutex::new(topvnav_files::open_append(&jsonl)?);
        let bar = if opts.quiet { ProgressBar::hidden() } else { ProgressBar::new(wanted.len() as u64) };
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} {pos}/{len} episodes [{elapsed_precise} < {eta_precise}] {wide_bar} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_position(done.len() as u64);
        Ok(Self {
            run,
            _lock: lock,
            forced_stop_counts: cfg.sim.success.forced_stop_counts,
            split: split.to_string(),
            label: label.to_string(),
            wanted,
            finished,
            done,
            writer,
            bar,
            counts: Counts::default(),
            model: (cfg.reasoner.kind == crate::config::ReasonerKind::Openai)
                .then(|| crate::assemble::openai_config(cfg, None)),
        })
    }

    /// The run folder.
    pub fn run_dir(&self) -> &RunDir {
        &self.run
    }

    /// The progress bar (a runner that talks to servers shows their calls on it).
    pub fn bar(&self) -> &ProgressBar {
        &self.bar
    }

    /// Whether episode `id` is already finished in the folder.
    pub fn is_done(&self, id: &str) -> bool {
        self.done.contains(id)
    }

    /// The episodes still to run, in their order.
    pub fn todo(&self) -> Vec<String> {
        self.wanted.iter().filter(|id| !self.done.contains(*id)).cloned().collect()
    }

    /// Appends the record of an episode that just finished (flushed, so a killed run loses
    /// at most the episodes it was in), says once when the model or the detector has
    /// mostly failed so far, and moves the bar. Safe from many threads.
    pub fn finish(&self, record: &EpisodeRecord) -> Result<(), RunError> {
        {
            let mut f = self.writer.lock().map_err(|_| RunError::Other("the records' writer is poisoned".into()))?;
            append_record(&mut *f, record).map_err(|e| {
                std::io::Error::new(e.kind(), format!("cannot append to {}: {e}", self.run.episodes().display()))
            })?;
        }
        let c = &self.counts;
        let (frames, missed) = (u64::from(record.detector_frames), u64::from(record.detector_failed_frames));
        let (frames, missed) =
            (c.frames.fetch_add(frames, Relaxed) + frames, c.missed.fetch_add(missed, Relaxed) + missed);
        if frames > 0 && missed as f64 > FALLBACK_WARNING * frames as f64 && !c.detector_warned.swap(true, Relaxed) {
            self.bar.println(format!(
                "warning: the detector gave no answer for {missed} of {frames} frames so far (counted per episode)"
            ));
        }
        let (q, f) = model_fallbacks(record);
        let (q, f) = (c.questions.fetch_add(q, Relaxed) + q, c.fallbacks.fetch_add(f, Relaxed) + f);
        if q > 0 && f as f64 > FALLBACK_WARNING * q as f64 {
            if !c.model_warned.swap(true, Relaxed) {
                self.bar.println(format!(
                    "warning: the model failed on {f} of {q} questions so far; the built-in reasoner answers those (counted per episode)"
                ));
            }
            self.bar.set_message(format!("model fallbacks {:.0}%", 100.0 * f as f64 / q as f64));
        }
        self.bar.inc(1);
        Ok(())
    }

    /// Ends the run with the records of the episodes it ran: the summary over every wanted
    /// episode the folder now holds (in the episodes' order) is written as `summary.json`,
    /// its warnings said on standard error, and returned.
    pub fn end(self, ran: Vec<EpisodeRecord>) -> Result<Summary, RunError> {
        self.bar.finish_and_clear();
        let order: HashMap<&str, usize> = self.wanted.iter().enumerate().map(|(i, id)| (id.as_str(), i)).collect();
        let mut records = self.finished;
        records.extend(ran);
        records.retain(|r| order.contains_key(r.episode_id.as_str()));
        records.sort_by_key(|r| order.get(r.episode_id.as_str()).copied().unwrap_or(usize::MAX));
        let mut summary = summarise(&self.split, &self.label, &records);
        summary.forced_stop_counts = self.forced_stop_counts;
        if let Some(model) = &self.model {
            summary.model_answered = Some(summary.fallback_share <= crate::record::MODEL_ANSWERED_SHARE);
            summary.structured_refused = topvnav_mllm::openai::structured_refusal(model);
        }
        let json = serde_json::to_string_pretty(&summary).map_err(|e| RunError::Other(e.to_string()))?;
        topvnav_files::write_atomic(&self.run.summary(), json.as_bytes())?;
        for w in summary.warnings() {
            eprintln!("{w}");
        }
        Ok(summary)
    }
}

/// The preflight question of a model run ([`crate::assemble::preflight`]), unless the run's
/// reply cache already holds replies: a rerun of cached questions needs no server (and
/// sends nothing); a question the cache misses still fails loudly (see
/// [`topvnav_mllm::fallback`]).
fn preflight(cfg: &EvalConfig, run: &RunDir) -> Result<(), RunError> {
    let cache = crate::assemble::openai_config(cfg, Some(run.root())).cache;
    let cached = cache.and_then(|(d, _)| std::fs::read_dir(d).ok()).is_some_and(|mut d| d.next().is_some());
    if !cached {
        crate::assemble::preflight(cfg)?;
    }
    Ok(())
}

/// Refuses to resume `run`, which holds `n` finished episodes, under a configuration other
/// than the one its `config.toml` says they ran with: the records would mix two agents.
pub fn same_configuration(run: &RunDir, cfg: &EvalConfig, n: usize) -> Result<(), RunError> {
    let path = run.config();
    if !path.exists() {
        return Ok(());
    }
    let fix = "pass --fresh to start over, or choose another --out";
    let before = EvalConfig::load(&path).map_err(|e| {
        RunError::Other(format!(
            "cannot tell which configuration ran the {n} episodes in {} ({e}); {fix}",
            run.root().display()
        ))
    })?;
    match before.first_difference(cfg) {
        Some(d) => Err(RunError::Other(format!(
            "{} holds {n} episodes run with another configuration ({} differs: {d}, before vs now); {fix}",
            run.root().display(),
            path.display()
        ))),
        None => Ok(()),
    }
}
