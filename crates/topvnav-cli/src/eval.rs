//! `topvnav eval`: run an agent over a split, in parallel, resumably, and report metrics.

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use topvnav_sim::env::EndReason;
use topvnav_sim::oracle::oracle_action;
use topvnav_sim::{Env, Episode, House, HouseCache, SimConfig, Split};

/// The agents `eval` can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentKind {
    /// Nearest-frontier exploration with the local policy and ground-truth detection: the
    /// paper's FBE baseline, a real agent (it sees only RGB-D, semantics and pose).
    Frontier,
    /// The oracle shortest-path follower (privileged: knows the goal region). An upper bound
    /// that validates the simulator and the metrics; not a navigation method.
    Oracle,
}

/// Run an agent over a split of episodes: one JSON line per episode in `OUT/episodes.jsonl`,
/// the summary in `OUT/summary.json` and on the terminal. An interrupted run resumes where
/// it stopped: finished episodes are kept and never run twice.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A built-in split (val-mini: 30 episodes, val: 500 HM3D-style, val-mp3d: 500 MP3D-style) or a split file.
    #[arg(long, default_value = "val-mini")]
    split: String,
    /// Only the first N episodes of the split.
    #[arg(long)]
    limit: Option<usize>,
    /// The agent.
    #[arg(long, value_enum, default_value_t = AgentKind::Frontier)]
    agent: AgentKind,
    /// Episodes run in parallel (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Output folder.
    #[arg(long, default_value = "out/eval")]
    out: PathBuf,
    /// Start afresh: discard results already in OUT instead of resuming.
    #[arg(long)]
    fresh: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

/// One finished episode, as written to `episodes.jsonl`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Episode id.
    pub episode_id: String,
    /// Scene reference.
    pub scene: String,
    /// Goal category.
    pub goal_category: String,
    /// Success.
    pub success: bool,
    /// SPL.
    pub spl: f64,
    /// Soft SPL.
    pub soft_spl: f64,
    /// Geodesic distance to the goal region at the end, metres.
    pub distance_to_goal: f64,
    /// Actions taken.
    pub steps: usize,
    /// Metres walked.
    pub path_length: f64,
    /// Geodesic start-to-goal distance, metres.
    pub geodesic_distance: f64,
    /// Forward steps cut short by obstacles.
    pub collisions: usize,
    /// Why it ended.
    pub end_reason: EndReason,
    /// Wall-clock seconds the episode took.
    pub seconds: f64,
}

/// Mean metrics over a set of episodes.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Means {
    /// Episode count.
    pub episodes: usize,
    /// Success rate.
    pub sr: f64,
    /// Mean SPL.
    pub spl: f64,
    /// Mean soft SPL.
    pub soft_spl: f64,
    /// Mean distance to goal at the end, metres.
    pub distance_to_goal: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// The split evaluated.
    pub split: String,
    /// The agent.
    pub agent: AgentKind,
    /// Over all episodes.
    #[serde(flatten)]
    pub overall: Means,
    /// Per goal category.
    pub per_category: BTreeMap<String, Means>,
}

fn means<'a>(records: impl Iterator<Item = &'a EpisodeRecord>) -> Means {
    let mut m = Means::default();
    for r in records {
        m.episodes += 1;
        m.sr += f64::from(u8::from(r.success));
        m.spl += r.spl;
        m.soft_spl += r.soft_spl;
        m.distance_to_goal += r.distance_to_goal;
    }
    if m.episodes > 0 {
        let n = m.episodes as f64;
        m.sr /= n;
        m.spl /= n;
        m.soft_spl /= n;
        m.distance_to_goal /= n;
    }
    m
}

/// Reads the finished episodes of an earlier run; a torn last line (the run was killed
/// mid-write) is dropped, and the file is rewritten with complete lines only.
fn load_finished(path: &Path) -> Result<Vec<EpisodeRecord>> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(vec![]) };
    let mut out: Vec<EpisodeRecord> = Vec::new();
    let mut dropped = 0;
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        match serde_json::from_str::<EpisodeRecord>(line) {
            Ok(r) if !out.iter().any(|o| o.episode_id == r.episode_id) => out.push(r),
            _ => dropped += 1,
        }
    }
    if dropped > 0 || !text.ends_with('\n') && !text.is_empty() {
        let tmp = path.with_extension("jsonl.tmp");
        let mut body = String::new();
        for r in &out {
            body.push_str(&serde_json::to_string(r)?);
            body.push('\n');
        }
        std::fs::write(&tmp, body).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, path).with_context(|| format!("cannot replace {}", path.display()))?;
    }
    Ok(out)
}

