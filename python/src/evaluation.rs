//! The evaluation loop of `topvnav-eval` from Python: `Evaluation` takes a run folder as
//! `topvnav eval` does (lock, resume, configuration check) and runs the episodes of
//! habitat-lab's `Env` (through the Python adapter `topvnav.habitat.HabitatEpisodes`) or of
//! the built-in simulator, writing the same records, trajectories and summary.

use crate::frame::Frame;
use crate::sim::world_of;
use crate::{config_of, depth_encoding, value_error};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::collections::HashMap;
use std::path::Path;
use topvnav_core::habitat::{action_of_index, tilt_after, DepthEncoding, HabitatPose};
use topvnav_core::{Action, Category, Observation, Pose, WorldPoint};
use topvnav_eval::run::builtin::{run_split, SplitRun};
use topvnav_eval::run::episode::EpisodeInfo;
use topvnav_eval::run::TrajectoryFile;
use topvnav_eval::run::{run_episode, EnvError, Environment, Outcome, Policy, RunError, Session, SessionOptions};
use topvnav_eval::EvalConfig;
use topvnav_eval::Summary;
use topvnav_sim::env::{EndReason, FALSE_STOP_DEPTH};
use topvnav_sim::goal::{goal_pixels, near_goal_pixels};
use topvnav_sim::habitat_dataset::scene_of_id;
use topvnav_sim::metrics::{soft_spl, spl, EpisodeMetrics};
use topvnav_sim::{HouseCache, Split};

fn run_error(e: RunError) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

/// A run of `topvnav eval`'s loop into one folder, driven from Python.
#[pyclass(unsendable)]
pub struct Evaluation {
    config: EvalConfig,
    depth: DepthEncoding,
    session: Option<Session>,
}

#[pymethods]
impl Evaluation {
    /// Takes `out` for the episodes `wanted` (ids, in order) of split `split` with the
    /// configuration `config_toml` (`source` names it in errors) and `preset`, labelled
    /// `label` (None: the configuration's own label); `depth`: the depth sensor's encoding.
    #[new]
    #[pyo3(signature = (config_toml, source, preset, split, label, wanted, out, fresh, quiet, depth))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        config_toml: &str,
        source: &str,
        preset: Option<&str>,
        split: &str,
        label: Option<String>,
        wanted: Vec<String>,
        out: &str,
        fresh: bool,
        quiet: bool,
        depth: &str,
    ) -> PyResult<Self> {
        let config = config_of(config_toml, source, preset)?;
        let label = label.unwrap_or_else(|| topvnav_eval::assemble::label(&config, preset));
        for id in &wanted {
            if let Some(why) = topvnav_sim::episode::id_problem(id) {
                return Err(value_error(format!("episode {id:?}: {why}")));
            }
        }
        let opts = SessionOptions { fresh, quiet };
        let session = Session::begin(&config, split, &label, wanted, Path::new(out), opts).map_err(run_error)?;
        Ok(Self { config, depth: depth_encoding(depth)?, session: Some(session) })
    }

    /// The episodes still to run, in order (those the folder holds are never run again).
    fn todo(&self) -> PyResult<Vec<String>> {
        Ok(self.session()?.todo())
    }

    /// The resolved configuration as TOML (what `config.toml` holds).
    fn config_toml(&self) -> String {
        toml::to_string(&self.config).unwrap_or_default()
    }

    /// Runs the episodes still to run through `adapter` (`reset()` → (frame, info),
    /// `step(action)` → (frame, position, collided, over), `metrics()` → (success,
    /// distance to goal)), which must
    /// give them in the order of [`Self::todo`]; with `replay` (a run folder) each episode
    /// plays back that run's actions instead of asking the agent. Ends the run and returns
    /// the summary as JSON.
    #[pyo3(signature = (adapter, replay=None))]
    fn run(&mut self, py: Python<'_>, adapter: Bound<'_, PyAny>, replay: Option<String>) -> PyResult<String> {
        let session = self.session.take().ok_or_else(|| PyRuntimeError::new_err("this evaluation has ended"))?;
        let mut ran = Vec::new();
        for id in session.todo() {
            let actions = match &replay {
                Some(dir) => Some(
                    TrajectoryFile::load(&topvnav_eval::episode_dir(Path::new(dir), &id).join("trajectory.json"))
                        .map_err(|e| value_error(format!("--replay: episode {id}: {e}")))?
                        .actions,
                ),
                None => None,
            };
            let mut env = HabitatEnv::start(py, &adapter, &self.config, self.depth)?;
            if env.id != id {
                return Err(value_error(format!(
                    "habitat-lab gave episode {} where {id} was next; the runner asks for the dataset's order (no shuffling)",
                    env.id
                )));
            }
            let mut agent = topvnav_eval::assemble::agent(&self.config, env.goal, &id, session.run_dir().root())
                .map_err(value_error)?;
            let scene = scene_of_id(&env.scene_id);
            let info = EpisodeInfo { id: &id, goal: env.goal, scene: scene.as_ref() };
            let policy = actions.as_deref().map_or(Policy::Agent, Policy::Replay);
            let record = run_episode(&mut env, &mut agent, info, session.run_dir(), policy, false, None);
            // A Python exception (KeyboardInterrupt, habitat-lab's own) is raised as it was.
            if let Some(e) = env.failure.take() {
                return Err(e);
            }
            let record = record.map_err(run_error)?;
            session.finish(&record).map_err(run_error)?;
            ran.push(record);
        }
        let summary = session.end(ran).map_err(run_error)?;
        serde_json::to_string(&summary).map_err(value_error)
    }

    /// Ends a run that has nothing left to run; returns the summary as JSON.
    fn finish(&mut self) -> PyResult<String> {
        let session = self.session.take().ok_or_else(|| PyRuntimeError::new_err("this evaluation has ended"))?;
        let summary = session.end(Vec::new()).map_err(run_error)?;
        serde_json::to_string(&summary).map_err(value_error)
    }
}

