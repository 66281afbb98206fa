//! TopV-Nav's decision (paper, Fig. 2): key-area markers, the AVPG map image, Dynamic Map
//! Scaling, Potential Target Driven fusion, and the moving location — a [`GoalSelector`]
//! for the agent loop, with every component switchable for the paper's ablations.

use crate::avpg::{self, AvpgOptions};
use crate::decision::{Decision, DecisionContext, DecisionLog, GoalSelector, NearestFrontier};
use crate::dms;
use crate::frontier::FrontierDistance;
use crate::geometry::WorldPoint;
use crate::key_area::{markers_of, KeyAreaConfig};
use crate::map::Cell;
use crate::ptd::{self, PtdConfig};
use crate::reasoner::{Query, Reasoner, ReasonerStats, StepContext};
use serde::{Deserialize, Serialize};

/// Which parts of TopV-Nav are on; the defaults are the full method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TopVNavConfig {
    /// The map image.
    pub avpg: AvpgOptions,
    /// Key-area clustering.
    pub key_areas: KeyAreaConfig,
    /// Dynamic Map Scaling.
    pub dms: bool,
    /// Potential Target Driven: ask for p_target and fuse (off: go to the best-scored marker).
    pub ptd: bool,
    /// β and the fusion mode.
    pub fusion: PtdConfig,
    /// Ask for target and scores in one model call.
    pub fused_query: bool,
    /// Candidates closer than this to the agent are not moving locations, metres.
    pub min_goal_distance: f64,
    /// How close counts as arrived, metres.
    pub goal_tolerance: f64,
    /// Candidates this close to a visited position are avoided, metres; when every
    /// reachable candidate is that close, the nearest frontier decides (0: no visited
    /// filter and no such fallback, the paper's argmax).
    pub visited_radius: f64,
    /// Only cells within this distance of a frontier cell are candidate moving locations
    /// (while any exist), metres: a place far from every frontier shows nothing new. The
    /// default 0 lets every reachable explored cell compete, as the paper describes.
    pub frontier_reach: f64,
    /// Hysteresis of periodic re-decisions: the moving location still being followed is
    /// kept while its fused value is at least this share of the new argmax's (0: always
    /// take the new argmax). Not in the paper; it stops an agent whose markers score
    /// alike from crossing the house back and forth at every decision interval. Chosen on
    /// the earlier `val` (docs/experiments.md, 2026-12-15; effect: docs/deviations.md).
    pub commitment: f64,
    /// When no marker scores above this, no area looks more promising than another and the
    /// fused map's argmax is arbitrary: the decision goes to the nearest frontier instead
    /// (0, the default: always fuse). Not in the paper; off because it lost SR and SPL
    /// where it was measured (docs/experiments.md, 2026-12-15).
    pub explore_below: f64,
    /// The fused value of each candidate is weighed by exp(−c / path_scale), c its path
    /// cost from the agent, metres (0, the default: not weighed, the paper's argmax). Not in
    /// the paper: of two places the map values alike, the nearer is the better next step.
    pub path_scale: f64,
}

impl Default for TopVNavConfig {
    fn default() -> Self {
        Self {
            avpg: AvpgOptions::default(),
            key_areas: KeyAreaConfig::default(),
            dms: true,
            ptd: true,
            fusion: PtdConfig::default(),
            fused_query: true,
            min_goal_distance: 1.0,
            goal_tolerance: 0.3,
            visited_radius: 0.75,
            frontier_reach: 0.0,
            commitment: 0.6,
            explore_below: 0.0,
            path_scale: 0.0,
        }
    }
}

/// The TopV-Nav decision maker.
pub struct TopVNav {
    /// Its switches.
    pub config: TopVNavConfig,
    reasoner: Box<dyn Reasoner>,
    last: Option<DecisionLog>,
    fallbacks: u32,
    all_visited: u32,
    unpromising: u32,
    calls: u32,
}

impl TopVNav {
    /// TopV-Nav asking `reasoner`.
    pub fn new(config: TopVNavConfig, reasoner: Box<dyn Reasoner>) -> Self {
        Self { config, reasoner, last: None, fallbacks: 0, all_visited: 0, unpromising: 0, calls: 0 }
    }

