//! An ObjectNav environment: one episode in one house, stepped with discrete actions,
//! observed through the RGB-D-semantic camera, scored with Habitat's metrics.

use crate::dynamics::{apply, AgentState, BodyConfig, StepOutcome};
use crate::episode::Episode;
use crate::episode::SceneRef;
use crate::goal::{GoalRegion, SuccessRule};
use crate::metrics::{soft_spl, spl, EpisodeMetrics};
use crate::navgrid::NavGrid;
use crate::render::{render, SensorConfig};
use crate::scene::{Scene, SceneError};
use crate::world::World;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};
use topvnav_core::habitat::GpsCompass;
use topvnav_core::{Action, CameraPose, Observation, Pose, WorldPoint};

/// Everything that configures the simulator, with Habitat ObjectNav's values as defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// The camera.
    pub sensors: SensorConfig,
    /// The body and its actions (`[sim.body]`; the agent plans with the same one).
    pub body: BodyConfig,
    /// When a stop succeeds.
    pub success: SuccessRule,
}

/// A failed stop claiming a goal instance is at a false detection when the last frame shows
/// no goal nearer than this, metres (the agent stops within about 1 m of what it sees).
pub const FALSE_STOP_DEPTH: f32 = 2.0;

/// Cell size of the navigability grid used for geodesics, metres (at most 5 cm, as promised).
pub const GRID_RESOLUTION: f64 = 0.05;

/// A house ready for episodes: the compiled world and its navigability grid. Build it
/// once per scene and share it (it is immutable) across that scene's episodes.
#[derive(Debug)]
pub struct House {
    /// The compiled scene.
    pub world: World,
    /// Where the agent can stand.
    pub grid: NavGrid,
}

impl House {
    /// Compiles a scene for an agent with `agent`'s body.
    pub fn new(scene: Scene, agent: &BodyConfig) -> Self {
        let world = World::new(scene);
        let grid = NavGrid::build(&world, agent.radius, agent.height, GRID_RESOLUTION);
        Self { world, grid }
    }
}

/// Houses built once per scene and shared, safe to use from many threads: each scene is
/// loaded and compiled by the first thread that asks; the others wait for it.
#[derive(Debug, Default)]
pub struct HouseCache {
    slots: Mutex<HashMap<SceneRef, Arc<HouseSlot>>>,
}

/// A house being built or built (or the error that stopped it).
type HouseSlot = OnceLock<Result<Arc<House>, String>>;

impl HouseCache {
    /// The house of `scene` (files relative to `base`), built for `agent`'s body.
    pub fn get(&self, scene: &SceneRef, base: &Path, agent: &BodyConfig) -> Result<Arc<House>, String> {
        let slot = {
            let mut slots = self.slots.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            slots.entry(scene.clone()).or_default().clone()
        };
        slot.get_or_init(|| scene.load(base).map(|s| Arc::new(House::new(s, agent))).map_err(|e| e.to_string())).clone()
    }
}

/// Why an episode cannot be played.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The scene could not be loaded.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The episode does not fit its scene.
    #[error("episode {id}: {field}: {message}")]
    Episode {
        /// Episode id.
        id: String,
        /// Offending field.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
}

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The agent called stop.
    Stop,
    /// The step limit forced a stop.
    StepLimit,
}

/// One episode being played.
#[derive(Debug)]
pub struct Env {
    house: Arc<House>,
    cfg: SimConfig,
    episode: Episode,
    region: GoalRegion,
    state: AgentState,
    steps: usize,
    path_length: f64,
    collisions: usize,
    end: Option<EndReason>,
    success: bool,
    last: Observation<'static>,
    goal_seen_at: Option<usize>,
}

/// What [`Env::step`] returns; the new observation is [`Env::observation`] (borrowed, so
/// the per-step loop copies no images).
#[derive(Debug, Clone, Copy)]
pub struct StepResult {
    /// What the action did.
    pub outcome: StepOutcome,
    /// Set when the episode is over.
    pub end: Option<EndReason>,
}