impl Evaluation {
    fn session(&self) -> PyResult<&Session> {
        self.session.as_ref().ok_or_else(|| PyRuntimeError::new_err("this evaluation has ended"))
    }
}

/// The scene's instances by category, sorted by id: the episode's goal instances are its
/// goal whatever their annotation calls them (habitat-lab defines the goal per instance);
/// every other instance by its (already aliased) name, and the count of those whose name
/// is none of topvnav's categories.
fn categories_of(goal: Category, goal_ids: &[u32], named: Vec<(u32, String)>) -> (Vec<(u32, Category)>, u32) {
    let mut categories: Vec<(u32, Category)> = goal_ids.iter().map(|&i| (i, goal)).collect();
    let mut unmapped = 0u32;
    for (i, name) in named {
        if goal_ids.contains(&i) {
            continue;
        }
        match name.parse() {
            Ok(c) => categories.push((i, c)),
            Err(_) => unmapped += 1,
        }
    }
    categories.sort_by_key(|(i, _)| *i);
    categories.dedup_by_key(|(i, _)| *i);
    (categories, unmapped)
}

/// One habitat-lab episode in the loop, through the Python adapter.
struct HabitatEnv<'py> {
    adapter: Bound<'py, PyAny>,
    /// The latest frame, as the adapter hands it over.
    frame: Bound<'py, PyAny>,
    config: &'py EvalConfig,
    depth: DepthEncoding,
    id: String,
    scene_id: String,
    goal: Category,
    /// The scene's instance ids by category, the episode's goal instances marked first.
    categories: Vec<(u32, Category)>,
    /// The scene's instances whose names mean none of topvnav's categories.
    unmapped_instances: u32,
    goal_ids: Vec<u32>,
    start: Pose,
    position: WorldPoint,
    pitch: f64,
    steps: usize,
    path_length: f64,
    collisions: usize,
    last: Option<Action>,
    over: bool,
    start_distance: f64,
    end_metrics: (bool, f64),
    goal_seen_at: Option<usize>,
    /// The Python exception that stopped the episode, raised again by the caller.
    failure: Option<PyErr>,
}

