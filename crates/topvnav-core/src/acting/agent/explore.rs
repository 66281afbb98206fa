//! Exploration: decide where to go when needed (a [`crate::reasoning::decision::GoalSelector`]),
//! follow the local policy there, drop a moving location the agent makes no progress
//! towards, and climb the [`Escape`] ladder when nothing is reachable.

use super::{Agent, AgentConfig};
use crate::action::Action;
use crate::geometry::Pose;
use crate::perception::frontier::frontiers;
use crate::perception::Snapshot;
use crate::planning::Planner;
use crate::reasoning::decision::DecisionContext;

impl Agent {
    /// The next exploring action from `pose`: level the camera, detect being stuck, decide
    /// anew when the moving location is reached, unreachable or old, and follow the plan.
    pub(super) fn explore(&mut self, pose: Pose) -> Action {
        let Some(map) = self.map.as_ref() else { return Action::TurnLeft };
        let p = pose.position;
        if self.pitch.abs() > 1e-6 {
            return if self.pitch > 0.0 { Action::LookDown } else { Action::LookUp };
        }
        // Stuck: little progress for a while (turning on the spot, bumping): decide anew.
        let n = self.config.stuck_steps as usize;
        if self.current.is_some() && self.since_decision as usize >= n && self.history.len() > n {
            let moved = self.history[self.history.len() - 1 - n].distance(p);
            if moved < self.config.stuck_distance {
                self.current = None;
                self.stuck += 1;
            }
        }
        // 2. Explore: decide when needed, then follow the plan.
        self.last_frontiers = frontiers(map, self.config.min_frontier_cells);
        for attempt in 0..3 {
            let planner = self.escape.planner(self.step, &self.planner, &self.squeeze);
            let arrived = self.current.as_ref().is_some_and(|d| d.goal.distance(p) <= d.tolerance + 0.1);
            if self.current.is_none() || arrived || self.since_decision >= self.config.decision_interval || attempt >= 1
            {
                let now = Snapshot {
                    step: self.step,
                    pose,
                    map,
                    objects: &self.objects.instances,
                    frontiers: &self.last_frontiers,
                    history: &self.history,
                };
                let ctx = DecisionContext {
                    now,
                    goal: self.goal,
                    planner,
                    current: self.current.as_ref().filter(|_| attempt == 0 && !arrived).map(|d| d.goal),
                };
                self.current = self.selector.select(&ctx);
                self.decisions += 1;
                self.since_decision = 0;
            }
            let Some(goal) = self.current.clone() else {
                match self.escape.next(&self.config, self.planner.radius, self.step) {
                    Some(a) => return a,
                    None => continue,
                }
            };
            if let Some(plan) = planner.plan(map, p, goal.goal, goal.tolerance) {
                if let Some(a) = self.policy.action(pose, &plan, map) {
                    self.escape.reached();
                    self.since_decision += 1;
                    return a;
                }
            }
            self.current = None;
        }
        // Every decision named a place no path leads to: the same as none at all.
        self.escape.next(&self.config, self.planner.radius, self.step).unwrap_or(Action::TurnLeft)
    }
}

/// The ladder the agent climbs while no moving location can be reached: squeeze, search,
/// stop. Climbing begins anew once something is reachable again.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Escape {
    /// Plans use the squeeze radius before this step.
    pub(super) squeezing_until: u32,
    /// Search turns so far.
    searching: u32,
}

impl Escape {
    /// Something was reachable: the next time nothing is, the climb starts again (the
    /// squeeze excepted, which runs its course).
    pub(super) fn reached(&mut self) {
        self.searching = 0;
    }

    /// The planner to use at `step`: the squeeze body's while the squeeze lasts.
    pub(super) fn planner<'a>(&self, step: u32, normal: &'a Planner, squeeze: &'a Planner) -> &'a Planner {
        if step < self.squeezing_until {
            squeeze
        } else {
            normal
        }
    }

    /// What the agent does when no moving location can be reached: first plan with the
    /// narrower squeeze body for `squeeze_steps` (the map may draw a door or a gap between
    /// furniture a little narrower than it is; `None`: decide again now), then look around
    /// for `search_turns`, then give up with a stop.
    pub(super) fn next(&mut self, cfg: &AgentConfig, radius: f64, step: u32) -> Option<Action> {
        let squeeze = cfg.planner.squeeze_radius;
        if step >= self.squeezing_until && cfg.squeeze_steps > 0 && squeeze > 0.0 && squeeze < radius {
            self.squeezing_until = step + cfg.squeeze_steps;
            return None;
        }
        self.searching += 1;
        Some(if self.searching <= cfg.search_turns { Action::TurnLeft } else { Action::Stop })
    }
}
