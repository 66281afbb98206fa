//! One episode, whoever simulates it: the agent (or the privileged oracle, or a replay of
//! earlier actions) acts until the environment says the episode is over, timed apart from
//! the environment; every decision's moving location is kept for the trajectory (with
//! `--save-maps` the decision's pictures and answers too), and the record joins the
//! environment's measurements to the agent's counts.

use super::environment::{EnvError, Environment};
use super::session::RunError;
use crate::assemble;
use crate::record::{record_of, EpisodeRecord, Timing};
use crate::run_dir::RunDir;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::{Duration, Instant};
use topvnav_core::acting::agent::Agent;
use topvnav_core::habitat::EpisodeFrame;
use topvnav_core::reasoning::decision::DecisionLog;
use topvnav_core::{Action, Category, Observation, Pose, WorldPoint};

/// Who chooses the actions.
#[derive(Debug, Clone, Copy)]
pub enum Policy<'a> {
    /// The agent.
    Agent,
    /// The environment's privileged shortest-path follower: what a perfect walker scores
    /// under the success rule (an upper bound of the benchmark, not a method).
    Oracle,
    /// The actions of an earlier run of this episode, in order (then stop): the same walk,
    /// measured again.
    Replay(&'a [Action]),
}

/// Something that looks at every step as it happens (the CLI's animation).
pub trait Watcher {
    /// After each step: the new observation and the agent.
    fn after_step(&mut self, obs: &Observation, agent: &Agent) -> Result<(), EnvError>;
    /// Once the episode is over.
    fn finish(self: Box<Self>) -> Result<(), EnvError>;
}

/// One episode's walk, as `maps/EPISODE/trajectory.json`: what `topvnav report` draws and
/// what a replay plays back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryFile {
    /// The house, when it is one of the built-in simulator's (a generated house or a scene
    /// file); absent for habitat-sim's scenes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<topvnav_sim::SceneRef>,
    /// The goal category.
    pub goal: Category,
    /// The start pose, world frame.
    pub start: Pose,
    /// Positions after every step, the start first.
    pub positions: Vec<[f64; 2]>,
    /// Each decision's moving location.
    pub goals: Vec<[f64; 2]>,
    /// The actions taken, in order.
    #[serde(default)]
    pub actions: Vec<Action>,
}

impl TrajectoryFile {
    /// Reads one (bounded, a link refused).
    pub fn load(path: &Path) -> Result<Self, RunError> {
        let text = topvnav_files::read_own_text(path, topvnav_files::Kind::Trajectory)?;
        serde_json::from_str(&text).map_err(|e| RunError::Other(format!("{}: {e}", path.display())))
    }
}

/// What the episode is, as the run knows it.
#[derive(Debug, Clone, Copy)]
pub struct EpisodeInfo<'a> {
    /// Its id (its folder, its record, the simulated detector's draws).
    pub id: &'a str,
    /// What the agent looks for.
    pub goal: Category,
    /// The built-in simulator's house, where it is one.
    pub scene: Option<&'a topvnav_sim::SceneRef>,
}

/// Runs one episode in `env` with `agent` choosing (or `policy`'s other chooser), keeping
/// its trajectory in `run` (and with `save_maps` every decision's pictures), `watcher`
/// seeing every step; returns its record.
pub fn run_episode<E: Environment>(
    env: &mut E,
    agent: &mut Agent,
    episode: EpisodeInfo<'_>,
    run: &RunDir,
    policy: Policy<'_>,
    save_maps: bool,
    mut watcher: Option<Box<dyn Watcher>>,
) -> Result<EpisodeRecord, RunError> {
    let t0 = Instant::now();
    let (mut t_sim, mut t_agent) = (Duration::ZERO, Duration::ZERO);
    let frame = EpisodeFrame { start: env.start() };
    let mut trajectory: Vec<WorldPoint> = vec![env.position()];
    let (mut goals, mut actions) = (Vec::new(), Vec::new());
    let dir = run.episode(episode.id);
    if save_maps || watcher.is_some() {
        run.create_episode(episode.id)?;
    }
    while !env.is_over() {
        let t = Instant::now();
        let before = agent.decisions;
        let action = match policy {
            Policy::Agent => env.observe(|obs| agent.act(obs))?,
            Policy::Oracle => env
                .oracle_action()
                .ok_or_else(|| RunError::Other("the oracle walks only in the built-in simulator".into()))?,
            Policy::Replay(earlier) => earlier.get(actions.len()).copied().unwrap_or(Action::Stop),
        };
        actions.push(action);
        t_agent += t.elapsed();
        if agent.decisions > before {
            if let Some(g) = agent.current_goal() {
                // The agent's moving location is in its map frame; the picture is the world's.
                goals.push(frame.to_world(agent.map_to_input(g.goal)));
            }
            if let (true, Some(log)) = (save_maps, agent.selector().last_log()) {
                save_decision(&dir, log)?;
            }
            if let Some(why) = agent.selector().stats().stop {
                return Err(RunError::ModelStop(why));
            }
        }
        let t = Instant::now();
        env.step(action)?;
        t_sim += t.elapsed();
        trajectory.push(env.position());
        if let Some(w) = watcher.as_mut() {
            let a: &Agent = agent;
            env.observe(|obs| w.after_step(obs, a))??;
        }
    }
    if let Some(w) = watcher {
        w.finish()?;
    }
    // Every episode keeps its trajectory (small JSON) for the report and for a replay; the
    // picture of it is drawn now with --save-maps, or later by `topvnav report`.
    let dir = run.create_episode(episode.id)?;
    let walk = TrajectoryFile {
        scene: episode.scene.cloned(),
        goal: episode.goal,
        start: frame.start,
        positions: trajectory.iter().map(|p| [p.x, p.y]).collect(),
        goals: goals.iter().map(|p: &WorldPoint| [p.x, p.y]).collect(),
        actions,
    };
    let json = serde_json::to_string(&walk).map_err(|e| RunError::Other(e.to_string()))?;
    topvnav_files::write_atomic(&dir.join("trajectory.json"), json.as_bytes())?;
    if let (true, Some(world)) = (save_maps, env.world()) {
        crate::pictures::save_rgb(
            &crate::pictures::trajectory_picture(world, &walk).image,
            &dir.join("trajectory.png"),
        )?;
    }
    let timing = Timing { sim: t_sim.as_secs_f64(), agent: t_agent.as_secs_f64(), total: t0.elapsed().as_secs_f64() };
    Ok(record_of(env.outcome(agent.stopped_at_goal), agent, timing))
}

/// Writes one decision: the AVPG image, the DMS view, the value map, and the answers.
fn save_decision(dir: &Path, log: &DecisionLog) -> Result<(), RunError> {
    let stem = dir.join(format!("decision-{:03}", log.step));
    crate::pictures::save_rgb(&log.full.0, &stem.with_extension("avpg.png"))?;
    if let Some((_, img, _)) = &log.zoom {
        crate::pictures::save_rgb(img, &stem.with_extension("dms.png"))?;
    }
    if let Some(img) = log.value_map_picture() {
        crate::pictures::save_rgb(&img, &stem.with_extension("value.png"))?;
    }
    let json =
        serde_json::to_string_pretty(&assemble::decision_json(log)).map_err(|e| RunError::Other(e.to_string()))?;
    Ok(topvnav_files::write_atomic(&stem.with_extension("json"), json.as_bytes())?)
}
