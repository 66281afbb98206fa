//! Perception (paper, Fig. 2, left): what a camera delivers, what a detector finds in it,
//! and the top-view map M_t built from depth and pose, with its objects and frontiers.

pub mod alignment;
pub mod detection;
pub mod frontier;
pub mod map;
pub mod objects;
pub mod observation;
