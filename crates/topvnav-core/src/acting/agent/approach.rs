//! The goal approach: walk to a confirmed goal instance, face it, and stop where the frame
//! shows it within reach; in reach but out of view, tilt to find it.

use super::Agent;
use crate::action::Action;
use crate::geometry::{wrap_angle, Pose, WorldPoint};
use crate::perception::map::TopViewMap;
use crate::perception::objects::ObjectInstance;

impl Agent {
    /// The nearest goal instance that passes the goal checks (seen often enough,
    /// [`crate::acting::confirm::GoalCheck`]) and is not set aside.
    pub(super) fn confirmed_goal(&mut self, p: WorldPoint) -> Option<ObjectInstance> {
        let step = self.step;
        self.set_aside.retain(|(_, until)| *until > step);
        let set_aside = &self.set_aside;
        self.objects
            .of_category(self.goal)
            .filter(|o| {
                o.observations >= self.config.confirm_observations
                    && self.config.confirm.passes(o)
                    && !set_aside.iter().any(|(id, _)| *id == o.id)
            })
            .min_by(|a, b| a.distance(p).total_cmp(&b.distance(p)))
            .cloned()
    }

    /// The next action towards `o`: turn to face it, step or stop when the frame shows it,
    /// tilt up then down to find it, or walk to a place in view of it. `None`: no way to
    /// stand in view of it (or, there, to see it), so the agent explores for a while.
    pub(super) fn approach(&mut self, o: &ObjectInstance, pose: Pose) -> Option<Action> {
        let map = self.map.as_ref()?;
        let p = pose.position;
        let step = self.step;
        let near = WorldPoint::new(p.x.clamp(o.min.x, o.max.x), p.y.clamp(o.min.y, o.max.y));
        let in_sight = line_of_sight(map, p, near, 0.25);
        if o.distance(p) <= self.config.stop_distance && in_sight {
            let d = o.centroid - p;
            let err = wrap_angle(d.y.atan2(d.x) - pose.heading);
            if err.abs() > self.policy.turn / 2.0 {
                self.looked_up = false;
                return Some(if err > 0.0 { Action::TurnLeft } else { Action::TurnRight });
            }
            // Facing it: stop once this frame shows it within reach (or a step
            // towards it was blocked); else tilt to find it.
            // This frame was step − 1 (the count moved on after perceiving it).
            let frames_since = step.saturating_sub(1).saturating_sub(o.last_seen);
            let memory = self.config.confirm.stop_memory;
            let recent = memory > 1 && frames_since < memory;
            if self.seen_now.contains(&o.id) || (recent && self.pitch.abs() < 1e-6) {
                let blocked = self.blocked_in_a_row > 0 && self.last_action == Some(Action::MoveForward);
                return Some(if o.last_range <= self.config.stop_reach || blocked {
                    self.stopped_at_goal = true;
                    Action::Stop
                } else {
                    Action::MoveForward
                });
            }
            // Up first (pictures, wall tvs), back to level, then down to −60°. Level
            // after looking up reads like level before it, hence the flag.
            if self.pitch.abs() < 1e-6 && !self.looked_up {
                self.looked_up = true;
                return Some(Action::LookUp);
            }
            if self.pitch > -0.6 {
                return Some(Action::LookDown);
            }
            // In view at no tilt: it is not where the map has it (or was seen
            // through a gap the map lacks). Look elsewhere for a while.
            self.looked_up = false;
            return None;
        }
        self.looked_up = false;
        if self.pitch.abs() > 1e-6 {
            return Some(if self.pitch > 0.0 { Action::LookDown } else { Action::LookUp });
        }
        let tolerance = if in_sight { self.config.stop_distance * 0.8 } else { 0.3 };
        let planner = self.escape.planner(self.step, &self.planner, &self.squeeze);
        if let Some(plan) = planner.plan(map, p, near, tolerance) {
            if let Some(a) = self.policy.action(pose, &plan) {
                return Some(a);
            }
        }
        // No way to stand in view of it as the map is now: explore for a while.
        None
    }
}

/// Whether the segment from `a` to `b` crosses no obstacle cell of the map, ignoring the
/// last `skip` metres (the object itself may be mapped as an obstacle).
pub fn line_of_sight(map: &TopViewMap, a: WorldPoint, b: WorldPoint, skip: f64) -> bool {
    let d = b.distance(a);
    let step = map.geometry.cell_size() * 0.5;
    let n = ((d - skip).max(0.0) / step) as usize;
    (1..=n).all(|i| {
        let q = a + (b - a) * (i as f64 * step / d.max(1e-9));
        map.geometry.cell_of(q).is_none_or(|c| !map.is_obstacle(c))
    })
}
