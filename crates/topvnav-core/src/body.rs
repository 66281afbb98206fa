//! The robot's body and the size of its actions: one description that the simulator moves
//! and the agent plans with (its radius keeps paths off walls, its turn is the policy's
//! step, its step budget bounds an episode), so the two can never disagree.

use serde::{Deserialize, Serialize};

/// The body and its actions, with habitat-lab's ObjectNav values as defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BodyConfig {
    /// Radius of the body, metres.
    pub radius: f64,
    /// Height of the body: furniture whose bottom is lower blocks it, metres.
    pub height: f64,
    /// Length of one `move_forward`, metres.
    pub forward_step: f64,
    /// One turn, degrees.
    pub turn_deg: f64,
    /// One camera tilt, degrees.
    pub tilt_deg: f64,
    /// The camera tilts at most this far up or down, degrees.
    pub max_tilt_deg: f64,
    /// The episode ends with a forced stop after this many actions.
    pub max_steps: usize,
    /// Whether a blocked step slides along the obstacle.
    pub allow_sliding: bool,
}

impl Default for BodyConfig {
    fn default() -> Self {
        Self {
            radius: 0.18,
            height: 0.88,
            forward_step: 0.25,
            turn_deg: 30.0,
            tilt_deg: 30.0,
            max_tilt_deg: 60.0,
            max_steps: 500,
            allow_sliding: false,
        }
    }
}

impl BodyConfig {
    /// One turn, radians.
    pub fn turn(&self) -> f64 {
        self.turn_deg.to_radians()
    }
}
