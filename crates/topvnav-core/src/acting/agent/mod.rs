//! The navigation agent's step loop: map, detect, decide where to go, and walk there with
//! the local policy; once the goal category is confirmed, go to it and stop.
//!
//! Where to go is a [`GoalSelector`]'s decision ([`crate::reasoning::decision`]), made when the previous
//! goal is reached, becomes unreachable, or after a fixed number of steps: the
//! nearest-frontier baseline, or TopV-Nav's MLLM-driven decision (AVPG, DMS, PTD).
//!
//! [`Agent::act`] reads initialise → perceive → approach or explore; each stage is a
//! module: `perception.rs` (alignment, map, objects, collisions), `approach.rs` (the goal
//! approach and tilt search), `explore.rs` (decisions, stuck detection, the escape ladder).

mod approach;
mod explore;
mod perception;

pub use approach::line_of_sight;
use explore::Escape;
use perception::rotate;

pub use crate::acting::confirm::GoalCheck;
use crate::acting::policy::LocalPolicy;
use crate::action::Action;
use crate::body::BodyConfig;
use crate::category::Category;
use crate::geometry::{Pose, WorldPoint};
use crate::perception::alignment::AlignmentConfig;
use crate::perception::detection::Detector;
use crate::perception::frontier::Frontier;
use crate::perception::map::{MapConfig, TopViewMap};
use crate::perception::objects::{ObjectConfig, ObjectInstance, ObjectMap};
use crate::perception::observation::Observation;
use crate::planning::{Planner, PlannerConfig};
use crate::reasoning::decision::{Decision, GoalSelector, NearestFrontier};
use serde::{Deserialize, Serialize};

/// How long a goal instance the agent cannot stand in view of (or, there, cannot see) is
/// left out of the approach while the agent explores, steps.
const SET_ASIDE_STEPS: u32 = 40;

/// Settings of the agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentConfig {
    /// The top-view map.
    pub map: MapConfig,
    /// Object fusion.
    pub objects: ObjectConfig,
    /// The local policy.
    pub planner: PlannerConfig,
    /// A new decision is made at the latest after this many steps.
    pub decision_interval: u32,
    /// Frontiers smaller than this many cells are ignored.
    pub min_frontier_cells: usize,
    /// The agent stops when this close to the goal object's observed extent, metres
    /// (inside the success distance of 1 m, with room for the map's error).
    pub stop_distance: f64,
    /// The agent stops only when the frame shows the goal this close, metres (its near
    /// side, [`ObjectInstance::last_range`]; inside the success distance of 1 m): when the
    /// map says "close" but the frame says "farther", it steps forward first.
    pub stop_reach: f64,
    /// Frames a goal instance must be seen in before the agent believes it.
    pub confirm_observations: u32,
    /// The further checks a goal instance must pass before the agent goes to it and
    /// stops, for detectors that lie.
    pub confirm: GoalCheck,
    /// Forward steps that move less than this count as collisions, metres.
    pub collision_move: f64,
    /// Stuck detection: if the agent has moved less than `stuck_distance` over this many
    /// steps while exploring, the current moving location is dropped and a new decision made.
    pub stuck_steps: u32,
    /// See `stuck_steps`, metres.
    pub stuck_distance: f64,
    /// Turns in place at the start of an episode, to see all around before deciding
    /// (12 × 30° is a full turn).
    pub initial_turns: u32,
    /// When no decision is possible (no reachable frontier), turn in place this many times
    /// looking for one before giving up with a stop.
    pub search_turns: u32,
    /// When no frontier is reachable with the agent's radius, plan with the planner's
    /// `squeeze_radius` for this many steps before searching and giving up (0: never).
    pub squeeze_steps: u32,
    /// Lay the map's grid parallel to the walls ([`crate::perception::alignment`]): the poses the agent
    /// is given (relative to the episode's start, as in Habitat) are turned by the walls'
    /// direction, read off the first frame that shows a wall (at the latest after the
    /// initial turns; frames before it are mapped once it is known).
    pub manhattan_alignment: bool,
    /// The wall-direction estimate.
    pub alignment: AlignmentConfig,
}

impl Default for AgentConfig {
    fn default() -> Self {
        Self {
            map: MapConfig::default(),
            objects: ObjectConfig::default(),
            planner: PlannerConfig::default(),
            decision_interval: 40,
            min_frontier_cells: 6,
            stop_distance: 0.6,
            stop_reach: 0.95,
            confirm_observations: 2,
            confirm: GoalCheck::default(),
            collision_move: 0.05,
            stuck_steps: 25,
            stuck_distance: 0.3,
            initial_turns: 12,
            search_turns: 12,
            squeeze_steps: 100,
            manhattan_alignment: true,
            alignment: AlignmentConfig::default(),
        }
    }
}

