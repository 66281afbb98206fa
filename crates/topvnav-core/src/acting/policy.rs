//! The local policy (paper, "Local Policy"): a planned path on the top-view map
//! ([`crate::planning`]) followed with the discrete actions: turn towards a point a little
//! way along it while the heading is off by more than half a turn, else step forward.
//!
//! **A step that the map says hits something is not taken.** A path keeps the body's radius
//! from every obstacle, but the point aimed at cuts the path's corners and a step goes up
//! to half a turn off the aim: round a door jamb that is enough to touch it. Before a step
//! the policy sweeps the body along it over the map ([`step_is_clear`]): a step that would
//! bring it within its radius of an obstacle or a collision mark is replaced by a turn
//! towards a heading whose step is clear, and a clear step half a turn further off the aim
//! is taken when the heading nearer the aim is not clear (so the policy never turns back
//! and forth between the two).

use crate::action::Action;
use crate::body::BodyConfig;
use crate::geometry::{wrap_angle, Pose, WorldPoint};
use crate::perception::map::{Cell, TopViewMap};
use crate::planning::{Plan, PlannerConfig};

/// How a plan is followed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalPolicy {
    /// The policy aims this far along the path, metres.
    pub lookahead: f64,
    /// One turn of the body, radians.
    pub turn: f64,
    /// One forward step of the body, metres.
    pub step: f64,
    /// The body's radius, metres.
    pub radius: f64,
}

impl LocalPolicy {
    /// The policy of `body` with the planner's lookahead.
    pub fn new(planner: &PlannerConfig, body: &BodyConfig) -> Self {
        Self { lookahead: planner.lookahead, turn: body.turn(), step: body.forward_step, radius: body.radius }
    }

    /// The action that follows `plan` from `pose` on `map`: turn while the heading error to
    /// the point `lookahead` metres along the path exceeds half a turn, else move forward;
    /// a step the map says hits something is replaced as the module says. `None` when the
    /// path ends where the agent stands.
    pub fn action(&self, pose: Pose, plan: &Plan, map: &TopViewMap) -> Option<Action> {
        let p = pose.position;
        let target = plan.path.iter().find(|q| q.distance(p) >= self.lookahead).copied();
        let target = target.or_else(|| plan.path.last().copied().filter(|q| q.distance(p) > 0.1))?;
        let d = target - p;
        let err = wrap_angle(d.y.atan2(d.x) - pose.heading);
        let half = self.turn / 2.0;
        let towards = if err > 0.0 { Action::TurnLeft } else { Action::TurnRight };
        let clear = |heading: f64| step_is_clear(map, p, heading, self.step, self.radius);
        let h = pose.heading;
        let turned = |a: Action| if a == Action::TurnLeft { h + self.turn } else { h - self.turn };
        Some(if err.abs() <= half {
            if clear(h) {
                Action::MoveForward
            } else {
                // Straight on hits something: turn to the side whose step is clear, the aim's
                // side first; when neither is, step (the bump will be marked).
                let away = if towards == Action::TurnLeft { Action::TurnRight } else { Action::TurnLeft };
                [towards, away].into_iter().find(|&a| clear(turned(a))).unwrap_or(Action::MoveForward)
            }
        } else if err.abs() <= 3.0 * half && clear(h) && !clear(turned(towards)) {
            // The heading nearer the aim is not clear; this one is, and not far off.
            Action::MoveForward
        } else {
            towards
        })
    }
}

/// Whether a body of `radius` at `from` can step `length` metres along `heading` without
/// coming within its radius of an obstacle or collision mark of `map` (the nearest point
/// of each such cell, not its centre); unknown cells are clear.
pub fn step_is_clear(map: &TopViewMap, from: WorldPoint, heading: f64, length: f64, radius: f64) -> bool {
    let g = map.geometry;
    let dir = WorldPoint::new(heading.cos(), heading.sin());
    let samples = (length / (0.5 * g.cell_size())).ceil().max(1.0) as usize;
    let reach = (radius * g.cells_per_meter).ceil() as i32 + 1;
    let half = 0.5 * g.cell_size();
    // Cells the body already overlaps at the start do not count (it may stand in the
    // inflated band): only what the step brings it nearer to.
    let near = |q: WorldPoint, c: Cell| {
        let o = g.center(c);
        let dx = ((q.x - o.x).abs() - half).max(0.0);
        let dy = ((q.y - o.y).abs() - half).max(0.0);
        dx.hypot(dy)
    };
    (1..=samples).all(|k| {
        let q = from + dir * (length * k as f64 / samples as f64);
        let Some(c) = g.cell_of(q) else { return true };
        (-reach..=reach).all(|dr| {
            (-reach..=reach).all(|dc| {
                let cell = Cell::new(c.row + dr, c.col + dc);
                !map.is_obstacle(cell) || near(q, cell) >= radius || near(q, cell) >= near(from, cell)
            })
        })
    })
}

impl Default for LocalPolicy {
    fn default() -> Self {
        Self::new(&PlannerConfig::default(), &BodyConfig::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::WorldPoint;

    #[test]
    fn the_policy_turns_towards_the_lookahead_point_until_within_half_a_turn() {
        // A path due north-east from the origin, 0.05 m apart.
        let path: Vec<WorldPoint> =
            (0..40).map(|k| WorldPoint::new(0.05 * f64::from(k), 0.05 * f64::from(k))).collect();
        let plan = Plan { path, cost: 0.0, length: 0.0 };
        let policy = LocalPolicy::default();
        let open = crate::perception::map::walled_area(|_| false);
        let at = |deg: f64| policy.action(Pose::new(WorldPoint::new(0.0, 0.0), deg.to_radians()), &plan, &open);
        // The target lies at 45°: facing east the error is +45° > 15°: turn left; facing
        // 31° (error 14°) or 59° (−14°): step; facing 61° (−16°): turn right.
        assert_eq!(at(0.0), Some(Action::TurnLeft));
        assert_eq!(at(31.0), Some(Action::MoveForward));
        assert_eq!(at(59.0), Some(Action::MoveForward));
        assert_eq!(at(61.0), Some(Action::TurnRight));
        // A body that turns 10° at a time steps only within ±5°.
        let fine = LocalPolicy { turn: 10f64.to_radians(), ..policy };
        assert_eq!(
            fine.action(Pose::new(WorldPoint::new(0.0, 0.0), 39f64.to_radians()), &plan, &open),
            Some(Action::TurnLeft)
        );
        // Around a wall's end (the planner's test): from (1, 1) facing east the path leads
        // up and to the right, so the first action turns left; facing 50° it steps.
        let map = crate::perception::map::walled_area(|p| (2.9..3.1).contains(&p.x) && p.y < 3.0);
        let from = WorldPoint::new(1.0, 1.0);
        let around = crate::planning::Planner::default().plan(&map, from, WorldPoint::new(5.0, 1.0), 0.1).unwrap();
        assert_eq!(policy.action(Pose::new(from, 0.0), &around, &map), Some(Action::TurnLeft));
        assert_eq!(policy.action(Pose::new(from, 50f64.to_radians()), &around, &map), Some(Action::MoveForward));
        // A path that ends where the agent stands has no action.
        let here = Plan { path: vec![WorldPoint::new(0.02, 0.0)], cost: 0.0, length: 0.0 };
        assert_eq!(policy.action(Pose::new(WorldPoint::new(0.0, 0.0), 0.0), &here, &open), None);
    }
}