/// Whether `episode` can be played in `house` under `cfg` (its body and success rule), with
/// the goal's region when it can: the scene has the goal, the start is navigable floor, some
/// place satisfies the success rule, and a path leads there. The one test every command
/// applies: `eval` before it runs a split, `episodes` before it writes one.
pub fn playable(house: &House, cfg: &SimConfig, episode: &Episode) -> Result<GoalRegion, EnvError> {
    let bad = |field, message: String| EnvError::Episode { id: episode.id.clone(), field, message };
    if !house.world.scene.objects.iter().any(|o| o.category == episode.goal) {
        return Err(bad("goal", format!("the scene has no {}", episode.goal)));
    }
    let start = episode.start.position;
    if house.world.disc_collides(start, cfg.body.radius, cfg.body.height) || house.world.room_index_at(start).is_none()
    {
        return Err(bad("start", format!("({:.3}, {:.3}) is not navigable floor", start.x, start.y)));
    }
    let region = GoalRegion::new(&house.world, &house.grid, episode.goal, &cfg.success, cfg.sensors.camera_height);
    // Without a region no stop can succeed and no distance to it is finite: an episode on
    // such a goal measures nothing.
    if region.cells().is_empty() {
        return Err(bad(
            "goal",
            format!(
                "no navigable place lies within {} m of any {} with a clear view of it",
                cfg.success.view_distance, episode.goal
            ),
        ));
    }
    // A start from which no path leads to the goal would be scored against a straight line:
    // refuse it instead.
    if !region.distance_near(&house.grid, start).is_finite() {
        return Err(bad(
            "start",
            format!("no path leads from ({:.3}, {:.3}) to any {}", start.x, start.y, episode.goal),
        ));
    }
    Ok(region)
}

impl Env {
    /// Starts `episode` in `house` (which must be the episode's scene), when [`playable`].
    pub fn new(house: Arc<House>, cfg: SimConfig, episode: Episode) -> Result<Env, EnvError> {
        let region = playable(&house, &cfg, &episode)?;
        let state = AgentState { pose: episode.start, pitch: 0.0 };
        let last = observe_episode(&house.world, &cfg.sensors, &state, episode.start);
        let mut env = Env {
            house,
            cfg,
            episode,
            region,
            state,
            steps: 0,
            path_length: 0.0,
            collisions: 0,
            end: None,
            success: false,
            last,
            goal_seen_at: None,
        };
        env.note_goal_in_view();
        Ok(env)
    }

