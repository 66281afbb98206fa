//! The TopV-Nav method without I/O.
//!
//! It never reads a file or opens a socket, so a real robot, Habitat and the built-in
//! simulator feed it the same way. The modules follow the paper's Fig. 2, left to right:
//!
//! - [`perception`]: [`observation`] (RGB-D frames and camera poses), [`detection`] (the
//!   detector seam and the ground-truth detector), [`map`] (the top-view map M_t),
//!   [`objects`] (object instances on it), [`alignment`] (the map turned to the walls),
//!   [`frontier`] (frontiers between explored and unknown);
//! - [`prompting`]: [`key_area`] (DBSCAN key areas, the markers), [`avpg`] (the map image
//!   with its visual prompts), [`canvas`] (drawing and text), [`dms`] (Dynamic Map Scaling);
//! - [`reasoning`]: [`reasoner`] (the three questions and their answers), [`ptd`] (Eq. 8's
//!   value map), [`decision`] (the seam between the agent and who decides, and the
//!   nearest-frontier baseline), [`topv`] (TopV-Nav's decision);
//! - [`acting`]: [`agent`] (the step loop), [`policy`] (the local planner), [`confirm`]
//!   (goal checks before stopping).
//!
//! Shared by all: [`geometry`] (points and poses in metres), [`category`] (the object
//! vocabulary), [`action`] (the discrete actions), [`rng`] (a bit-stable random
//! generator), [`habitat`] (Habitat's frames and conventions), [`queue`] (the bucket queue
//! of shortest-path searches). Every module is also
//! reachable at the crate's root (`topvnav_core::perception::map`), as the rest of topvnav uses them.

pub mod acting;
pub mod action;
pub mod body;
pub mod category;
pub mod geometry;
pub mod habitat;
pub mod perception;
pub mod planning;
pub mod prompting;
pub mod queue;
pub mod reasoning;
pub mod rng;

pub use action::Action;
pub use body::BodyConfig;
pub use category::Category;
pub use geometry::{Pose, WorldPoint};
pub use perception::observation::{CameraPose, DepthImage, Intrinsics, Observation, RgbImage, SemanticImage};
pub use rng::Rng;
