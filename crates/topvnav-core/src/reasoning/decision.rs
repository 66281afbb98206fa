//! The decision seam (paper, Fig. 2: the step from the map to a moving location): what a
//! decision sees ([`DecisionContext`]), what it yields ([`Decision`]), who makes it
//! ([`GoalSelector`]: the nearest-frontier baseline here, TopV-Nav's MLLM-driven decision in
//! [`crate::reasoning::topv`]), and the record of one TopV-Nav decision ([`DecisionLog`]). The agent
//! loop ([`crate::acting::agent`]) and the selectors both depend on this module, and not on each other.

use crate::category::Category;
use crate::geometry::WorldPoint;
use crate::perception::observation::RgbImage;
use crate::perception::Snapshot;
use crate::planning::Planner;
use crate::prompting::avpg::Layout;
use crate::prompting::dms::Zoom;
use crate::prompting::key_area::KeyAreas;
use crate::reasoning::ptd;
use crate::reasoning::reasoner::{MarkerScores, ReasonerStats, RegionAnswer, Reply, TargetAnswer};
use serde::{Deserialize, Serialize};

/// How close to a frontier's midpoint counts as having reached it, metres.
const FRONTIER_TOLERANCE: f64 = 0.3;

/// What a goal selector sees when it decides.
#[derive(Debug, Clone, Copy)]
pub struct DecisionContext<'a> {
    /// What the agent knows now.
    pub now: Snapshot<'a>,
    /// What it looks for.
    pub goal: Category,
    /// The planner, to test reachability.
    pub planner: &'a Planner,
    /// The moving location still being followed when this is a periodic re-decision (the
    /// decision interval ran out before arrival); `None` after arrival, a failed plan or
    /// stuck detection. Selectors may keep it rather than turn back and forth.
    pub current: Option<WorldPoint>,
}

/// A moving location chosen by a decision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// Where to go, world metres.
    pub goal: WorldPoint,
    /// How close counts as arrived, metres.
    pub tolerance: f64,
}

/// Chooses where the agent goes next (the agent's "decision").
pub trait GoalSelector: Send {
    /// A new moving location, or `None` when there is nothing left to explore.
    fn select(&mut self, ctx: &DecisionContext) -> Option<Decision>;
    /// A short name for logs.
    fn name(&self) -> &'static str;
    /// The reasoner's calls and fallbacks so far (none for selectors without one).
    fn stats(&self) -> ReasonerStats {
        ReasonerStats::default()
    }
    /// The latest decision's full record, for selectors that keep one.
    fn last_log(&self) -> Option<&DecisionLog> {
        None
    }
}

/// Nearest-frontier exploration: go to the frontier with the shortest planned path
/// (the classic FBE baseline, no reasoning).
#[derive(Debug, Clone, Copy, Default)]
pub struct NearestFrontier;

impl GoalSelector for NearestFrontier {
    fn select(&mut self, ctx: &DecisionContext) -> Option<Decision> {
        let p = ctx.now.pose.position;
        // One search from the agent weighs every frontier: the nearest few by straight
        // line are often pockets behind furniture that no path reaches.
        let field = ctx.planner.costs_from(ctx.now.map, p)?;
        ctx.now
            .frontiers
            .iter()
            .filter(|f| f.midpoint_world.distance(p) > 0.5)
            .map(|f| (field.within(f.midpoint_world, FRONTIER_TOLERANCE), f))
            .filter(|(cost, _)| cost.is_finite())
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, f)| Decision { goal: f.midpoint_world, tolerance: FRONTIER_TOLERANCE })
    }

    fn name(&self) -> &'static str {
        "frontier"
    }
}

/// Everything one decision saw and said, for logs and `--save-maps`.
#[derive(Debug, Clone)]
pub struct DecisionLog {
    /// Step of the decision.
    pub step: u32,
    /// The full AVPG image and its layout.
    pub full: (RgbImage, Layout),
    /// The DMS zoom and its re-rendered view, when DMS zoomed in.
    pub zoom: Option<(Zoom, RgbImage, Layout)>,
    /// The markers.
    pub markers: KeyAreas,
    /// DMS answer.
    pub region: Option<Reply<RegionAnswer>>,
    /// PTD target answer.
    pub target: Option<Reply<TargetAnswer>>,
    /// PTD scores.
    pub scores: Option<Reply<MarkerScores>>,
    /// The fused value map (Gaussian fusion only).
    pub value_map: Option<ptd::ValueMap>,
    /// The moving location chosen.
    pub goal: Option<WorldPoint>,
    /// Why the decision fell back to the nearest frontier, if it did.
    pub fallback: Option<String>,
    /// Whether the decision kept the moving location being followed ([`crate::reasoning::topv::TopVNavConfig::commitment`]).
    pub kept: bool,
}

