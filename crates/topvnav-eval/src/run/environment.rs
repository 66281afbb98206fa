//! What the evaluation loop needs of an episode's world: the built-in simulator
//! ([`super::builtin::BuiltinEnv`]) and habitat-lab's `Env` (the extension's `HabitatEnv`)
//! both offer it.

use topvnav_core::{Action, Observation, Pose, WorldPoint};
use topvnav_sim::env::EndReason;
use topvnav_sim::metrics::EpisodeMetrics;

/// Why an environment could not go on (habitat-lab raised, a frame could not be read): the
/// run stops with it, the episodes finished before kept.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct EnvError(pub String);

/// How an episode went, as the environment measured it: everything of its record that is
/// not the agent's.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The episode's id.
    pub episode_id: String,
    /// The scene, as records name it (`seed:N`, a scene file, a habitat scene id).
    pub scene: String,
    /// The goal category's name.
    pub goal_category: String,
    /// Success, SPL, soft SPL, distance to goal, steps, path length, ℓ.
    pub metrics: EpisodeMetrics,
    /// Forward steps cut short by obstacles.
    pub collisions: usize,
    /// Why it ended.
    pub end_reason: EndReason,
    /// First step at which the goal was in view (privileged, for failure analysis).
    pub goal_seen_step: Option<usize>,
    /// Whether a failed stop the agent claimed was at a false detection (privileged).
    pub stopped_at_false_detection: bool,
    /// The scene's semantic instances whose annotated names mean none of topvnav's
    /// categories (no detector sees them; 0 on the built-in simulator).
    pub unmapped_instances: u32,
}

/// An episode's world, stepped by the loop.
pub trait Environment {
    /// Hands the latest observation to `f` (its camera pose in the episode frame, as an
    /// ObjectNav agent gets it) and returns what `f` returns.
    fn observe<R>(&mut self, f: impl FnOnce(&Observation) -> R) -> Result<R, EnvError>;

    /// Applies one action.
    fn step(&mut self, action: Action) -> Result<(), EnvError>;

    /// Whether the episode is over (the agent stopped, or the step budget ran out).
    fn is_over(&self) -> bool;

    /// The agent's position, world frame, metres (for the trajectory).
    fn position(&self) -> WorldPoint;

    /// The episode's start pose, world frame (the agent's decisions are drawn in it).
    fn start(&self) -> Pose;

    /// How the episode went; `claimed` says whether the agent's stop was its claim to be at
    /// a goal instance.
    fn outcome(&self, claimed: bool) -> Outcome;

    /// The privileged shortest-path follower's action, where the environment has one (the
    /// built-in simulator).
    fn oracle_action(&self) -> Option<Action> {
        None
    }

    /// The house, where the environment knows it (the built-in simulator): the trajectory
    /// picture is drawn over its plan.
    fn world(&self) -> Option<&topvnav_sim::World> {
        None
    }
}