pub fn run(a: EvalArgs) -> Result<()> {
    let split = Split::named_or_file(&a.split)?;
    let base = Path::new(&a.split).parent().map(Path::to_path_buf).unwrap_or_default();
    let mut episodes = split.episodes.clone();
    if let Some(n) = a.limit {
        episodes.truncate(n);
    }
    if episodes.is_empty() {
        bail!("split {} has no episodes to run", split.name);
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let jsonl = a.out.join("episodes.jsonl");
    if a.fresh {
        std::fs::remove_file(&jsonl).ok();
    }
    let finished = load_finished(&jsonl)?;
    let wanted: std::collections::HashSet<&str> = episodes.iter().map(|e| e.id.as_str()).collect();
    let done: std::collections::HashSet<String> =
        finished.iter().filter(|r| wanted.contains(r.episode_id.as_str())).map(|r| r.episode_id.clone()).collect();
    let todo: Vec<Episode> = episodes.iter().filter(|e| !done.contains(&e.id)).cloned().collect();
    if !done.is_empty() {
        eprintln!("resuming: {} of {} episodes already in {}", done.len(), episodes.len(), jsonl.display());
    }
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&jsonl)
        .with_context(|| format!("cannot open {}", jsonl.display()))?;
    let writer = Mutex::new(file);
    let bar = if a.quiet { ProgressBar::hidden() } else { ProgressBar::new(episodes.len() as u64) };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} {pos}/{len} episodes [{elapsed_precise} < {eta_precise}] {wide_bar} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(done.len() as u64);
    let cfg = SimConfig::default();
    let houses = HouseCache::default();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.jobs.unwrap_or(0)).build()?;
    let results: Vec<Result<EpisodeRecord>> = pool.install(|| {
        todo.par_iter()
            .map(|ep| {
                let house = houses.get(&ep.scene, &base, &cfg.agent).map_err(anyhow::Error::msg)?;
                let record = run_episode(house, cfg, ep, a.agent)?;
                let line = serde_json::to_string(&record)? + "\n";
                {
                    let mut f = writer.lock().map_err(|_| anyhow::anyhow!("writer poisoned"))?;
                    f.write_all(line.as_bytes())?;
                    f.flush()?;
                }
                bar.inc(1);
                Ok(record)
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut records = finished;
    for r in results {
        records.push(r?);
    }
    records.retain(|r| wanted.contains(r.episode_id.as_str()));
    let order: HashMap<&str, usize> = episodes.iter().enumerate().map(|(i, e)| (e.id.as_str(), i)).collect();
    records.sort_by_key(|r| order.get(r.episode_id.as_str()).copied().unwrap_or(usize::MAX));
    let mut per_category = BTreeMap::new();
    for cat in records.iter().map(|r| r.goal_category.clone()).collect::<std::collections::BTreeSet<_>>() {
        per_category.insert(cat.clone(), means(records.iter().filter(|r| r.goal_category == cat)));
    }
    let summary = Summary { split: split.name.clone(), agent: a.agent, overall: means(records.iter()), per_category };
    let path = a.out.join("summary.json");
    std::fs::write(&path, serde_json::to_string_pretty(&summary)?)
        .with_context(|| format!("cannot write {}", path.display()))?;
    print_table(&summary);
    println!("results: {} and {}", jsonl.display(), path.display());
    Ok(())
}

fn run_episode(house: Arc<House>, cfg: SimConfig, ep: &Episode, agent: AgentKind) -> Result<EpisodeRecord> {
    let t0 = Instant::now();
    let mut env = Env::new(house, cfg, ep.clone())?;
    let mut nav = (agent == AgentKind::Frontier).then(|| {
        topvnav_core::agent::Agent::new(
            topvnav_core::agent::AgentConfig::default(),
            ep.goal,
            Box::new(topvnav_core::agent::NearestFrontier),
            Box::new(topvnav_core::detection::GroundTruthDetector::default()),
        )
    });
    while env.end().is_none() {
        let action = match nav.as_mut() {
            Some(a) => a.act(env.observation()),
            None => oracle_action(&env),
        };
        env.step(action);
    }
    let m = env.metrics();
    Ok(EpisodeRecord {
        episode_id: ep.id.clone(),
        scene: ep.scene.to_string(),
        goal_category: ep.goal.name().to_string(),
        success: m.success,
        spl: m.spl,
        soft_spl: m.soft_spl,
        distance_to_goal: m.distance_to_goal,
        steps: m.steps,
        path_length: m.path_length,
        geodesic_distance: m.geodesic_distance,
        collisions: env.collisions(),
        end_reason: env.end().unwrap_or(EndReason::StepLimit),
        seconds: t0.elapsed().as_secs_f64(),
    })
}

fn print_table(s: &Summary) {
    println!("{} on {} ({} episodes)", format!("{:?}", s.agent).to_lowercase(), s.split, s.overall.episodes);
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
}
