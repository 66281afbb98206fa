//! `topvnav eval`: run an agent over a split, in parallel, resumably, and report metrics;
//! `topvnav merge` joins the results of shards; `topvnav demo` runs one episode with
//! pictures.

use crate::images::save_rgb;
use anyhow::{bail, Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering::Relaxed};
use std::sync::Mutex;
use std::time::{Duration, Instant};
use topvnav_core::habitat::EpisodeFrame;
use topvnav_core::reasoning::decision::DecisionLog;
use topvnav_core::reasoning::ptd::Fusion;
use topvnav_core::WorldPoint;
use topvnav_eval::config::{ConfigError, DetectorKind};
use topvnav_eval::record::{append_record, write_records, Timing};
use topvnav_eval::run_dir::RunDir;
use topvnav_eval::{
    assemble, load_finished, read_records, repair_for_resume, summarise, EpisodeRecord, EvalConfig, Means,
    ReasonerKind, Summary, PRESETS,
};
use topvnav_mllm::openai::Reasoning;
use topvnav_mllm::CacheMode;
use topvnav_sim::oracle::oracle_action;
use topvnav_sim::plan::{draw_plan, PlanMarks};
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
    cfg.validate().map_err(|e| match (a.beta, e) {
        (Some(b), ConfigError::Key { key, message, .. }) if key == "topvnav.fusion.beta" => {
            anyhow::anyhow!("--beta {b}: {message} (topvnav.fusion.beta)")
        }
        (_, e) => e.into(),
    })?;
    Ok(cfg)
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
    if cfg.sim.success.forced_stop_counts {
        eprintln!("{FORCED_STOP_WARNING}");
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
    // A split file may hold episodes its scenes cannot play: all of them are named now,
    // rather than the run dying at the first (built-in splits are valid by construction).
    let remote = cfg.reasoner.kind == ReasonerKind::Openai || cfg.detector.kind == DetectorKind::Http;
    let opts = RunOptions {
        jobs: a.concurrency.or(remote.then_some(REMOTE_CONCURRENCY)),
        remote,
        quiet: a.quiet,
        fresh: a.fresh,
        save_maps: a.save_maps,
        gif: a.gif,
        houses: HouseCache::default(),
        oracle: a.oracle,
    };
    if !topvnav_sim::episode::BUILTIN_SPLITS.iter().any(|s| s.name == a.split) {
        check_episodes(&cfg, &episodes, &base, &opts.houses)?;
    }
    let label = if a.oracle { "oracle".to_string() } else { assemble::label(&cfg, a.preset.as_deref()) };
    let summary = run_episodes(&cfg, &split.name, &label, &episodes, &base, &a.out, &opts)?;
    print_table(&summary);
    for w in summary.warnings() {
        eprintln!("{w}");
    }
    println!("results: {} and {}", a.out.join("episodes.jsonl").display(), a.out.join("summary.json").display());
    Ok(())
}

/// Loads every episode's scene and starts it once; every episode that cannot be played is
/// listed in one error.
fn check_episodes(cfg: &EvalConfig, episodes: &[Episode], base: &Path, houses: &HouseCache) -> Result<()> {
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
    bail!("{} of {} episodes cannot be played; nothing was run:\n  {}", bad.len(), episodes.len(), bad.join("\n  "))
}

/// Said at the start of a run that judges the step budget's forced stop as a stop.
pub const FORCED_STOP_WARNING: &str = "warning: sim.success.forced_stop_counts = true: an episode that runs out of steps is judged as if the agent had stopped (habitat-lab and the paper count it a failure); summary.json marks the run";

/// The most episodes run in parallel: each holds a simulator, an agent and a thread.
const MAX_JOBS: usize = 256;

/// How `run_episodes` runs.
pub struct RunOptions {
    /// Parallel episodes.
    pub jobs: Option<usize>,
    /// No progress bar.
    pub quiet: bool,
    /// Discard earlier results.
    pub fresh: bool,
    /// Keep decision pictures.
    pub save_maps: bool,
    /// Write an animated GIF per episode.
    pub gif: bool,
    /// The houses, built once per scene (and shared with the split check).
    pub houses: HouseCache,
    /// Walk with the privileged shortest-path follower instead of the agent.
    pub oracle: bool,
    /// The agent talks to a server (a model or a detector): episodes waiting on it hold no
    /// core ([`topvnav_mllm::gate`]).
    pub remote: bool,
}