    /// The latest observation, as an ObjectNav agent gets it: its camera pose is in the
    /// episode frame (the start at the origin facing +x), through habitat-lab's `float32`
    /// GPS and compass reading ([`topvnav_core::habitat`]); the world pose is [`Env::state`].
    pub fn observation(&self) -> &Observation<'static> {
        &self.last
    }

    /// Applies one action and renders what the agent then sees. After the episode has
    /// ended, further actions change nothing.
    pub fn step(&mut self, action: Action) -> StepResult {
        if self.end.is_some() {
            return StepResult { outcome: StepOutcome { moved: 0.0, collided: false }, end: self.end };
        }
        self.steps += 1;
        let outcome = apply(&self.house.world, &self.cfg.body, &mut self.state, action);
        self.path_length += outcome.moved;
        self.collisions += usize::from(outcome.collided);
        if action != Action::Stop {
            self.last = observe_episode(&self.house.world, &self.cfg.sensors, &self.state, self.episode.start);
            self.note_goal_in_view();
        }
        let judge = |env: &Env| {
            env.region.is_success(
                &env.house.world,
                &env.house.grid,
                &env.cfg.success,
                env.state.pose.position,
                env.last.semantic.as_ref(),
            )
        };
        if action == Action::Stop {
            self.end = Some(EndReason::Stop);
            self.success = judge(self);
        } else if self.steps >= self.cfg.body.max_steps {
            self.end = Some(EndReason::StepLimit);
            self.success = self.cfg.success.forced_stop_counts && judge(self);
        }
        StepResult { outcome, end: self.end }
    }

    /// Records the first step at which the goal filled at least `min_visible_pixels` of a frame.
    fn note_goal_in_view(&mut self) {
        if self.goal_seen_at.is_none() && self.goal_in_view() {
            self.goal_seen_at = Some(self.steps);
        }
    }

    /// Whether the latest frame shows the goal (at least the success rule's
    /// `min_visible_pixels` of its instances).
    pub fn goal_in_view(&self) -> bool {
        self.last.semantic.as_ref().is_some_and(|sem| self.region.in_frame(sem, self.cfg.success.min_visible_pixels))
    }

    /// Whether the episode ended with a failed stop at a false detection: the agent stopped
    /// claiming to be at a goal instance (`claimed`), failed, and its last frame shows no
    /// goal within [`FALSE_STOP_DEPTH`] (a real goal that near is a stop at the wrong
    /// distance, not a false detection; one far away is not what the agent stopped at).
    pub fn stopped_at_false_detection(&self, claimed: bool) -> bool {
        if !claimed || self.end != Some(EndReason::Stop) || self.success {
            return false;
        }
        let Some(sem) = self.last.semantic.as_ref() else { return false };
        let near =
            crate::goal::near_goal_pixels(&sem.ids, &self.last.depth.data, &self.region.instance_ids, FALSE_STOP_DEPTH);
        near < self.cfg.success.min_visible_pixels
    }

    /// The first step at which the goal was in view (0 = at the start), if ever.
    pub fn goal_seen_at(&self) -> Option<usize> {
        self.goal_seen_at
    }

    /// The metrics so far (final once the episode has ended).
    pub fn metrics(&self) -> EpisodeMetrics {
        let d0 = self.region.distance(&self.house.grid, self.episode.start.position);
        let dt = self.distance_to_goal();
        EpisodeMetrics {
            success: self.success,
            spl: spl(self.success, d0, self.path_length),
            soft_spl: soft_spl(dt, d0, self.path_length),
            distance_to_goal: dt,
            path_length: self.path_length,
            steps: self.steps,
            geodesic_distance: d0,
        }
    }

    /// Geodesic distance from the agent to the goal region now, metres.
    ///
    /// Under the paper's rule a position within view distance of the goal is at distance 0,
    /// even where the grid (which keeps a margin from obstacles) has no navigable cell.
    pub fn distance_to_goal(&self) -> f64 {
        let p = self.state.pose.position;
        if self.cfg.success.tolerance <= 0.0 && self.region.within_view(&self.house.world, &self.cfg.success, p) {
            return 0.0;
        }
        self.region.distance(&self.house.grid, p)
    }

    /// The agent's state.
    pub fn state(&self) -> &AgentState {
        &self.state
    }

    /// The episode being played.
    pub fn episode(&self) -> &Episode {
        &self.episode
    }

    /// Why the episode ended, once it has.
    pub fn end(&self) -> Option<EndReason> {
        self.end
    }

    /// Forward steps cut short by obstacles so far.
    pub fn collisions(&self) -> usize {
        self.collisions
    }

    /// The house (privileged: for oracles, plots and tests, never for the agent).
    pub fn house(&self) -> &House {
        &self.house
    }

    /// The goal region (privileged).
    pub fn goal_region(&self) -> &GoalRegion {
        &self.region
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Moves the agent to a pose without stepping (for `render --poses` and tests).
    pub fn teleport(&mut self, state: AgentState) {
        self.state = state;
        self.last = observe_episode(&self.house.world, &self.cfg.sensors, &self.state, self.episode.start);
    }

    /// The agent's position.
    pub fn position(&self) -> WorldPoint {
        self.state.pose.position
    }
}

/// The GPS + compass reading of the agent now (habitat-lab's `EpisodicGPSSensor` and
/// `EpisodicCompassSensor`).
impl Env {
    /// The agent's reading relative to the episode's start.
    pub fn gps_compass(&self) -> GpsCompass {
        GpsCompass::of(self.episode.start, self.state.pose)
    }
}

/// Renders the observation of an agent state with the camera pose in the episode frame of
/// an episode that started at `start`.
pub fn observe_episode(world: &World, sensors: &SensorConfig, state: &AgentState, start: Pose) -> Observation<'static> {
    let mut obs = observe(world, sensors, state);
    obs.camera.pose = GpsCompass::of(start, state.pose).episode_pose();
    obs
}

/// Renders the observation of an agent state, camera pose in the world frame.
pub fn observe(world: &World, sensors: &SensorConfig, state: &AgentState) -> Observation<'static> {
    let camera = CameraPose { pose: state.pose, height: sensors.camera_height, pitch: state.pitch };
    let frame = render(world, &camera, sensors);
    Observation {
        rgb: frame.rgb,
        depth: frame.depth,
        semantic: Some(frame.semantic),
        camera,
        intrinsics: sensors.intrinsics(),
    }
}