/// How an episode's navigation went, as the agent saw it: for the record, and the failure
/// causes a report names ([`crate::acting::agent`] fills it in).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Navigation {
    /// The first step at which the detector reported the goal category.
    pub goal_detected_step: Option<u32>,
    /// The first step at which a goal instance passed the goal checks (the agent believed it).
    pub goal_believed_step: Option<u32>,
    /// Times an approach to a believed instance found no reachable place in view of it.
    pub approach_unreachable: u32,
    /// Why the agent stopped, if it did.
    pub stop: Option<StopReason>,
    /// The most collisions within [`CLUSTER_RADIUS`] of one place.
    pub collision_cluster: u32,
}

/// How near to each other collisions count as one place, metres.
pub const CLUSTER_RADIUS: f64 = 0.5;

/// Why the agent stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// It claimed to stand at a goal instance.
    AtGoal,
    /// No reachable frontier was left on its map, with the squeeze and the search turns
    /// done.
    NothingLeft,
}

/// Why the agent does what it does this step (for logs and tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Walking to a decision's moving location.
    Explore,
    /// Walking to a confirmed goal instance.
    ApproachGoal,
    /// Stopped.
    Done,
}

/// The agent of one episode.
pub struct Agent {
    config: AgentConfig,
    /// The body it moves (the simulator's, [`crate::body`]): its radius plans, its turn
    /// steps the policy, its step budget bounds the initial turns. The budget's forced
    /// stop is the environment's, never the agent's claim to have found the goal.
    body: BodyConfig,
    policy: LocalPolicy,
    goal: Category,
    selector: Box<dyn GoalSelector>,
    detector: Box<dyn Detector>,
    planner: Planner,
    /// The planner with the squeeze radius.
    squeeze: Planner,
    map: Option<TopViewMap>,
    objects: ObjectMap,
    history: Vec<WorldPoint>,
    step: u32,
    current: Option<Decision>,
    since_decision: u32,
    last_action: Option<Action>,
    mode: Mode,
    /// Decisions made so far.
    pub decisions: u32,
    /// Forward steps that hit something.
    pub collisions: u32,
    /// Times stuck detection dropped the moving location.
    pub stuck: u32,
    /// Times the agent switched to the squeeze radius because nothing was reachable.
    pub squeezes: u32,
    /// Goal instances forgotten because later frames contradicted them.
    pub forgotten: u32,
    /// Whether the agent's stop was its claim to be at a goal instance (not the end of a
    /// search that found nothing).
    pub stopped_at_goal: bool,
    /// Frames the detector failed on, by cause ([`crate::perception::detection::DetectorError::cause`]),
    /// such a frame having no detections; and frames whose reply was cut to its limits
    /// (`detections_cut`, `masks_cut`).
    pub detector_failures: std::collections::BTreeMap<String, u32>,
    /// Frames the detector was asked about.
    pub detector_frames: u32,
    /// How the agent's navigation went: what it saw and believed, where it could not
    /// approach, why it stopped ([`Navigation`]).
    pub navigation: Navigation,
    /// Frames the detector failed on (no answer: each such frame had no detections).
    pub detector_failed_frames: u32,
    last_frontiers: Vec<Frontier>,
    /// Where the agent is on the ladder it climbs when nothing is reachable.
    escape: Escape,
    /// Instances of the goal detected in the latest frame.
    seen_now: Vec<u32>,
    /// Forward steps blocked in a row.
    blocked_in_a_row: u32,
    /// Where forward steps were blocked, map frame.
    bumps: Vec<WorldPoint>,
    /// Actions queued by the escape manoeuvre.
    pending: Vec<Action>,
    /// Goal instances set aside until a step (no way found to stand in view of them).
    set_aside: Vec<(u32, u32)>,
    pitch: f64,
    /// Whether the tilt search for a goal instance in reach has looked up yet.
    looked_up: bool,
    /// The map frame's turn against the frame of the poses given, radians (once known).
    alignment: Option<f64>,
    /// Frames waiting for the alignment, with their step numbers.
    unaligned: Vec<(Observation<'static>, u32)>,
    /// The latest pose, map frame.
    pose: Option<Pose>,
}

impl Agent {
    /// An agent with `body` looking for `goal`, deciding with `selector`, seeing with
    /// `detector`.
    pub fn new(
        config: AgentConfig,
        body: BodyConfig,
        goal: Category,
        selector: Box<dyn GoalSelector>,
        detector: Box<dyn Detector>,
    ) -> Self {
        Self {
            planner: Planner::for_body(config.planner, &body),
            squeeze: Planner::squeezing(
                config.planner,
                config.planner.squeeze_radius,
                body.radius + config.planner.radius_margin,
            ),
            policy: LocalPolicy::new(&config.planner, &body),
            body,
            squeezes: 0,
            forgotten: 0,
            stopped_at_goal: false,
            config,
            goal,
            selector,
            detector,
            map: None,
            objects: ObjectMap::default(),
            history: Vec::new(),
            step: 0,
            current: None,
            since_decision: 0,
            last_action: None,
            mode: Mode::Explore,
            decisions: 0,
            collisions: 0,
            stuck: 0,
            detector_failures: Default::default(),
            detector_frames: 0,
            detector_failed_frames: 0,
            navigation: Navigation::default(),
            last_frontiers: Vec::new(),
            escape: Escape::default(),
            seen_now: Vec::new(),
            blocked_in_a_row: 0,
            bumps: Vec::new(),
            pending: Vec::new(),
            set_aside: Vec::new(),
            pitch: 0.0,
            looked_up: false,
            alignment: None,
            unaligned: Vec::new(),
            pose: None,
        }
    }