/// Episodes in flight by default against a server: enough to keep a GPU server busy from a
/// small client.
pub const REMOTE_CONCURRENCY: usize = 32;

/// A thread that shows the server calls in flight and their rate on `bar` every second,
/// until told to stop.
fn server_ticker(bar: ProgressBar) -> (std::sync::Arc<AtomicBool>, std::thread::JoinHandle<()>) {
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let handle = std::thread::spawn(move || {
        let (t0, c0) = (Instant::now(), topvnav_mllm::gate::calls());
        while !flag.load(Relaxed) {
            std::thread::sleep(Duration::from_millis(250));
            let rate = (topvnav_mllm::gate::calls() - c0) as f64 / t0.elapsed().as_secs_f64().max(1e-3);
            bar.set_message(format!("server calls in flight {}, {rate:.1}/s", topvnav_mllm::gate::in_flight()));
        }
    });
    (stop, handle)
}

/// Refuses to resume `run`, which holds `n` finished episodes, under a configuration other
/// than the one its `config.toml` says they ran with: the records would mix two agents.
fn same_configuration(run: &RunDir, cfg: &EvalConfig, n: usize) -> Result<()> {
    let path = run.config();
    if !path.exists() {
        return Ok(());
    }
    let fix = "pass --fresh to start over, or choose another --out";
    let before = EvalConfig::load(&path).with_context(|| {
        format!("cannot tell which configuration ran the {n} episodes in {}; {fix}", run.root().display())
    })?;
    if let Some(d) = before.first_difference(cfg) {
        bail!(
            "{} holds {n} episodes run with another configuration ({} differs: {d}, before vs now); {fix}",
            run.root().display(),
            path.display()
        );
    }
    Ok(())
}