    /// The latest decision.
    pub fn last_decision(&self) -> Option<&DecisionLog> {
        self.last.as_ref()
    }
}

impl GoalSelector for TopVNav {
    fn name(&self) -> &'static str {
        "topvnav"
    }

    fn stats(&self) -> ReasonerStats {
        let mut s = self.reasoner.stats();
        s.calls = self.calls;
        if self.fallbacks > 0 {
            *s.fallbacks.entry("decision_to_frontier".into()).or_default() += self.fallbacks;
        }
        for (cause, n) in [("all_visited_to_frontier", self.all_visited), ("unpromising_to_frontier", self.unpromising)]
        {
            if n > 0 {
                *s.fallbacks.entry(cause.into()).or_default() += n;
            }
        }
        s
    }

    fn last_log(&self) -> Option<&DecisionLog> {
        self.last.as_ref()
    }

    /// Markers, the reasoner's answers on the map image (`ask`), the candidate moving
    /// locations (`candidates`), and the choice among them (`choose`); each rule beyond the
    /// paper can hand the decision to the nearest frontier, logged.
    fn select(&mut self, ctx: &DecisionContext) -> Option<Decision> {
        let markers = markers_of(ctx.now.frontiers, ctx.now.objects, &self.config.key_areas);
        if markers.areas.is_empty() && ctx.now.frontiers.is_empty() {
            return None;
        }
        let log = self.ask(ctx, markers);
        let scored = scored_markers(&log);
        // Decided before the reachable cells are flooded: it needs only the scores.
        let below = self.config.explore_below;
        if below > 0.0 && scored.iter().all(|(_, a)| *a < below) {
            self.unpromising += 1;
            return self.hand_to_nearest_frontier(ctx, log, "no marker scored above explore_below");
        }
        match self.candidates(ctx) {
            Ok(candidates) => self.choose(ctx, log, &scored, candidates),
            Err(why) => self.hand_to_nearest_frontier(ctx, log, why),
        }
    }
}

/// Each marker's centroid with its score α (0 when the reasoner gave none).
fn scored_markers(log: &DecisionLog) -> Vec<(WorldPoint, f64)> {
    let alpha = |id: u32| {
        log.scores.as_ref().and_then(|s| s.answer.scores.iter().find(|(i, _)| *i == id).map(|(_, a)| *a)).unwrap_or(0.0)
    };
    log.markers.areas.iter().map(|m| (m.centroid, alpha(m.id))).collect()
}

impl TopVNav {
    /// The map image with `markers`, DMS's region and zoom, and PTD's target and marker
    /// scores on the (possibly zoomed) image: what the reasoner says, in a fresh log.
    fn ask(&mut self, ctx: &DecisionContext, markers: crate::key_area::KeyAreas) -> DecisionLog {
        let cfg = self.config;
        let scene = avpg::Scene { now: ctx.now, markers: &markers.areas };
        let full = avpg::render(&scene, avpg::default_view(&scene, &cfg.avpg), &cfg.avpg);
        let context = StepContext { now: ctx.now, markers: &markers.areas };
        let mut log = DecisionLog {
            step: ctx.now.step,
            full,
            zoom: None,
            markers: markers.clone(),
            region: None,
            target: None,
            scores: None,
            value_map: None,
            goal: None,
            fallback: None,
            kept: false,
        };
        // DMS: where to look closer, and how much.
        if cfg.dms {
            let q = Query { image: &log.full.0, layout: &log.full.1, goal: ctx.goal, context };
            self.calls += 1;
            if let Ok(r) = self.reasoner.select_region(&q) {
                let z = dms::zoom(&log.full.1, r.answer.center);
                if z.scale > 1.0 + 1e-9 {
                    let (img, layout) = avpg::render(&scene, z.view, &cfg.avpg);
                    log.zoom = Some((z, img, layout));
                }
                log.region = Some(r);
            }
        }
        // PTD: the target and the marker scores, on the (possibly zoomed) map.
        let (image, layout) = match &log.zoom {
            Some((_, img, l)) => (img, l),
            None => (&log.full.0, &log.full.1),
        };
        let q = Query { image, layout, goal: ctx.goal, context };
        let (mut target, mut scores) = (None, None);
        if cfg.ptd && cfg.fused_query {
            self.calls += 1;
            if let Ok((t, s)) = self.reasoner.target_and_scores(&q) {
                (target, scores) = (Some(t), Some(s));
            }
        } else {
            if cfg.ptd {
                self.calls += 1;
                target = self.reasoner.predict_target(&q).ok();
            }
            if !markers.areas.is_empty() {
                self.calls += 1;
                scores = self.reasoner.score_markers(&q).ok();
            }
        }
        (log.target, log.scores) = (target, scores);
        log
    }