impl<'py> HabitatEnv<'py> {
    /// Resets the adapter's environment into its next episode.
    fn start(
        _py: Python<'py>,
        adapter: &Bound<'py, PyAny>,
        config: &'py EvalConfig,
        depth: DepthEncoding,
    ) -> PyResult<Self> {
        let (frame, info): (Bound<'py, PyAny>, Bound<'py, PyAny>) = adapter.call_method0("reset")?.extract()?;
        let get = |k: &str| info.get_item(k);
        let id: String = get("episode_id")?.extract()?;
        let goal_name: String = get("goal")?.extract()?;
        let goal: Category =
            goal_name.parse().map_err(|e| value_error(format!("episode {id}: its goal {goal_name:?}: {e}")))?;
        let position: [f64; 3] = get("start_position")?.extract()?;
        let rotation: [f64; 4] = get("start_rotation")?.extract()?;
        let heading: Option<f64> = get("start_heading")?.extract()?;
        let mut start = HabitatPose { position, yaw: HabitatPose::yaw_of_quaternion(rotation) }.to_world();
        if let Some(h) = heading {
            start.heading = h;
        }
        let goal_ids: Vec<u32> = get("goal_ids")?.extract()?;
        let named: Option<Vec<(u32, String)>> = get("semantic")?.extract()?;
        // The episode's own goal instances are its goal, whatever the annotation calls them.
        let (categories, unmapped_instances) = categories_of(goal, &goal_ids, named.unwrap_or_default());
        let mut env = Self {
            adapter: adapter.clone(),
            frame,
            config,
            depth,
            id,
            scene_id: get("scene_id")?.extract()?,
            goal,
            categories,
            unmapped_instances,
            goal_ids,
            start,
            position: start.position,
            pitch: 0.0,
            steps: 0,
            path_length: 0.0,
            collisions: 0,
            last: None,
            over: false,
            start_distance: get("distance_to_goal")?.extract()?,
            end_metrics: (false, f64::NAN),
            goal_seen_at: None,
            failure: None,
        };
        env.note_goal_in_view()?;
        Ok(env)
    }

    /// The goal's pixels in the latest frame (`near`: only those nearer than
    /// [`FALSE_STOP_DEPTH`]), counted as the built-in simulator counts them.
    fn goal_pixels(&self, near: bool) -> PyResult<usize> {
        let frame = Frame::extract(&self.frame)?;
        let Some(sem) = &frame.semantic else { return Ok(0) };
        let ids = sem.as_slice().map_err(|_| value_error("semantic must be C-contiguous"))?;
        if !near {
            return Ok(goal_pixels(ids, &self.goal_ids));
        }
        let obs = self.observation_of(&frame)?;
        Ok(near_goal_pixels(ids, &obs.depth.data, &self.goal_ids, FALSE_STOP_DEPTH))
    }

    fn observation_of<'a>(&self, frame: &'a Frame<'py>) -> PyResult<Observation<'a>> {
        let c = self.config;
        frame.observation(&c.sim.sensors, self.depth, self.pitch, &self.categories, c.detector.kind)
    }

    /// Notes the first step at which the goal fills the success rule's visible pixels.
    fn note_goal_in_view(&mut self) -> PyResult<()> {
        if self.goal_seen_at.is_none() && self.goal_pixels(false)? >= self.config.sim.success.min_visible_pixels {
            self.goal_seen_at = Some(self.steps);
        }
        Ok(())
    }

    /// Keeps a Python exception for the caller and turns it into the loop's error.
    fn fail(&mut self, e: PyErr) -> EnvError {
        let text = e.to_string();
        self.failure = Some(e);
        EnvError(text)
    }

    fn try_step(&mut self, action: Action) -> PyResult<()> {
        let (frame, position, collided, over): (Bound<'py, PyAny>, [f64; 3], bool, bool) =
            self.adapter.call_method1("step", (action.index(),))?.extract()?;
        self.frame = frame;
        self.steps += 1;
        self.last = Some(action);
        let p = world_of(position);
        self.path_length += p.distance(self.position);
        self.position = p;
        self.collisions += usize::from(collided);
        let b = &self.config.sim.body;
        self.pitch = tilt_after(self.pitch, action, b.tilt_deg, b.max_tilt_deg);
        if action != Action::Stop {
            self.note_goal_in_view()?;
        }
        self.over = over;
        if self.over {
            let (success, distance): (f64, f64) = self.adapter.call_method0("metrics")?.extract()?;
            self.end_metrics = (success > 0.5, distance);
        }
        Ok(())
    }
}

impl Environment for HabitatEnv<'_> {
    fn observe<R>(&mut self, f: impl FnOnce(&Observation) -> R) -> Result<R, EnvError> {
        let frame = Frame::extract(&self.frame).map_err(|e| self.fail(e))?;
        match self.observation_of(&frame) {
            Ok(obs) => Ok(f(&obs)),
            Err(e) => Err(self.fail(e)),
        }
    }

