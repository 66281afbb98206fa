//! The built-in simulator in the evaluation loop: its [`Env`] as an [`Environment`], and a
//! whole split run over it in parallel (what `topvnav eval` and the Python runner's
//! `--simulator topvnav-sim` do).

use super::environment::{EnvError, Environment, Outcome};
use super::episode::{run_episode, EpisodeInfo, Policy, Watcher};
use super::session::{RunError, Session, SessionOptions};
use crate::config::{DetectorKind, EvalConfig};
use crate::record::{EpisodeRecord, Summary};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
use std::sync::Arc;
use std::time::{Duration, Instant};
use topvnav_core::{Action, Observation, Pose, WorldPoint};
use topvnav_sim::{Env, Episode, HouseCache};

/// An episode of the built-in simulator.
pub struct BuiltinEnv(pub Env);

impl Environment for BuiltinEnv {
    fn observe<R>(&mut self, f: impl FnOnce(&Observation) -> R) -> Result<R, EnvError> {
        Ok(f(self.0.observation()))
    }

    fn step(&mut self, action: Action) -> Result<(), EnvError> {
        self.0.step(action);
        Ok(())
    }

    fn is_over(&self) -> bool {
        self.0.end().is_some()
    }

    fn position(&self) -> WorldPoint {
        self.0.position()
    }

    fn start(&self) -> Pose {
        self.0.episode().start
    }

    fn outcome(&self, claimed: bool) -> Outcome {
        let env = &self.0;
        let ep = env.episode();
        Outcome {
            episode_id: ep.id.clone(),
            scene: ep.scene.to_string(),
            goal_category: ep.goal.name().to_string(),
            metrics: env.metrics(),
            collisions: env.collisions(),
            end_reason: env.end().unwrap_or(topvnav_sim::env::EndReason::StepLimit),
            goal_seen_step: env.goal_seen_at(),
            stopped_at_false_detection: env.stopped_at_false_detection(claimed),
            unmapped_instances: 0,
        }
    }

    fn oracle_action(&self) -> Option<Action> {
        Some(topvnav_sim::oracle::oracle_action(&self.0))
    }

    fn world(&self) -> Option<&topvnav_sim::World> {
        Some(&self.0.house().world)
    }
}

/// Makes the watcher of an episode, given the episode's folder (the CLI's animation).
pub type WatcherFactory = dyn Fn(&Path) -> Result<Box<dyn Watcher>, EnvError> + Sync;

/// How a split is run on the built-in simulator.
pub struct SplitRun<'a> {
    /// Episodes in flight at once (None: one per core).
    pub jobs: Option<usize>,
    /// The session's options.
    pub session: SessionOptions,
    /// Keep every decision's pictures and answers.
    pub save_maps: bool,
    /// Makes a watcher per episode.
    pub watcher: Option<&'a WatcherFactory>,
    /// The houses, built once per scene (and shared with a check made before).
    pub houses: &'a HouseCache,
    /// The privileged shortest-path follower walks instead of the agent.
    pub oracle: bool,
    /// The agent talks to a server (a model or a detector): episodes waiting on it hold no
    /// core ([`topvnav_mllm::gate`]), and the bar shows the calls.
    pub remote: bool,
    /// Scene files are relative to this folder (the split file's).
    pub base: PathBuf,
}

/// Runs `episodes` of split `split` with `cfg` into `out`, resuming what it holds; returns
/// the summary.
pub fn run_split(
    cfg: &EvalConfig,
    split: &str,
    label: &str,
    episodes: &[Episode],
    out: &Path,
    opts: &SplitRun<'_>,
) -> Result<Summary, RunError> {
    let ids: Vec<String> = episodes.iter().map(|e| e.id.clone()).collect();
    let session = Session::begin(cfg, split, label, ids, out, opts.session)?;
    let todo: Vec<&Episode> = episodes.iter().filter(|e| !session.is_done(&e.id)).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.unwrap_or(0))
        .build()
        .map_err(|e| RunError::Other(e.to_string()))?;
    // Against a server, as many episodes compute at once as there are cores; the others
    // wait on the server or for a core.
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    topvnav_mllm::gate::install(opts.remote.then_some(cores));
    let ticker = opts.remote.then(|| server_ticker(session.bar().clone()));
    let results: Vec<Result<EpisodeRecord, RunError>> = pool.install(|| {
        todo.par_iter()
            .map(|ep| {
                let _core = topvnav_mllm::gate::hold();
                let record = episode(cfg, ep, &session, opts)?;
                session.finish(&record)?;
                Ok(record)
            })
            .collect()
    });
    topvnav_mllm::gate::install(None);
    if let Some((stop, handle)) = ticker {
        stop.store(true, Relaxed);
        handle.join().ok();
    }
    let ran = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    session.end(ran)
}

/// One episode of the built-in simulator.
fn episode(cfg: &EvalConfig, ep: &Episode, session: &Session, opts: &SplitRun<'_>) -> Result<EpisodeRecord, RunError> {
    let house = opts.houses.get(&ep.scene, &opts.base, &cfg.sim.body).map_err(RunError::Other)?;
    let run = session.run_dir();
    // Colour is drawn only for those who read it: a detection server and a watcher.
    let mut sim = cfg.sim;
    sim.sensors.colour = cfg.detector.kind == DetectorKind::Http || opts.watcher.is_some();
    let env = Env::new(house, sim, ep.clone()).map_err(|e| RunError::Other(e.to_string()))?;
    let mut agent = crate::assemble::agent(cfg, ep.goal, &ep.id, run.root())?;
    let watcher = match opts.watcher {
        Some(make) => Some(make(&run.create_episode(&ep.id)?)?),
        None => None,
    };
    let info = EpisodeInfo { id: &ep.id, goal: ep.goal, scene: Some(&ep.scene) };
    let policy = if opts.oracle { Policy::Oracle } else { Policy::Agent };
    run_episode(&mut BuiltinEnv(env), &mut agent, info, run, policy, opts.save_maps, watcher)
}

/// A thread that shows the server calls in flight and their rate on `bar` every quarter
/// second, until told to stop.
fn server_ticker(bar: indicatif::ProgressBar) -> (Arc<AtomicBool>, std::thread::JoinHandle<()>) {
    let stop = Arc::new(AtomicBool::new(false));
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