    /// Starts a new episode looking for `goal`: map, objects, history and decisions are
    /// cleared; the selector and detector are kept.
    pub fn reset(&mut self, goal: Category) {
        *self = Self::new(
            self.config,
            self.body,
            goal,
            std::mem::replace(&mut self.selector, Box::new(NearestFrontier)),
            std::mem::replace(
                &mut self.detector,
                Box::new(crate::perception::detection::GroundTruthDetector::default()),
            ),
        );
    }

    /// The map so far (none before the first observation).
    pub fn map(&self) -> Option<&TopViewMap> {
        self.map.as_ref()
    }

    /// Objects seen so far.
    pub fn objects(&self) -> &[ObjectInstance] {
        &self.objects.instances
    }

    /// Positions visited, oldest first.
    pub fn history(&self) -> &[WorldPoint] {
        &self.history
    }

    /// The frontiers found at the latest step.
    pub fn frontiers(&self) -> &[Frontier] {
        &self.last_frontiers
    }

    /// The decision maker (for its statistics and decision log).
    pub fn selector(&self) -> &dyn GoalSelector {
        self.selector.as_ref()
    }

    /// The current moving location.
    pub fn current_goal(&self) -> Option<&Decision> {
        self.current.as_ref()
    }

    /// What the agent is doing.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Whether the agent has just made a decision this step.
    pub fn decided_this_step(&self) -> bool {
        self.since_decision == 0 && self.decisions > 0
    }

    /// The latest pose in the map's frame (none before the first mapped observation).
    pub fn pose(&self) -> Option<Pose> {
        self.pose
    }

    /// The map frame's turn against the frame of the observations' poses, radians: the
    /// walls' direction found by Manhattan alignment (0 when off or none was found).
    pub fn alignment(&self) -> Option<f64> {
        self.alignment
    }

    /// What an AVPG picture of the agent's state shows, with `markers` numbered on it (none
    /// before the first mapped observation).
    pub fn avpg_scene<'a>(
        &'a self,
        markers: &'a [crate::prompting::key_area::KeyArea],
    ) -> Option<crate::prompting::avpg::Scene<'a>> {
        let now = crate::perception::Snapshot {
            step: self.step,
            pose: self.pose?,
            map: self.map.as_ref()?,
            objects: &self.objects.instances,
            frontiers: &self.last_frontiers,
            history: &self.history,
        };
        Some(crate::prompting::avpg::Scene { now, markers })
    }

    /// A point of the map's frame in the frame of the observations' poses.
    pub fn map_to_input(&self, p: WorldPoint) -> WorldPoint {
        rotate(p, self.alignment.unwrap_or(0.0))
    }

    /// The next action for this observation: initialise (align the map to the walls,
    /// turning until it is), perceive, then approach a confirmed goal or explore.
    pub fn act(&mut self, obs: &Observation) -> Action {
        if let Some(turn) = self.align(obs) {
            return turn;
        }
        let camera = self.to_map(obs.camera);
        let pose = camera.pose;
        if self.last_action == Some(Action::MoveForward) {
            self.note_forward_step(pose);
        }
        self.perceive(obs, camera, self.step);
        self.step += 1;
        let squeeze_began = self.escape.squeezing_until;
        let action = match self.pending.pop() {
            Some(a) => a,
            None => self.choose(pose),
        };
        // Collision marks stay for the episode, the squeeze's included: a gap the body was
        // stopped at is not planned through again.
        if self.escape.squeezing_until != squeeze_began {
            self.squeezes += 1;
        }
        self.last_action = Some(action);
        if action == Action::Stop {
            self.mode = Mode::Done;
            self.navigation.stop =
                Some(if self.stopped_at_goal { StopReason::AtGoal } else { StopReason::NothingLeft });
        }
        action
    }

    /// Approach a confirmed goal instance, else explore (after the initial turns).
    fn choose(&mut self, pose: Pose) -> Action {
        if self.map.is_none() {
            return Action::TurnLeft;
        }
        if let Some(o) = self.confirmed_goal(pose.position) {
            self.navigation.goal_believed_step.get_or_insert(self.step);
            self.mode = Mode::ApproachGoal;
            if let Some(a) = self.approach(&o, pose, true) {
                return a;
            }
            self.set_aside.push((o.id, self.step + SET_ASIDE_STEPS));
            self.mode = Mode::Explore;
        } else {
            self.mode = Mode::Explore;
            if self.step <= self.config.initial_turns {
                return Action::TurnLeft;
            }
            // A glimpse of the goal: go and look again.
            if let Some(o) = self.sighted_goal(pose.position) {
                if let Some(a) = self.approach(&o, pose, false) {
                    return a;
                }
                self.set_aside.push((o.id, self.step + SET_ASIDE_STEPS));
            }
        }
        self.explore(pose)
    }
}

#[cfg(test)]
mod tests;
