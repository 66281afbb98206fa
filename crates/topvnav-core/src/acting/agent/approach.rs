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

    /// The nearest goal instance seen but not yet believed only for want of sightings (it
    /// has the score and size the checks ask, not the views or frames), and not set aside:
    /// the agent goes to look at it again, as a robot that glimpsed the goal would.
    pub(super) fn sighted_goal(&mut self, p: WorldPoint) -> Option<ObjectInstance> {
        let step = self.step;
        self.set_aside.retain(|(_, until)| *until > step);
        let (set_aside, check) = (&self.set_aside, self.config.confirm);
        self.objects
            .of_category(self.goal)
            .filter(|o| {
                o.best_score >= check.min_score
                    && o.extent() <= check.max_extent
                    && o.misses == 0
                    && !set_aside.iter().any(|(id, _)| *id == o.id)
            })
            .min_by(|a, b| a.distance(p).total_cmp(&b.distance(p)))
            .cloned()
    }

    /// The next action towards `o`: turn to face it, step or stop when the frame shows it,
    /// tilt up then down to find it, or walk to a place in view of it. `None`: no way to
    /// stand in view of it (or, there, to see it), so the agent explores for a while. An
    /// instance not yet believed (`believed` false) is looked at, never stopped at: where
    /// the agent would stop it turns, for a sighting from another heading.
    pub(super) fn approach(&mut self, o: &ObjectInstance, pose: Pose, believed: bool) -> Option<Action> {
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
                    if !believed {
                        return Some(Action::TurnLeft);
                    }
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
        // A place to stand in view of it, with the body's radius; else with the squeeze's,
        // for a door the map draws a little narrower than it is (collision marks keep the
        // body's radius: a gap the body was stopped at stays shut).
        let reach = APPROACH_SHARE * self.config.stop_distance;
        let planners = [self.escape.planner(self.step, &self.planner, &self.squeeze), &self.squeeze];
        for planner in planners {
            if let Some(place) = approach_place(map, planner, p, o, reach) {
                if let Some(plan) = planner.plan(map, p, place, 0.5 * map.geometry.cell_size()) {
                    if let Some(a) = self.policy.action(pose, &plan, map) {
                        return Some(a);
                    }
                }
            }
        }
        // No way to stand in view of it as the map is now: explore for a while.
        self.navigation.approach_unreachable += 1;
        None
    }
}

/// The share of the stop distance within which the approach looks for a place to stand:
/// a little inside it, so that the place still counts as near when the map moves a cell.
const APPROACH_SHARE: f64 = 0.9;

/// How much a metre nearer the instance is worth against a metre more of path when the
/// approach picks its place: nearer places keep the stop inside the success distance when
/// the map's extent of the instance is off.
const NEARNESS_WEIGHT: f64 = 2.0;

/// Where to stand to stop at `o`: of the places (seen free, or not seen yet) the planner
/// reaches from `from` that lie
/// within `reach` of the instance's extent with nothing of the map between them and it
/// (but the instance's own cells), the one with the least path cost plus [`NEARNESS_WEIGHT`] times its
/// distance. None when there is no such place.
pub fn approach_place(
    map: &TopViewMap,
    planner: &crate::planning::Planner,
    from: WorldPoint,
    o: &ObjectInstance,
    reach: f64,
) -> Option<WorldPoint> {
    let g = map.geometry;
    let field = planner.costs_from(map, from)?;
    let pad = WorldPoint::new(reach, reach);
    let (lo, hi) = (g.cell_of(o.min - pad)?, g.cell_of(o.max + pad)?);
    let mut best: Option<(f64, WorldPoint)> = None;
    for row in lo.row.min(hi.row)..=lo.row.max(hi.row) {
        for col in lo.col.min(hi.col)..=lo.col.max(hi.col) {
            let c = crate::perception::map::Cell::new(row, col);
            let cost = field.at(c);
            if !cost.is_finite() || map.is_obstacle(c) {
                continue;
            }
            let q = g.center(c);
            let d = o.distance(q);
            if d > reach {
                continue;
            }
            let score = cost + NEARNESS_WEIGHT * d;
            if best.is_some_and(|(b, _)| b <= score) {
                continue;
            }
            if sees(map, q, o) {
                best = Some((score, q));
            }
        }
    }
    best.map(|(_, q)| q)
}

/// How far around an instance's extent obstacle cells count as the instance itself (its
/// own points, and what it stands against), metres.
const OWN_CELLS: f64 = 0.3;

/// Whether the map lets `q` see instance `o`: the segment to the nearest point of its
/// extent crosses no obstacle cell but those within [`OWN_CELLS`] of the extent.
fn sees(map: &TopViewMap, q: WorldPoint, o: &ObjectInstance) -> bool {
    let near = WorldPoint::new(q.x.clamp(o.min.x, o.max.x), q.y.clamp(o.min.y, o.max.y));
    let d = near.distance(q);
    let step = map.geometry.cell_size() * 0.5;
    let n = (d / step) as usize;
    (1..=n).all(|i| {
        let p = q + (near - q) * (i as f64 * step / d.max(1e-9));
        map.geometry.cell_of(p).is_none_or(|c| !map.is_obstacle(c) || o.distance(map.geometry.center(c)) <= OWN_CELLS)
    })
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
