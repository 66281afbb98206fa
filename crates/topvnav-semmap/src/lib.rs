//! Real homes for the built-in simulator, from the top-down semantic maps that SemExp, PONI,
//! L3MVN and their successors precompute from Gibson, MP3D and HM3D scans.
//!
//! A map is a stack of channels over a grid of 5 cm cells: channel 0 the floor, then one per
//! object category. [`map`] reads SemExp's `*_info.pbz2` files (a bz2-compressed pickle,
//! read by [`pickle`] without Python) and a plain `.npz` form that other maps can be written
//! into with a few lines of NumPy ([`npz`]); [`import`] turns one floor of a map into a
//! `topvnav-scene/1` scene: rooms over the floor grown as SemExp's planner grows it, thin
//! walls along its boundary, obstacles where the map has something unnamed, and an object
//! for every connected part of a category channel, with the categories mapped to ours and
//! those without a name of ours reported.

pub mod import;
pub mod map;
pub mod npz;
pub mod pickle;