    fn step(&mut self, action: Action) -> Result<(), EnvError> {
        if action_of_index(action.index() as i64).is_none() {
            return Err(EnvError(format!("no action has index {}", action.index())));
        }
        self.try_step(action).map_err(|e| self.fail(e))
    }

    fn is_over(&self) -> bool {
        self.over || self.failure.is_some()
    }

    fn position(&self) -> WorldPoint {
        self.position
    }

    fn start(&self) -> Pose {
        self.start
    }

    fn outcome(&self, claimed: bool) -> Outcome {
        let (success, distance_to_goal) = self.end_metrics;
        let d0 = self.start_distance;
        let stopped = self.last == Some(Action::Stop);
        let false_stop = claimed
            && stopped
            && !success
            && self.goal_pixels(true).is_ok_and(|near| near < self.config.sim.success.min_visible_pixels);
        let scene = scene_of_id(&self.scene_id).map_or_else(|| self.scene_id.clone(), |s| s.to_string());
        Outcome {
            episode_id: self.id.clone(),
            scene,
            goal_category: self.goal.name().to_string(),
            metrics: EpisodeMetrics {
                success,
                spl: spl(success, d0, self.path_length),
                soft_spl: soft_spl(distance_to_goal, d0, self.path_length),
                distance_to_goal,
                path_length: self.path_length,
                steps: self.steps,
                geodesic_distance: d0,
            },
            collisions: self.collisions,
            end_reason: if stopped { EndReason::Stop } else { EndReason::StepLimit },
            goal_seen_step: self.goal_seen_at,
            stopped_at_false_detection: false_stop,
            unmapped_instances: self.unmapped_instances,
        }
    }
}

/// Runs the episodes `wanted` (ids, in order) of split `split` (a built-in name or a split
/// file) on the built-in simulator into `out`, in parallel, exactly as `topvnav eval`
/// does; returns the summary as JSON.
#[pyfunction]
#[pyo3(signature = (config_toml, source, preset, split, wanted, out, fresh, quiet))]
#[allow(clippy::too_many_arguments)]
pub fn run_builtin(
    config_toml: &str,
    source: &str,
    preset: Option<&str>,
    split: &str,
    wanted: Vec<String>,
    out: &str,
    fresh: bool,
    quiet: bool,
) -> PyResult<String> {
    let config = config_of(config_toml, source, preset)?;
    let s = Split::named_or_file(split).map_err(value_error)?;
    let index: HashMap<&str, usize> = wanted.iter().enumerate().map(|(i, id)| (id.as_str(), i)).collect();
    let mut episodes: Vec<_> = s.episodes.iter().filter(|e| index.contains_key(e.id.as_str())).cloned().collect();
    episodes.sort_by_key(|e| index[e.id.as_str()]);
    if let Some(missing) = wanted.iter().find(|id| !s.episodes.iter().any(|e| &e.id == *id)) {
        return Err(value_error(format!("split {} has no episode {missing}", s.name)));
    }
    let houses = HouseCache::default();
    let opts = SplitRun {
        jobs: None,
        session: SessionOptions { fresh, quiet },
        save_maps: false,
        watcher: None,
        houses: &houses,
        oracle: false,
        remote: false,
        base: Path::new(split).parent().map(Path::to_path_buf).unwrap_or_default(),
    };
    let label = topvnav_eval::assemble::label(&config, preset);
    let summary: Summary = run_split(&config, &s.name, &label, &episodes, Path::new(out), &opts).map_err(run_error)?;
    serde_json::to_string(&summary).map_err(value_error)
}
