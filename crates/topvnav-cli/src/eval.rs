//! `topvnav eval`: run an agent over a split, in parallel, resumably, and report metrics,
//! through the evaluation loop every runner shares ([`topvnav_eval::run`]).

use anyhow::{bail, Context, Result};
use clap::Args;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use topvnav_core::reasoning::ptd::Fusion;
use topvnav_eval::config::{ConfigError, DetectorKind};
use topvnav_eval::run::builtin::{run_split, SplitRun};
use topvnav_eval::run::SessionOptions;
use topvnav_eval::{assemble, EvalConfig, Means, ReasonerKind, Summary, PRESETS};
use topvnav_mllm::openai::Reasoning;
use topvnav_mllm::CacheMode;
use topvnav_sim::{Env, Episode, HouseCache, Split};

/// Run an agent over a split: one JSON line per episode in `OUT/episodes.jsonl`, the summary
/// in `OUT/summary.json` and on the terminal, the resolved configuration in
/// `OUT/config.toml`. An interrupted run resumes where it stopped: finished episodes are kept
/// and never run twice. Settings come from the defaults (this implementation's; `--preset paper` for the
/// paper's setup, docs/deviations.md), then `--config`, then `--preset`, then the flags.
#[derive(Debug, Args, Clone)]
pub struct EvalArgs {
    /// A built-in split (val-mini: 30 episodes, val: 500 HM3D-style, val-mp3d: 500 MP3D-style) or a split file.
    #[arg(long, default_value = "val-mini")]
    pub split: String,
    /// Only the first N episodes of the split.
    #[arg(long)]
    pub limit: Option<usize>,
    /// Run only shard I of N (episodes I, I+N, I+2N, …), e.g. `--shard 3/8` for a batch array job.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Who decides: prior (TopV-Nav with the built-in reasoner), frontier, openai, reader
    /// (TopV-Nav with the built-in picture reader, which sees only the PNG and the prompt).
    #[arg(long, value_enum)]
    pub reasoner: Option<ReasonerKind>,
    /// Drive every episode with the simulator's privileged shortest-path follower instead of
    /// the agent: what a perfect walker scores under the success rule (an upper bound of the
    /// benchmark, not a method; no reasoner is asked).
    #[arg(long)]
    pub oracle: bool,
    /// Presets, applied left to right: `paper` (the paper's setup), the ablation rows, or
    /// several joined by commas (`paper,no-grid`); `--list-presets` lists them.
    #[arg(long)]
    pub preset: Option<String>,
    /// A TOML configuration file (see docs/config.md).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// OpenAI-compatible API root, e.g. http://localhost:8000/v1 (with --reasoner openai).
    #[arg(long)]
    pub base_url: Option<String>,
    /// Model name (with --reasoner openai).
    #[arg(long)]
    pub model: Option<String>,
    /// `image` (TopV-Nav) or `text` (the LLM baseline) for the model.
    #[arg(long)]
    pub reasoning: Option<Reasoning>,
    /// Reply cache: `off`, `read` or `readwrite`.
    #[arg(long)]
    pub cache: Option<CacheMode>,
    /// Switch Dynamic Map Scaling off.
    #[arg(long)]
    pub no_dms: bool,
    /// Switch Potential Target Driven off (go to the best-scored marker).
    #[arg(long)]
    pub no_ptd: bool,
    /// PTD fusion: `gaussian` (Eq. 8) or `max` (the pointwise maximum of the weighted
    /// bumps, the paper's Max variant).
    #[arg(long)]
    pub fusion: Option<Fusion>,
    /// PTD's β (peak of the target's bump).
    #[arg(long)]
    pub beta: Option<f64>,
    /// Who sees: simulated (the semantic image with a real detector's mistakes, the default; docs/detector-model.md), ground_truth (the semantic image as it is: the upper bound) or http (a detection server, --detector-url).
    #[arg(long, value_enum)]
    pub detector: Option<DetectorKind>,
    /// The detection server's endpoint, e.g. http://localhost:8001/detect (docs/detector-protocol.md).
    #[arg(long)]
    pub detector_url: Option<String>,
    /// Episodes in flight at once (default: the core count; with a model server or an HTTP
    /// detector, 32). Against a server, an episode waiting for its answer holds no core: at
    /// most as many episodes as there are cores compute at once. Results never depend on it.
    #[arg(long, visible_alias = "jobs", value_name = "N")]
    pub concurrency: Option<usize>,
    /// Output folder.
    #[arg(long, default_value = "out/eval")]
    pub out: PathBuf,
    /// Start afresh: discard results already in OUT instead of resuming.
    #[arg(long)]
    pub fresh: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Keep every decision's AVPG image, DMS view, value map and answers, and each
    /// episode's trajectory, under OUT/maps/.
    #[arg(long)]
    pub save_maps: bool,
    /// Write an animation per episode (OUT/maps/EPISODE/episode.gif): the egocentric RGB
    /// beside the growing top-view map, one frame per step.
    #[arg(long)]
    pub gif: bool,
    /// List the presets and exit.
    #[arg(long)]
    pub list_presets: bool,
    /// Print the resolved configuration as TOML and exit (a starting point for --config).
    #[arg(long)]
    pub print_config: bool,
}