/// Runs `episodes` (skipping those already finished in `out`), writes the records and
/// the summary, and returns the summary.
pub fn run_episodes(
    cfg: &EvalConfig,
    split: &str,
    label: &str,
    episodes: &[Episode],
    base: &Path,
    out: &Path,
    opts: &RunOptions,
) -> Result<Summary> {
    let run = RunDir::new(out);
    let _lock = run.lock(|pid| {
        eprintln!("taking over {}: the run that held it (process {pid}) is no longer running", out.display())
    })?;
    run.refuse_links()?;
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
    let wanted: HashSet<&str> = episodes.iter().map(|e| e.id.as_str()).collect();
    let done: HashSet<String> =
        finished.iter().filter(|r| wanted.contains(r.episode_id.as_str())).map(|r| r.episode_id.clone()).collect();
    let todo: Vec<&Episode> = episodes.iter().filter(|e| !done.contains(&e.id)).collect();
    if !done.is_empty() {
        eprintln!("resuming: {} of {} episodes already in {}", done.len(), episodes.len(), jsonl.display());
    }
    let file = topvnav_files::open_append(&jsonl)?;
    let writer = Mutex::new(file);
    let bar = if opts.quiet { ProgressBar::hidden() } else { ProgressBar::new(episodes.len() as u64) };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {pos}/{len} episodes [{elapsed_precise} < {eta_precise}] {wide_bar} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(done.len() as u64);
    let (asked, failed, warned) = (AtomicU64::new(0), AtomicU64::new(0), AtomicBool::new(false));
    let (seen_frames, missed_frames, detector_warned) = (AtomicU64::new(0), AtomicU64::new(0), AtomicBool::new(false));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(opts.jobs.unwrap_or(0)).build()?;
    // Against a server, as many episodes compute at once as there are cores; the others
    // wait on the server or for a core.
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    topvnav_mllm::gate::install(opts.remote.then_some(cores));
    let ticker = opts.remote.then(|| server_ticker(bar.clone()));
    let results: Vec<Result<EpisodeRecord>> = pool.install(|| {
        todo.par_iter()
            .map(|ep| {
                let _core = topvnav_mllm::gate::hold();
                let house = opts.houses.get(&ep.scene, base, &cfg.sim.body).map_err(anyhow::Error::msg)?;
                let dir = run.episode(&ep.id);
                let maps = opts.save_maps.then(|| dir.clone());
                let gif = opts.gif.then(|| dir.join("episode.gif"));
                let record = run_episode(house, cfg, ep, &run, maps.as_deref(), gif.as_deref(), opts.oracle)?;
                {
                    let mut f = writer.lock().map_err(|_| anyhow::anyhow!("writer poisoned"))?;
                    append_record(&mut *f, &record).with_context(|| format!("cannot append to {}", jsonl.display()))?;
                }
                let (frames, missed) = (
                    seen_frames.fetch_add(u64::from(record.detector_frames), Relaxed) + u64::from(record.detector_frames),
                    missed_frames.fetch_add(u64::from(record.detector_failed_frames), Relaxed)
                        + u64::from(record.detector_failed_frames),
                );
                if frames > 0
                    && missed as f64 > topvnav_eval::record::FALLBACK_WARNING * frames as f64
                    && !detector_warned.swap(true, Relaxed)
                {
                    bar.println(format!("warning: the detector gave no answer for {missed} of {frames} frames so far (counted per episode)"));
                }
                let (c, f) = topvnav_eval::record::model_fallbacks(&record);
                let (calls, fell) = (asked.fetch_add(c, Relaxed) + c, failed.fetch_add(f, Relaxed) + f);
                if calls > 0 && fell as f64 > topvnav_eval::record::FALLBACK_WARNING * calls as f64 {
                    if !warned.swap(true, Relaxed) {
                        bar.println(format!("warning: the model failed on {fell} of {calls} questions so far; the built-in reasoner answers those (counted per episode)"));
                    }
                    bar.set_message(format!("model fallbacks {:.0}%", 100.0 * fell as f64 / calls as f64));
                }
                bar.inc(1);
                Ok(record)
            })
            .collect()
    });
    topvnav_mllm::gate::install(None);
    if let Some((stop, handle)) = ticker {
        stop.store(true, Relaxed);
        handle.join().ok();
    }
    bar.finish_and_clear();
    let mut records = finished;
    for r in results {
        records.push(r?);
    }
    records.retain(|r| wanted.contains(r.episode_id.as_str()));
    let order: HashMap<&str, usize> = episodes.iter().enumerate().map(|(i, e)| (e.id.as_str(), i)).collect();
    records.sort_by_key(|r| order.get(r.episode_id.as_str()).copied().unwrap_or(usize::MAX));
    let mut summary = summarise(split, label, &records);
    summary.forced_stop_counts = cfg.sim.success.forced_stop_counts;
    topvnav_files::write_atomic(&run.summary(), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(summary)
}

fn run_episode(
    house: std::sync::Arc<topvnav_sim::House>,
    cfg: &EvalConfig,
    ep: &Episode,
    run: &RunDir,
    maps: Option<&Path>,
    gif: Option<&Path>,
    oracle: bool,
) -> Result<EpisodeRecord> {
    let t0 = Instant::now();
    // Colour is drawn only for those who read it: a detection server and the animation.
    let mut sim = cfg.sim;
    sim.sensors.colour = cfg.detector.kind == DetectorKind::Http || gif.is_some();
    let mut env = Env::new(house, sim, ep.clone())?;
    let mut agent = assemble::agent(cfg, ep.goal, &ep.id, run.root())?;
    let (mut t_sim, mut t_agent) = (Duration::ZERO, Duration::ZERO);
    let mut trajectory: Vec<WorldPoint> = vec![env.position()];
    let mut goals: Vec<WorldPoint> = Vec::new();
    let mut actions = Vec::new();
    if maps.is_some() || gif.is_some() {
        run.create_episode(&ep.id)?;
    }
    let mut animation = gif.map(crate::animation::Animation::create).transpose()?;
    while env.end().is_none() {
        let t = Instant::now();
        let before = agent.decisions;
        let action = if oracle { oracle_action(&env) } else { agent.act(env.observation()) };
        actions.push(action);
        t_agent += t.elapsed();
        if agent.decisions > before {
            if let Some(g) = agent.current_goal() {
                // The agent's moving location is in its map frame; the picture is the world's.
                goals.push(EpisodeFrame { start: ep.start }.to_world(agent.map_to_input(g.goal)));
            }
            if let (Some(dir), Some(log)) = (maps, agent.selector().last_log()) {
                save_decision(dir, log)?;
            }
        }
        let t = Instant::now();
        env.step(action);
        t_sim += t.elapsed();
        trajectory.push(env.position());
        if let Some(a) = animation.as_mut() {
            a.frame(env.observation(), &agent)?;
        }
    }
    if let Some(a) = animation {
        a.finish()?;
    }
    // Every episode keeps its trajectory (small JSON) for the report; the picture of it is
    // drawn now with --save-maps, or later by `topvnav report`.
    let traj_dir = run.create_episode(&ep.id)?;
    let record = TrajectoryFile {
        scene: ep.scene.clone(),
        goal: ep.goal,
        start: ep.start,
        positions: trajectory.iter().map(|p| [p.x, p.y]).collect(),
        goals: goals.iter().map(|p| [p.x, p.y]).collect(),
        actions,
    };
    topvnav_files::write_atomic(&traj_dir.join("trajectory.json"), serde_json::to_string(&record)?.as_bytes())?;
    if maps.is_some() {
        save_rgb(&trajectory_picture(&env.house().world, &record).image, &traj_dir.join("trajectory.png"))?;
    }
    let timing = Timing { sim: t_sim.as_secs_f64(), agent: t_agent.as_secs_f64(), total: t0.elapsed().as_secs_f64() };
    Ok(topvnav_eval::record_of(&env, &agent, timing))
}

/// One episode's walk, as `maps/EPISODE/trajectory.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrajectoryFile {
    /// The house.
    pub scene: topvnav_sim::SceneRef,
    /// The goal category.
    pub goal: topvnav_core::Category,
    /// The start pose.
    pub start: topvnav_core::Pose,
    /// Positions after every step, the start first.
    pub positions: Vec<[f64; 2]>,
    /// Each decision's moving location.
    pub goals: Vec<[f64; 2]>,
    /// The actions taken, in order.
    #[serde(default)]
    pub actions: Vec<topvnav_core::Action>,
}