    /// The candidate moving locations: reachable explored free cells at least
    /// `min_goal_distance` away, not within `visited_radius` of the walked path, and (with
    /// `frontier_reach`) near a frontier while any are. `Err` says why the nearest frontier
    /// decides instead: every reachable place was visited.
    fn candidates(&mut self, ctx: &DecisionContext) -> Result<Vec<(Cell, WorldPoint)>, &'static str> {
        let cfg = self.config;
        let p = ctx.now.pose.position;
        let candidates: Vec<_> = ctx
            .planner
            .reachable_free_cells(ctx.now.map, p)
            .into_iter()
            .filter(|(_, w)| w.distance(p) >= cfg.min_goal_distance)
            .collect();
        // Only places not yet visited, so that decisions push exploration forward.
        let reachable = candidates.len();
        let fresh: Vec<_> = if cfg.visited_radius > 0.0 {
            candidates
                .into_iter()
                .filter(|(_, w)| ctx.now.history.iter().all(|h| h.distance(*w) > cfg.visited_radius))
                .collect()
        } else {
            candidates
        };
        // Every reachable place already walked past (a false obstacle or a bumped door may
        // have closed the way on): the value map can only send the agent back and forth
        // between visited places, so the nearest frontier decides.
        if fresh.is_empty() && reachable > 0 {
            self.all_visited += 1;
            return Err("every reachable place was visited");
        }
        if cfg.frontier_reach > 0.0 {
            let reach = FrontierDistance::new(ctx.now.map, ctx.now.frontiers);
            let near: Vec<_> = fresh.iter().copied().filter(|(c, _)| reach.at(*c) <= cfg.frontier_reach).collect();
            if !near.is_empty() {
                return Ok(near);
            }
        }
        Ok(fresh)
    }

    /// The moving location among `candidates`: PTD's value map (Eq. 8, or Max) and its
    /// argmax, kept on the location being followed while it is worth `commitment` of the
    /// best; with PTD off the best-scored marker, reached at its nearest candidate.
    fn choose(
        &mut self,
        ctx: &DecisionContext,
        mut log: DecisionLog,
        scored: &[(WorldPoint, f64)],
        candidates: Vec<(Cell, WorldPoint)>,
    ) -> Option<Decision> {
        let cfg = self.config;
        let p = ctx.now.pose.position;
        let target = log.target.as_ref().map(|t| t.answer.target);
        let goal = if cfg.ptd && (target.is_some() || !scored.is_empty()) {
            let mut vm = ptd::ValueMap::new(ptd::bumps(scored, target, &cfg.fusion), candidates, cfg.fusion.fusion);
            if cfg.path_scale > 0.0 {
                if let Some(field) = ctx.planner.costs_from(ctx.now.map, p) {
                    vm = vm.weighed(|c| (-field.at(c) / cfg.path_scale).exp());
                }
            }
            let mut g = vm.argmax();
            if let (Some(cur), Some(best)) = (ctx.current.filter(|_| cfg.commitment > 0.0), vm.best) {
                let cell = ctx.now.map.geometry.cell_of(cur);
                let still = vm.values.iter().find(|v| Some(v.0) == cell);
                if let Some(&(_, w, _)) = still.filter(|v| v.2 >= cfg.commitment * vm.values[best].2) {
                    g = Some(w);
                    log.kept = true;
                }
            }
            log.value_map = Some(vm);
            g
        } else {
            // PTD off: the best-scored marker, reached at its nearest reachable cell.
            ptd::best_marker(scored)
                .and_then(|m| candidates.iter().min_by(|a, b| a.1.distance(m).total_cmp(&b.1.distance(m))).map(|c| c.1))
        };
        let Some(g) = goal else {
            self.fallbacks += 1;
            return self.hand_to_nearest_frontier(ctx, log, "no reachable moving location from the reasoner's answers");
        };
        log.goal = Some(g);
        self.last = Some(log);
        Some(Decision { goal: g, tolerance: cfg.goal_tolerance })
    }

    /// Hands the decision to the nearest frontier, logging `why`.
    fn hand_to_nearest_frontier(&mut self, ctx: &DecisionContext, mut log: DecisionLog, why: &str) -> Option<Decision> {
        let decision = NearestFrontier.select(ctx);
        log.fallback = Some(format!("{why}: nearest frontier"));
        log.goal = decision.as_ref().map(|d| d.goal);
        self.last = Some(log);
        decision
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::category::Category;
    use crate::frontier::Frontier;
    use crate::geometry::Pose;
    use crate::map::{walled_area, TopViewMap};
    use crate::perception::Snapshot;
    use crate::policy::Planner;
    use crate::reasoner::{MarkerScores, ReasonerError, RegionAnswer, Reply, TargetAnswer};

    /// Answers every question the same way: this target, α for every marker but the one
    /// at `best`'s place (within 0.1 m), which gets `best`'s score.
    struct Scripted {
        target: WorldPoint,
        alpha: f64,
        best: Option<(WorldPoint, f64)>,
    }

    impl Scripted {
        /// This target, this α for every marker.
        fn uniform(target: WorldPoint, alpha: f64) -> Self {
            Self { target, alpha, best: None }
        }
    }

    impl Reasoner for Scripted {
        fn name(&self) -> String {
            "scripted".into()
        }
        fn select_region(&mut self, q: &Query) -> Result<Reply<RegionAnswer>, ReasonerError> {
            Ok(Reply::plain(RegionAnswer { center: q.context.now.pose.position }))
        }
        fn predict_target(&mut self, _: &Query) -> Result<Reply<TargetAnswer>, ReasonerError> {
            Ok(Reply::plain(TargetAnswer { target: self.target }))
        }
        fn score_markers(&mut self, q: &Query) -> Result<Reply<MarkerScores>, ReasonerError> {
            let score = |m: &crate::key_area::KeyArea| match self.best {
                Some((at, a)) if m.centroid.distance(at) < 0.1 => a,
                _ => self.alpha,
            };
            Ok(Reply::plain(MarkerScores { scores: q.context.markers.iter().map(|m| (m.id, score(m))).collect() }))
        }
    }

    /// The paper's decision (none of this implementation's additions), DMS off.
    fn paper() -> TopVNavConfig {
        let fusion = PtdConfig { max_sigma: 0.0, ..PtdConfig::default() };
        let key_areas = KeyAreaConfig { lone_frontiers: false, ..KeyAreaConfig::default() };
        TopVNavConfig { dms: false, commitment: 0.0, explore_below: 0.0, fusion, key_areas, ..TopVNavConfig::default() }
    }

    /// The decision context at step 50 of a toilet search in `map`, the agent at `at`
    /// facing east, no objects.
    fn context<'a>(
        map: &'a TopViewMap,
        frontiers: &'a [Frontier],
        planner: &'a Planner,
        at: WorldPoint,
        history: &'a [WorldPoint],
        current: Option<WorldPoint>,
    ) -> DecisionContext<'a> {
        let now = Snapshot { step: 50, pose: Pose::new(at, 0.0), map, objects: &[], frontiers, history };
        DecisionContext { now, goal: Category::Toilet, planner, current }
    }

    /// A one-cell frontier at the centre of the cell holding `p`.
    fn frontier_at(map: &TopViewMap, p: WorldPoint) -> Frontier {
        let g = map.geometry;
        let c = g.cell_of(p).expect("on the map");
        Frontier { cells: vec![c], midpoint: c, midpoint_world: g.center(c) }
    }

    /// One decision in the free 6 m × 4 m room with the agent at (1, 1), every marker
    /// scored 0.
    fn decide(
        config: TopVNavConfig,
        target: WorldPoint,
        frontier: WorldPoint,
        history: &[WorldPoint],
        current: Option<WorldPoint>,
    ) -> (Option<WorldPoint>, DecisionLog) {
        decide_scored(config, target, 0.0, frontier, history, current)
    }

    /// [`decide`] with every marker scored `alpha`.
    fn decide_scored(
        config: TopVNavConfig,
        target: WorldPoint,
        alpha: f64,
        frontier: WorldPoint,
        history: &[WorldPoint],
        current: Option<WorldPoint>,
    ) -> (Option<WorldPoint>, DecisionLog) {
        let map = walled_area(|_| false);
        let frontiers = [frontier_at(&map, frontier)];
        let planner = Planner::default();
        let ctx = context(&map, &frontiers, &planner, WorldPoint::new(1.0, 1.0), history, current);
        let mut t = TopVNav::new(config, Box::new(Scripted::uniform(target, alpha)));
        let goal = t.select(&ctx).map(|d| d.goal);
        (goal, t.last_decision().cloned().expect("a decision log"))
    }

    /// What a reasoner was asked: the question, the image's size and its px/m.
    type Asked = std::sync::Arc<std::sync::Mutex<Vec<(&'static str, u32, u32, f64)>>>;

    /// Answers as [`Scripted`] and notes every question.
    struct Recording(Scripted, Asked);

    impl Recording {
        fn note(&self, what: &'static str, q: &Query) {
            self.1.lock().unwrap().push((what, q.image.width, q.image.height, q.layout.scale));
        }
    }

    impl Reasoner for Recording {
        fn name(&self) -> String {
            "recording".into()
        }
        fn select_region(&mut self, q: &Query) -> Result<Reply<RegionAnswer>, ReasonerError> {
            self.note("region", q);
            self.0.select_region(q)
        }
        fn predict_target(&mut self, q: &Query) -> Result<Reply<TargetAnswer>, ReasonerError> {
            self.note("target", q);
            self.0.predict_target(q)
        }
        fn score_markers(&mut self, q: &Query) -> Result<Reply<MarkerScores>, ReasonerError> {
            self.note("scores", q);
            self.0.score_markers(q)
        }
        fn target_and_scores(
            &mut self,
            q: &Query,
        ) -> Result<(Reply<TargetAnswer>, Reply<MarkerScores>), ReasonerError> {
            self.note("target_and_scores", q);
            Ok((self.0.predict_target(q)?, self.0.score_markers(q)?))
        }
    }

    #[test]
    fn the_papers_setup_asks_three_questions_on_the_whole_map_at_20_px_per_metre() {
        // The default 1000-cell map at 20 cells/m (50 m across), a free 6 m x 4 m room
        // explored, two frontier cells 0.5 m apart (one key area).
        let mut map = TopViewMap::new(crate::map::MapConfig::default(), WorldPoint::new(3.0, 2.0));
        let g = map.geometry;
        for y in 0..80 {
            for x in 0..120 {
                let c = g.cell_of(WorldPoint::new(x as f64 * 0.05 + 0.025, y as f64 * 0.05 + 0.025)).unwrap();
                map.mark(c, crate::map::cell_flags::EXPLORED | crate::map::cell_flags::FREE);
            }
        }
        let frontiers = [frontier_at(&map, WorldPoint::new(5.5, 3.5)), frontier_at(&map, WorldPoint::new(5.5, 3.0))];
        let planner = Planner::default();
        let at = WorldPoint::new(1.0, 1.0);
        let walked = [at];
        let ctx = context(&map, &frontiers, &planner, at, &walked, None);
        let ask = |config: TopVNavConfig| {
            let asked = Asked::default();
            let r = Recording(Scripted::uniform(WorldPoint::new(5.0, 1.0), 0.5), asked.clone());
            let mut t = TopVNav::new(config, Box::new(r));
            assert!(t.select(&ctx).is_some());
            let v = asked.lock().unwrap().clone();
            (v, t.last_decision().unwrap().full.1.view)
        };
        let avpg = AvpgOptions { view: avpg::ViewExtent::Full, ..AvpgOptions::default() };
        let (asked, view) = ask(TopVNavConfig { avpg, dms: true, fused_query: false, ..paper() });
        let questions: Vec<_> = asked.iter().map(|a| a.0).collect();
        assert_eq!(questions, ["region", "target", "scores"]);
        for (what, w, h, scale) in asked {
            assert_eq!((w, h), (1000, 1000), "{what}");
            assert!((scale - 20.0).abs() < 1e-9, "{what}: {scale} px/m");
        }
        assert_eq!((view.min, view.max), (g.origin, g.origin + WorldPoint::new(50.0, 50.0)));
        // The explored view spends the same pixels on the room and its margin: 9 m across
        // (6 m + 2 x 1.5 m), 111 px/m; the fused question is one call.
        let (asked, _) = ask(TopVNavConfig { dms: true, ..paper() });
        assert_eq!(asked.iter().map(|a| a.0).collect::<Vec<_>>(), ["region", "target_and_scores"]);
        assert!((asked[0].3 - 1000.0 / 9.0).abs() < 1e-3, "{}", asked[0].3);
    }

    #[test]
    fn a_periodic_redecision_keeps_the_current_location_while_it_is_worth_the_share() {
        // The lone frontier is the only (fallback) marker, scored 0; the target's bump
        // peaks 0.5 at (5.01, 2.01) with σ = |target − marker| / √(2 ln 10): the marker sits
        // at the cell centre (1.025, 3.525), 4.2633 m away, so σ = 1.9867 m. The location
        // being followed, the cell centre (3.025, 2.025), is 1.9851 m from the target: its
        // value is exp(−1.9851² / 2σ²) = 0.6070 of the best cell's (at (5.025, 2.025),
        // 0.99994 of the peak).
        let target = WorldPoint::new(5.01, 2.01);
        let frontier = WorldPoint::new(1.0, 3.5);
        let g = walled_area(|_| false).geometry;
        let current = g.center(g.cell_of(WorldPoint::new(3.0, 2.0)).unwrap());
        let h = [WorldPoint::new(1.0, 1.0)];
        let with = |commitment| TopVNavConfig { commitment, ..paper() };
        let (kept, log) = decide(with(0.55), target, frontier, &h, Some(current));
        assert_eq!(kept, Some(current));
        assert!(log.kept);
        let vm = log.value_map.expect("Gaussian fusion");
        let best = vm.values[vm.best.unwrap()].2;
        let here = vm.values.iter().find(|v| v.1 == current).unwrap().2;
        assert!((here / best - 0.6070).abs() < 1e-4, "{}", here / best);
        // Asking for more than 0.607 of the best, or no commitment, or no location being
        // followed: the new argmax, the target's cell.
        let argmax = g.center(g.cell_of(target).unwrap());
        for (c, cur) in [(0.65, Some(current)), (0.0, Some(current)), (0.55, None)] {
            let (goal, log) = decide(with(c), target, frontier, &h, cur);
            assert_eq!(goal, Some(argmax), "commitment {c}, current {cur:?}");
            assert!(!log.kept);
        }
    }

    #[test]
    fn with_a_path_scale_the_nearer_of_two_good_places_wins() {
        // The agent at (5, 1); markers (lone frontiers) at (1, 3.5), scored 1.0, 4.7 m away,
        // and at (5.5, 3.5), scored 0.8, 2.55 m away; bumps bounded to σ = 1 m, so neither
        // reaches the other.
        let map = walled_area(|_| false);
        let (far, near) = (WorldPoint::new(1.0, 3.5), WorldPoint::new(5.5, 3.5));
        let frontiers = [frontier_at(&map, far), frontier_at(&map, near)];
        let (far, near) = (frontiers[0].midpoint_world, frontiers[1].midpoint_world);
        let planner = Planner::default();
        let at = WorldPoint::new(5.0, 1.0);
        let walked = [at];
        let ctx = context(&map, &frontiers, &planner, at, &walked, None);
        let fusion = PtdConfig { beta: 0.0, max_sigma: 1.0, ..PtdConfig::default() };
        let decide = |path_scale| {
            let mut t = TopVNav::new(
                TopVNavConfig { path_scale, fusion, ..paper() },
                Box::new(Scripted { target: far, alpha: 0.8, best: Some((far, 1.0)) }),
            );
            t.select(&ctx).expect("a decision").goal
        };
        // The paper's argmax: the better score, however far.
        assert!(decide(0.0).distance(far) < 0.05, "{:?}", decide(0.0));
        // Weighed by exp(−c / 5): 0.8 · e^(−2.55/5) ≈ 0.48 beats 1.0 · e^(−4.7/5) ≈ 0.39.
        // The weighed bump peaks where its fall, r²/2, matches the gain, r/5: 0.2 m from the
        // marker towards the agent.
        let g = decide(5.0);
        assert!((g.distance(near) - 0.2).abs() < 0.1, "{g:?}");
        assert!(g.distance(at) < near.distance(at), "{g:?}");
    }

    #[test]
    fn when_every_reachable_place_was_visited_the_decision_goes_to_the_nearest_frontier() {
        let target = WorldPoint::new(1.01, 3.01);
        let frontier = WorldPoint::new(5.5, 3.5);
        let g = walled_area(|_| false).geometry;
        // A fresh room: the value map's argmax, the target's cell.
        let (goal, log) = decide(paper(), target, frontier, &[WorldPoint::new(1.0, 1.0)], None);
        assert_eq!(goal, Some(g.center(g.cell_of(target).unwrap())));
        assert!(log.fallback.is_none());
        // Walked all over (every cell within 0.354 m of a path point, visited_radius 0.75):
        // no fresh cell is left, and the nearest frontier is the way on.
        let walked: Vec<WorldPoint> = (0..12)
            .flat_map(|i| (0..8).map(move |j| WorldPoint::new(0.25 + 0.5 * f64::from(i), 0.25 + 0.5 * f64::from(j))))
            .collect();
        let (goal, log) = decide(paper(), target, frontier, &walked, None);
        assert_eq!(goal, Some(g.center(g.cell_of(frontier).unwrap())));
        assert!(log.fallback.as_deref().is_some_and(|f| f.contains("visited")), "{:?}", log.fallback);
        assert!(log.value_map.is_none());
    }

    #[test]
    fn when_no_marker_looks_promising_the_decision_goes_to_the_nearest_frontier() {
        let target = WorldPoint::new(1.01, 3.01);
        let frontier = WorldPoint::new(5.5, 3.5);
        let g = walled_area(|_| false).geometry;
        let h = [WorldPoint::new(1.0, 1.0)];
        let below = |explore_below| TopVNavConfig { explore_below, ..paper() };
        let at_frontier = Some(g.center(g.cell_of(frontier).unwrap()));
        let at_target = g.center(g.cell_of(target).unwrap());
        // Every marker scored 0.2: under 0.25 nobody's area stands out, so nearest frontier.
        let (goal, log) = decide_scored(below(0.25), target, 0.2, frontier, &h, None);
        assert_eq!(goal, at_frontier);
        assert!(log.fallback.as_deref().is_some_and(|f| f.contains("explore_below")), "{:?}", log.fallback);
        // Scored 0.3, or the switch off: the fused map decides.
        for (cfg, alpha) in [(below(0.25), 0.3), (below(0.0), 0.2)] {
            let (goal, log) = decide_scored(cfg, target, alpha, frontier, &h, None);
            assert!(log.fallback.is_none());
            // α = 0.3 at the frontier's marker pulls the argmax a little its way, but the
            // target's bump (0.5) wins near the target.
            assert!(goal.unwrap().distance(at_target) < 0.5, "{goal:?} α {alpha}");
        }
    }
}