/// The configuration in `path`, or the defaults when there is none.
/// The defaults, then the configuration file, then the presets: what every command that
/// runs the agent (`eval`, `demo`, `map`) starts from.
pub fn config_with(path: Option<&Path>, presets: Option<&str>) -> Result<EvalConfig> {
    let mut cfg = match path {
        Some(p) => EvalConfig::load(p)?,
        None => EvalConfig::default(),
    };
    if let Some(p) = presets {
        cfg.apply_preset(p)?;
    }
    Ok(cfg)
}

/// The configuration of a run: defaults, then the file, the preset, the flags (each flag's
/// range is its setting's, checked by the one range table).
pub fn resolve(a: &EvalArgs) -> Result<EvalConfig> {
    let mut cfg = config_with(a.config.as_deref(), a.preset.as_deref())?;
    let r = &mut cfg.reasoner;
    if let Some(k) = a.reasoner {
        r.kind = k;
    }
    if a.base_url.is_some() {
        r.openai.base_url = a.base_url.clone();
    }
    if a.model.is_some() {
        r.openai.model = a.model.clone();
    }
    if let Some(m) = a.reasoning {
        r.reasoning = m;
    }
    if let Some(c) = a.cache {
        r.cache = c;
    }
    let t = &mut cfg.topvnav;
    if a.no_dms {
        t.dms = false;
    }
    if a.no_ptd {
        t.ptd = false;
    }
    if let Some(f) = a.fusion {
        t.fusion.mode = f;
    }
    if let Some(b) = a.beta {
        t.fusion.beta = b;
    }
    if let Some(k) = a.detector {
        cfg.detector.kind = k;
    }
    if a.detector_url.is_some() {
        cfg.detector.http.url = a.detector_url.clone();
    }
    // A flag that only matters with another is refused where that other is not in force,
    // never silently ignored.
    if cfg.reasoner.kind != ReasonerKind::Openai {
        for (flag, given) in [("--base-url", a.base_url.is_some()), ("--model", a.model.is_some())] {
            if given {
                bail!(
                    "{flag} is for a model server, but the reasoner is {}: add --reasoner openai, or leave {flag} out",
                    value_name(&cfg.reasoner.kind)
                );
            }
        }
    }
    if a.detector_url.is_some() && cfg.detector.kind != DetectorKind::Http {
        bail!(
            "--detector-url is for a detection server, but the detector is {}: add --detector http, or leave --detector-url out",
            value_name(&cfg.detector.kind)
        );
    }
    cfg.validate().map_err(|e| match (a.beta, e) {
        (Some(b), ConfigError::Key { key, message, .. }) if key == "topvnav.fusion.beta" => {
            anyhow::anyhow!("--beta {b}: {message} (topvnav.fusion.beta)")
        }
        (_, e) => e.into(),
    })?;
    Ok(cfg)
}

/// The command-line word of a choice (`prior`, `ground_truth`).
fn value_name(v: &impl clap::ValueEnum) -> String {
    v.to_possible_value().map_or_else(String::new, |p| p.get_name().to_string())
}

/// Parses `I/N`.
fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, n) = s.split_once('/').context("--shard takes I/N, e.g. 0/4")?;
    let (i, n): (usize, usize) = (
        i.trim().parse().context("--shard: I is not a number")?,
        n.trim().parse().context("--shard: N is not a number")?,
    );
    if n == 0 || i >= n {
        bail!("--shard {s}: need 0 ≤ I < N");
    }
    Ok((i, n))
}

