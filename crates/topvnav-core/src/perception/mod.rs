//! Perception (paper, Fig. 2, left): what a camera delivers, what a detector finds in it,
//! and the top-view map M_t built from depth and pose, with its objects and frontiers.

pub mod alignment;
pub mod detection;
pub mod frontier;
pub mod map;
pub mod objects;
pub mod observation;

use crate::geometry::{Pose, WorldPoint};
use crate::perception::frontier::Frontier;
use crate::perception::map::TopViewMap;
use crate::perception::objects::ObjectInstance;

/// What the agent knows at one step, in its map frame: the one snapshot that the decision
/// ([`crate::reasoning::decision::DecisionContext`]), the map image ([`crate::prompting::avpg::Scene`]) and the
/// reasoner's questions ([`crate::reasoning::reasoner::StepContext`]) all borrow.
#[derive(Debug, Clone, Copy)]
pub struct Snapshot<'a> {
    /// The step number in the episode.
    pub step: u32,
    /// The agent's pose.
    pub pose: Pose,
    /// The top-view map.
    pub map: &'a TopViewMap,
    /// Object instances seen so far.
    pub objects: &'a [ObjectInstance],
    /// The current frontiers.
    pub frontiers: &'a [Frontier],
    /// Positions the agent has been at, oldest first.
    pub history: &'a [WorldPoint],
}
