//! The local policy (paper, "Local Policy"): a planned path on the top-view map
//! ([`crate::planning`]) followed with the discrete actions: turn towards a point a little
//! way along it while the heading is off by more than half a turn, else step forward.

use crate::action::Action;
use crate::body::BodyConfig;
use crate::geometry::{wrap_angle, Pose};
use crate::planning::{Plan, PlannerConfig};

/// How a plan is followed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalPolicy {
    /// The policy aims this far along the path, metres.
    pub lookahead: f64,
    /// One turn of the body, radians.
    pub turn: f64,
}

impl LocalPolicy {
    /// The policy of `body` with the planner's lookahead.
    pub fn new(planner: &PlannerConfig, body: &BodyConfig) -> Self {
        Self { lookahead: planner.lookahead, turn: body.turn() }
    }

    /// The action that follows `plan` from `pose`: turn while the heading error to the
    /// point `lookahead` metres along the path exceeds half a turn, else move forward.
    /// `None` when the path ends where the agent stands.
    pub fn action(&self, pose: Pose, plan: &Plan) -> Option<Action> {
        let p = pose.position;
        let target = plan.path.iter().find(|q| q.distance(p) >= self.lookahead).copied();
        let target = target.or_else(|| plan.path.last().copied().filter(|q| q.distance(p) > 0.1))?;
        let d = target - p;
        let err = wrap_angle(d.y.atan2(d.x) - pose.heading);
        let half = self.turn / 2.0;
        Some(if err > half {
            Action::TurnLeft
        } else if err < -half {
            Action::TurnRight
        } else {
            Action::MoveForward
        })
    }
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
        let at = |deg: f64| policy.action(Pose::new(WorldPoint::new(0.0, 0.0), deg.to_radians()), &plan);
        // The target lies at 45°: facing east the error is +45° > 15°: turn left; facing
        // 31° (error 14°) or 59° (−14°): step; facing 61° (−16°): turn right.
        assert_eq!(at(0.0), Some(Action::TurnLeft));
        assert_eq!(at(31.0), Some(Action::MoveForward));
        assert_eq!(at(59.0), Some(Action::MoveForward));
        assert_eq!(at(61.0), Some(Action::TurnRight));
        // A body that turns 10° at a time steps only within ±5°.
        let fine = LocalPolicy { turn: 10f64.to_radians(), ..policy };
        assert_eq!(
            fine.action(Pose::new(WorldPoint::new(0.0, 0.0), 39f64.to_radians()), &plan),
            Some(Action::TurnLeft)
        );
        // Around a wall's end (the planner's test): from (1, 1) facing east the path leads
        // up and to the right, so the first action turns left; facing 50° it steps.
        let map = crate::perception::map::walled_area(|p| (2.9..3.1).contains(&p.x) && p.y < 3.0);
        let from = WorldPoint::new(1.0, 1.0);
        let around = crate::planning::Planner::default().plan(&map, from, WorldPoint::new(5.0, 1.0), 0.1).unwrap();
        assert_eq!(policy.action(Pose::new(from, 0.0), &around), Some(Action::TurnLeft));
        assert_eq!(policy.action(Pose::new(from, 50f64.to_radians()), &around), Some(Action::MoveForward));
        // A path that ends where the agent stands has no action.
        let here = Plan { path: vec![WorldPoint::new(0.02, 0.0)], cost: 0.0, length: 0.0 };
        assert_eq!(policy.action(Pose::new(WorldPoint::new(0.0, 0.0), 0.0), &here), None);
    }
}