pub fn run(a: EvalArgs) -> Result<()> {
    if a.list_presets {
        for p in PRESETS {
            println!("{:<14} {}", p.name, p.description);
        }
        return Ok(());
    }
    let cfg = resolve(&a)?;
    if a.print_config {
        print!("{}", toml::to_string(&cfg)?);
        return Ok(());
    }
    if let Some(j) = a.concurrency.filter(|j| !(1..=MAX_JOBS).contains(j)) {
        bail!(
            "--concurrency {j}: give 1 to {MAX_JOBS} episodes in flight (this machine has {} cores)",
            rayon::current_num_threads()
        );
    }
    let split = Split::named_or_file(&a.split)?;
    let mut episodes = split.episodes.clone();
    if let Some(n) = a.limit {
        episodes.truncate(n);
    }
    if let Some(s) = &a.shard {
        let (i, n) = parse_shard(s)?;
        episodes = episodes.into_iter().enumerate().filter(|(k, _)| k % n == i).map(|(_, e)| e).collect();
    }
    if episodes.is_empty() {
        bail!("split {} has no episodes to run", split.name);
    }
    let base = Path::new(&a.split).parent().map(Path::to_path_buf).unwrap_or_default();
    let houses = HouseCache::default();
    // A split file may hold episodes its scenes cannot play: all of them are named now,
    // rather than the run dying at the first (built-in splits are valid by construction).
    if !topvnav_sim::episode::BUILTIN_SPLITS.iter().any(|s| s.name == a.split) {
        check_episodes(&a, &cfg, &episodes, &base, &houses)?;
    }
    let remote = cfg.reasoner.kind == ReasonerKind::Openai || cfg.detector.kind == DetectorKind::Http;
    let animation = |dir: &Path| crate::animation::Animation::watcher(&dir.join("episode.gif"));
    let opts = SplitRun {
        jobs: a.concurrency.or(remote.then_some(REMOTE_CONCURRENCY)),
        session: SessionOptions { fresh: a.fresh, quiet: a.quiet },
        save_maps: a.save_maps,
        watcher: a.gif.then_some(&animation as &topvnav_eval::run::builtin::WatcherFactory),
        houses: &houses,
        oracle: a.oracle,
        remote,
        base,
    };
    let label = if a.oracle { "oracle".to_string() } else { assemble::label(&cfg, a.preset.as_deref()) };
    let summary = run_split(&cfg, &split.name, &label, &episodes, &a.out, &opts)?;
    print_table(&summary);
    println!("results: {} and {}", a.out.join("episodes.jsonl").display(), a.out.join("summary.json").display());
    Ok(())
}

/// Loads every episode's scene and starts it once; every episode that cannot be played is
/// listed in one error.
fn check_episodes(
    a: &EvalArgs,
    cfg: &EvalConfig,
    episodes: &[Episode],
    base: &Path,
    houses: &HouseCache,
) -> Result<()> {
    let bad: Vec<String> = episodes
        .par_iter()
        .filter_map(|ep| {
            let house = match houses.get(&ep.scene, base, &cfg.sim.body) {
                Ok(h) => h,
                Err(e) => return Some(format!("{}: {e}", ep.id)),
            };
            Env::new(house, cfg.sim, ep.clone()).err().map(|e| e.to_string())
        })
        .collect();
    if bad.is_empty() {
        return Ok(());
    }
    let mut cmd = format!("topvnav episodes --split {} --out playable.json", a.split);
    if let Some(p) = &a.preset {
        cmd += &format!(" --preset {p}");
    }
    if let Some(c) = &a.config {
        cmd += &format!(" --config {}", c.display());
    }
    bail!(
        "{} of {} episodes cannot be played; nothing was run:\n  {}\n`{cmd}` writes the ones that can be",
        bad.len(),
        episodes.len(),
        bad.join("\n  ")
    )
}

/// The most episodes run in parallel: each holds a simulator, an agent and a thread.
const MAX_JOBS: usize = 256;

/// Episodes in flight by default against a server: enough to keep a GPU server busy from a
/// small client.
pub const REMOTE_CONCURRENCY: usize = 32;

/// Prints a summary as the table `eval`, `merge` and `demo` end with.
pub fn print_table(s: &Summary) {
    println!("{} on {} ({} episodes)", s.agent, s.split, s.overall.episodes);
    println!("{:<18} {:>8} {:>7} {:>7} {:>9} {:>9}", "goal", "episodes", "SR", "SPL", "soft SPL", "DTG (m)");
    let row = |name: &str, m: &Means| {
        println!(
            "{name:<18} {:>8} {:>6.1}% {:>7.3} {:>9.3} {:>9.2}",
            m.episodes,
            100.0 * m.sr,
            m.spl,
            m.soft_spl,
            m.distance_to_goal
        )
    };
    for (cat, m) in &s.per_category {
        row(cat, m);
    }
    row("all", &s.overall);
    for note in s.model_notes() {
        println!("{note}");
    }
    if let Some(l) = &s.legibility {
        println!(
            "legibility of {} images: labels read {:.1}% ({} of {}, {} misread), markers read {:.1}% ({} of {})",
            l.images,
            100.0 * l.label_share(),
            l.labels_read,
            l.labels_present,
            l.labels_misread,
            100.0 * l.marker_share(),
            l.markers_read,
            l.markers_present
        );
    }
}