/// The trajectory over the ground-truth plan: start (green), path (blue), stop point, the
/// goal's instances (red outlines) and each decision's moving location (orange rings).
pub fn trajectory_picture(world: &topvnav_sim::World, t: &TrajectoryFile) -> topvnav_core::prompting::canvas::Canvas {
    let marks = PlanMarks {
        start: Some(t.start),
        goal: Some(t.goal),
        trajectory: t.positions.iter().map(|p| WorldPoint::new(p[0], p[1])).collect(),
    };
    let (mut plan, view) = draw_plan(world, 60.0, &marks);
    for g in &t.goals {
        let (x, y) = view.px(WorldPoint::new(g[0], g[1]));
        plan.ring(x, y, 6.0, 2.0, [255, 130, 0]);
    }
    plan
}

/// Writes one decision: the AVPG image, the DMS view, the value map, and the answers.
fn save_decision(dir: &Path, log: &DecisionLog) -> Result<()> {
    let stem = dir.join(format!("decision-{:03}", log.step));
    save_rgb(&log.full.0, &stem.with_extension("avpg.png"))?;
    if let Some((_, img, _)) = &log.zoom {
        save_rgb(img, &stem.with_extension("dms.png"))?;
    }
    if let Some(img) = log.value_map_picture() {
        save_rgb(&img, &stem.with_extension("value.png"))?;
    }
    let json = assemble::decision_json(log);
    Ok(topvnav_files::write_atomic(&stem.with_extension("json"), serde_json::to_string_pretty(&json)?.as_bytes())?)
}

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

/// Join the results of shards (`topvnav eval --shard I/N` runs) into one folder. The inputs
/// are only read; the output folder is locked as `eval` locks it, and an output that
/// already holds records is refused unless `--append` keeps them.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Result folders to join (each a `topvnav eval --out` folder; never the output itself).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Keep the records already in OUT and add those of the inputs that it lacks (an
    /// episode already there is not taken again); without it, an OUT with records is refused.
    #[arg(long)]
    pub append: bool,
}

/// Whether two paths name the same folder (both resolved; a missing one is itself).
fn same_folder(a: &Path, b: &Path) -> bool {
    let resolve = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    resolve(a) == resolve(b)
}

