//! The discrete action space of Habitat's ObjectNav task, which the paper uses.

use serde::{Deserialize, Serialize};

/// One low-level action (paper, "Problem Definition").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Action {
    /// End the episode; success is judged where the agent stands.
    Stop,
    /// Move 0.25 m along the heading (by default), unless something is in the way.
    MoveForward,
    /// Turn counter-clockwise by the turn step (30° by default).
    TurnLeft,
    /// Turn clockwise by the turn step.
    TurnRight,
    /// Tilt the camera up by the tilt step (30° by default).
    LookUp,
    /// Tilt the camera down by the tilt step.
    LookDown,
}

impl Action {
    /// Every action, in Habitat's index order (0 = stop … 5 = look_down).
    pub const ALL: [Action; 6] =
        [Action::Stop, Action::MoveForward, Action::TurnLeft, Action::TurnRight, Action::LookUp, Action::LookDown];

    /// Habitat's integer id for this action.
    pub fn index(self) -> usize {
        Self::ALL.iter().position(|a| *a == self).unwrap_or(0)
    }

    /// The snake_case name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Action::Stop => "stop",
            Action::MoveForward => "move_forward",
            Action::TurnLeft => "turn_left",
            Action::TurnRight => "turn_right",
            Action::LookUp => "look_up",
            Action::LookDown => "look_down",
        }
    }
}