impl DecisionLog {
    /// PTD's value map over the decision's AVPG image: every candidate cell coloured from
    /// blue (low P) to red (the highest), the chosen moving location ringed in black. None
    /// without a value map (Max fusion, or a decision that fell back).
    pub fn value_map_picture(&self) -> Option<RgbImage> {
        let vm = self.value_map.as_ref()?;
        let l = &self.full.1;
        let max = vm.values.iter().map(|v| v.2).fold(1e-12, f64::max);
        let half = l.scale / l.map.cells_per_meter / 2.0;
        let mut canvas = crate::prompting::canvas::Canvas { image: self.full.0.clone() };
        for (_, w, v) in &vm.values {
            let (x, y) = l.world_to_pixel(*w);
            let t = (v / max).clamp(0.0, 1.0);
            let c = [(255.0 * t) as u8, (80.0 * (1.0 - t)) as u8, (255.0 * (1.0 - t)) as u8];
            canvas.fill_rect(x - half, y - half, x + half, y + half, c, 0.75);
        }
        if let Some(g) = self.goal {
            let (x, y) = l.world_to_pixel(g);
            canvas.ring(x, y, 10.0, 3.0, [0, 0, 0]);
        }
        Some(canvas.image)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::frontier::Frontier;
    use crate::perception::map::walled_area;
    use crate::Pose;

    #[test]
    fn the_nearest_frontier_is_nearest_by_path_among_all_of_them() {
        // A solid block x ∈ [1.8, 4.2], y < 2.2, with seven frontier midpoints inside it
        // (pockets no path reaches, 1.9–3 m from the agent at (1, 3)), and one open frontier
        // at (5.5, 3.5), 4.5 m away: the nearest six by straight line are all pockets.
        let map = walled_area(|p| (1.8..4.2).contains(&p.x) && p.y < 2.2);
        let frontier = |x: f64, y: f64| {
            let c = map.geometry.cell_of(WorldPoint::new(x, y)).unwrap();
            Frontier { cells: vec![c], midpoint: c, midpoint_world: map.geometry.center(c) }
        };
        let mut fs: Vec<Frontier> =
            [(2.4, 1.6), (2.8, 1.6), (3.2, 1.6), (2.4, 1.0), (2.8, 1.0), (3.2, 1.0), (3.6, 0.6)]
                .iter()
                .map(|&(x, y)| frontier(x, y))
                .collect();
        fs.push(frontier(5.5, 3.5));
        let planner = Planner::default();
        let pose = Pose::new(WorldPoint::new(1.0, 3.0), 0.0);
        let ctx = DecisionContext {
            now: Snapshot { step: 0, pose, map: &map, objects: &[], frontiers: &fs, history: &[] },
            goal: Category::Toilet,
            planner: &planner,
            current: None,
        };
        let d = NearestFrontier.select(&ctx).expect("the open frontier is reachable");
        assert!(d.goal.distance(WorldPoint::new(5.5, 3.5)) < 0.05, "{:?}", d.goal);
        // Of two open frontiers, the shorter path wins, not the shorter straight line. A wall
        // at x ∈ [1.8, 2.0] above y = 2.4: (2.6, 3.0) is 1.6 m away in a straight line, but
        // the path dips below the wall's end, ≥ hypot(0.9, 0.78) + hypot(0.7, 0.78) − 0.3 ≈
        // 1.94 m; (1.0, 1.0) is 2.0 m away, 1.7 m with the 0.3 m tolerance, straight down.
        let walled = walled_area(|p| (1.8..2.0).contains(&p.x) && p.y > 2.4);
        let fs = vec![frontier(2.6, 3.0), frontier(1.0, 1.0)];
        let ctx = DecisionContext { now: Snapshot { map: &walled, frontiers: &fs, ..ctx.now }, ..ctx };
        let d = NearestFrontier.select(&ctx).unwrap();
        let by_path = |q: WorldPoint| planner.plan(&walled, pose.position, q, 0.3).unwrap().cost;
        let (a, b) = (by_path(fs[0].midpoint_world), by_path(fs[1].midpoint_world));
        assert!(b < a, "down {b} vs behind the wall {a}");
        assert!(d.goal.distance(fs[1].midpoint_world) < 1e-9, "{:?}", d.goal);
    }
}
