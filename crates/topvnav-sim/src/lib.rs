//! The built-in simulator: houses, RGB-D + semantic rendering, Habitat-style actions,
//! episodes and metrics.
//!
//! It plays Habitat's part for topvnav: the same sensors (640 × 480, HFOV 79°, camera at
//! 0.88 m, depth 0.5–5 m), the same action space and step sizes, the same metrics
//! (success, SPL, soft SPL, distance to goal), so the agent never knows the difference.

pub mod bvh;
pub mod detector;
pub mod dynamics;
pub mod env;
pub mod episode;
pub mod geom2d;
pub mod goal;
pub mod habitat_dataset;
pub mod habitat_episodes;
pub mod metrics;
pub mod navgrid;
pub mod oracle;
pub mod plan;
pub mod procgen;
pub mod render;
pub mod scene;
pub mod world;

pub use detector::{SimulatedDetector, SimulatedDetectorConfig};
pub use dynamics::{AgentState, BodyConfig};
pub use env::{playable, Env, House, HouseCache, SimConfig};
pub use episode::{Episode, SceneRef, Split};
pub use goal::{GoalRegion, SuccessRule};
pub use metrics::EpisodeMetrics;
pub use navgrid::{DistanceField, GridCell, NavGrid};
pub use render::{render, Frame, SensorConfig};
pub use scene::{RoomType, Scene, SceneError};
pub use world::World;