pub fn merge(a: MergeArgs) -> Result<()> {
    if let Some(same) = a.inputs.iter().find(|i| same_folder(i, &a.out)) {
        bail!(
            "{} is both an input and --out: merge writes a new folder from its inputs (or adds to one with --append, not listed among them)",
            same.display()
        );
    }
    let run = RunDir::new(&a.out);
    let _lock = run.lock(|pid| {
        eprintln!("taking over {}: the run that held it (process {pid}) is no longer running", a.out.display())
    })?;
    run.refuse_links()?;
    // What the output holds already: kept only with --append, its bad lines moved aside as
    // a resuming `eval` moves them.
    let existing = if a.append { repair_for_resume(&run.episodes())? } else { read_records(&run.episodes())? };
    if !existing.records.is_empty() && !a.append {
        bail!(
            "{} already holds {} episode records; pass --append to keep them and add the inputs' others, or choose another --out",
            run.episodes().display(),
            existing.records.len()
        );
    }
    if let Some(w) = existing.warning(&run.episodes()) {
        eprintln!("{w} (unreadable lines moved to {})", run.rejected().display());
    }
    let mut seen: HashSet<String> = existing.records.iter().map(|r| r.episode_id.clone()).collect();
    let mut all = existing.records;
    let (mut split, mut label, mut config): (Option<String>, Option<String>, Option<(PathBuf, EvalConfig)>) =
        (None, None, None);
    for dir in &a.inputs {
        let recs = load_finished(&dir.join("episodes.jsonl"))?;
        if recs.is_empty() {
            bail!("{} has no episodes.jsonl with results", dir.display());
        }
        if let Ok(text) = topvnav_files::read_own_text(&dir.join("summary.json"), topvnav_files::Kind::Summary) {
            if let Ok(s) = serde_json::from_str::<Summary>(&text) {
                split.get_or_insert(s.split);
                label.get_or_insert(s.agent);
            }
        }
        // Shards of one run share one configuration; results of two are not one run.
        let path = dir.join("config.toml");
        if path.exists() {
            let cfg = EvalConfig::load(&path)?;
            match &config {
                Some((first, c)) => {
                    if let Some(d) = c.first_difference(&cfg) {
                        bail!(
                            "{} and {} hold runs of different configurations ({d}); merge joins shards of one run",
                            first.display(),
                            path.display()
                        );
                    }
                }
                None => config = Some((path, cfg)),
            }
        }
        for r in recs {
            if seen.insert(r.episode_id.clone()) {
                all.push(r);
            }
        }
    }
    all.sort_by(|x, y| x.episode_id.cmp(&y.episode_id));
    if let Some((_, cfg)) = &config {
        if run.config().exists() {
            same_configuration(&run, cfg, all.len())?;
        }
        topvnav_files::write_atomic(&run.config(), toml::to_string(cfg).unwrap_or_default().as_bytes())?;
    }
    write_records(&run.episodes(), &all)?;
    let mut summary = summarise(split.as_deref().unwrap_or_default(), label.as_deref().unwrap_or_default(), &all);
    summary.forced_stop_counts = config.as_ref().is_some_and(|(_, c)| c.sim.success.forced_stop_counts);
    topvnav_files::write_atomic(&run.summary(), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    print_table(&summary);
    Ok(())
}

/// One episode with pictures: every decision's AVPG image, DMS view and value map, and the
/// trajectory over the ground-truth plan.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// A built-in split or a split file.
    #[arg(long, default_value = "val-mini")]
    pub split: String,
    /// The episode: its index in the split, or its id.
    #[arg(long, default_value = "0")]
    pub episode: String,
    /// Who decides (overrides the configuration's `[reasoner] kind`).
    #[arg(long, value_enum)]
    pub reasoner: Option<ReasonerKind>,
    /// A TOML configuration file, as for `eval` (see docs/config.md): to look at one
    /// episode of a run with the same settings, pass the run's `OUT/config.toml`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Presets, as for `eval` (`--list-presets` there lists them).
    #[arg(long)]
    pub preset: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
}

pub fn demo(a: DemoArgs) -> Result<()> {
    let split = Split::named_or_file(&a.split)?;
    let ep = split.episode(&a.episode).map_err(anyhow::Error::msg)?.clone();
    let mut cfg = config_with(a.config.as_deref(), a.preset.as_deref())?;
    if let Some(k) = a.reasoner {
        cfg.reasoner.kind = k;
    }
    let base = Path::new(&a.split).parent().map(Path::to_path_buf).unwrap_or_default();
    let opts = RunOptions {
        jobs: Some(1),
        quiet: true,
        fresh: true,
        save_maps: true,
        gif: true,
        houses: HouseCache::default(),
        oracle: false,
        remote: false,
    };
    let summary = run_episodes(
        &cfg,
        &split.name,
        &assemble::label(&cfg, a.preset.as_deref()),
        std::slice::from_ref(&ep),
        &base,
        &a.out,
        &opts,
    )?;
    let dir = topvnav_eval::episode_dir(&a.out, &ep.id);
    println!(
        "episode {} (find a {}): {} — SPL {:.3}",
        ep.id,
        ep.goal,
        if summary.overall.sr > 0.0 { "success" } else { "failure" },
        summary.overall.spl
    );
    println!("decision images (avpg, dms, value map, answers): {}", dir.display());
    println!("trajectory over the ground-truth plan: {}", dir.join("trajectory.png").display());
    Ok(())
}
