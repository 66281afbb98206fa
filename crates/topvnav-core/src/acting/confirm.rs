//! Goal confirmation: what a goal instance must show before the agent goes to it and stops.
//!
//! A real detector lies: a look-alike labelled as the goal, a box on a wall. A stop at a
//! false detection ends the episode as a failure, so the agent believes an instance only
//! when it was seen from several places, scored well and has a plausible size, and forgets
//! a weakly seen one that near frames contradict ([`crate::perception::objects::ObjectMap::note_misses`]).

use crate::perception::objects::ObjectInstance;
use serde::{Deserialize, Serialize};

/// What a goal instance must show before the agent believes it: a real detector lies (a
/// look-alike labelled as the goal, a box on a wall), and a stop at a false detection ends
/// the episode. Each rule can be switched off on its own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoalCheck {
    /// Sightings from different places ([`crate::perception::objects::ObjectInstance::views`]) it needs
    /// (0 or 1: any).
    pub min_views: u32,
    /// Its best detection score must reach this (0: any).
    pub min_score: f32,
    /// Its extent on the map (the diagonal of its bounding box) must be at most this,
    /// metres (1000: off, the default). No household goal is larger than 3.5 m, but with
    /// blurred masks real instances smear past it: on `train` a 3.5 m bound cost 19 points
    /// of SR (docs/experiments.md, 2026-12-16).
    pub max_extent: f64,
    /// Forget an instance that frames which should have shown it missed this many times,
    /// more often than they saw it ([`crate::perception::objects::ObjectMap::note_misses`]; 0: never).
    pub forget_misses: u32,
    /// Only frames within this distance of the instance count a miss, metres (nearer,
    /// a real instance is rarely missed).
    pub miss_range: f64,
    /// Only instances seen in at most this many frames can be forgotten (a real instance
    /// seen often is not unmade by a few misses).
    pub forget_below: u32,
    /// Facing an instance within reach, the agent stops if a frame detected it within
    /// this many steps (1: only this frame), since a real detector misses now and then.
    pub stop_memory: u32,
}

impl Default for GoalCheck {
    fn default() -> Self {
        Self {
            min_views: 2,
            min_score: 0.5,
            max_extent: 1000.0,
            forget_misses: 3,
            miss_range: 2.5,
            forget_below: 3,
            stop_memory: 3,
        }
    }
}

impl GoalCheck {
    /// Every check off: the agent believes an instance seen in enough frames.
    pub fn off() -> Self {
        Self {
            min_views: 0,
            min_score: 0.0,
            max_extent: 1000.0,
            forget_misses: 0,
            miss_range: 0.0,
            forget_below: 0,
            stop_memory: 1,
        }
    }

    /// The part of the checks that forgets instances frames contradict.
    pub fn misses(&self) -> crate::perception::objects::MissRule {
        crate::perception::objects::MissRule {
            forget_misses: self.forget_misses,
            miss_range: self.miss_range,
            forget_below: self.forget_below,
        }
    }

    /// Whether `o` passes the checks.
    pub fn passes(&self, o: &ObjectInstance) -> bool {
        o.views >= self.min_views && o.best_score >= self.min_score && o.extent() <= self.max_extent
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::category::Category;
    use crate::geometry::WorldPoint;

    #[test]
    fn the_goal_check_asks_for_views_score_and_a_plausible_size() {
        let check = GoalCheck { max_extent: 3.5, ..GoalCheck::default() };
        let ok =
            ObjectInstance { best_score: 0.8, ..ObjectInstance::at_point(1, Category::Bed, WorldPoint::new(0.0, 0.0)) };
        assert!(check.passes(&ok));
        assert!(!check.passes(&ObjectInstance { views: 1, ..ok.clone() }), "one view");
        assert!(!check.passes(&ObjectInstance { best_score: 0.45, ..ok.clone() }), "a low score");
        // A 3 × 2 m box: diagonal 3.61 m > 3.5 m.
        let big = ObjectInstance { max: WorldPoint::new(3.0, 2.0), ..ok.clone() };
        assert!((big.extent() - 13f64.sqrt()).abs() < 1e-12);
        assert!(!check.passes(&big), "too large for any goal");
        assert!(GoalCheck::off().passes(&ObjectInstance { views: 0, best_score: 0.0, ..big }));
    }
}
