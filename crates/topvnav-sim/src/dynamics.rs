//! Habitat-style agent dynamics: discrete actions, a disc-shaped body and collisions.
//!
//! `move_forward` advances 0.25 m along the heading unless something is in the way; with
//! sliding off (habitat-lab's ObjectNav setting `allow_sliding: false`) the agent stops
//! where its body first touches an obstacle, found in 1 cm increments, so it can never
//! pass through a wall (walls are 10 cm thick, the body 36 cm wide). With sliding on, the
//! rest of the step continues along the obstacle's surface.

use crate::world::World;
use serde::{Deserialize, Serialize};
use topvnav_core::geometry::wrap_angle;
use topvnav_core::{Action, Pose, WorldPoint};

/// The body and its actions: the one description the agent plans with too
/// ([`topvnav_core::body`]).
pub use topvnav_core::body::BodyConfig;

/// Where the agent is and where its camera looks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// Position and heading on the floor.
    pub pose: Pose,
    /// Camera tilt, radians, positive up.
    pub pitch: f64,
}

/// What one action did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepOutcome {
    /// Metres actually moved.
    pub moved: f64,
    /// Whether a forward step was cut short by an obstacle.
    pub collided: bool,
}

/// Sub-step of the collision sweep, metres.
const SWEEP: f64 = 0.01;

/// Applies `action` to `state` in `world`.
pub fn apply(world: &World, cfg: &BodyConfig, state: &mut AgentState, action: Action) -> StepOutcome {
    let none = StepOutcome { moved: 0.0, collided: false };
    match action {
        Action::Stop => none,
        Action::TurnLeft => {
            state.pose.heading = wrap_angle(state.pose.heading + cfg.turn_deg.to_radians());
            none
        }
        Action::TurnRight => {
            state.pose.heading = wrap_angle(state.pose.heading - cfg.turn_deg.to_radians());
            none
        }
        Action::LookUp | Action::LookDown => {
            state.pitch = topvnav_core::habitat::tilt_after(state.pitch, action, cfg.tilt_deg, cfg.max_tilt_deg);
            none
        }
        Action::MoveForward => {
            let start = state.pose.position;
            let d = state.pose.forward() * cfg.forward_step;
            let (mut p, blocked) = sweep(world, cfg, start, d);
            if blocked && cfg.allow_sliding {
                let rest = d * (1.0 - p.distance(start) / cfg.forward_step);
                if let Some(t) = slide_direction(world, cfg, p, d) {
                    let along = t * rest.dot(t);
                    p = sweep(world, cfg, p, along).0;
                }
            }
            state.pose.position = p;
            StepOutcome { moved: p.distance(start), collided: blocked }
        }
    }
}

/// Moves from `from` by `d` until the body would touch an obstacle; the end point and
/// whether it was blocked.
fn sweep(world: &World, cfg: &BodyConfig, from: WorldPoint, d: WorldPoint) -> (WorldPoint, bool) {
    let len = d.norm();
    if len == 0.0 {
        return (from, false);
    }
    let n = (len / SWEEP).ceil() as usize;
    let mut last = from;
    for k in 1..=n {
        let p = from + d * (k as f64 / n as f64);
        if world.disc_collides(p, cfg.radius, cfg.height) || world.room_index_at(p).is_none() {
            return (last, true);
        }
        last = p;
    }
    (last, false)
}

/// The unit tangent of the obstacle the body touches when moving along `d` from `p`.
fn slide_direction(world: &World, cfg: &BodyConfig, p: WorldPoint, d: WorldPoint) -> Option<WorldPoint> {
    let probe = p + d * (SWEEP / d.norm());
    let nearest = world
        .prisms
        .iter()
        .filter(|pr| pr.z0 < cfg.height)
        .map(|pr| pr.rect.nearest_point(probe))
        .min_by(|a, b| a.distance(probe).total_cmp(&b.distance(probe)))?;
    let n = probe - nearest;
    let len = n.norm();
    if len < 1e-9 {
        return None;
    }
    let t = (n * (1.0 / len)).perp();
    Some(if t.dot(d) >= 0.0 { t } else { t * -1.0 })
}
