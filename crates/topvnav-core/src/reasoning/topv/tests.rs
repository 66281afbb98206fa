use super::*;
use crate::category::Category;
use crate::geometry::Pose;
use crate::perception::frontier::Frontier;
use crate::perception::map::{walled_area, TopViewMap};
use crate::perception::Snapshot;
use crate::planning::Planner;
use crate::reasoning::reasoner::{MarkerScores, ReasonerError, RegionAnswer, Reply, TargetAnswer};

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
        let score = |m: &crate::prompting::key_area::KeyArea| match self.best {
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
    fn target_and_scores(&mut self, q: &Query) -> Result<(Reply<TargetAnswer>, Reply<MarkerScores>), ReasonerError> {
        self.note("target_and_scores", q);
        Ok((self.0.predict_target(q)?, self.0.score_markers(q)?))
    }
}

#[test]
fn the_papers_setup_asks_three_questions_on_the_whole_map_at_20_px_per_metre() {
    // The default 1000-cell map at 20 cells/m (50 m across), a free 6 m x 4 m room
    // explored, two frontier cells 0.5 m apart (one key area).
    let mut map = TopViewMap::new(crate::perception::map::MapConfig::default(), WorldPoint::new(3.0, 2.0));
    let g = map.geometry;
    for y in 0..80 {
        for x in 0..120 {
            let c = g.cell_of(WorldPoint::new(x as f64 * 0.05 + 0.025, y as f64 * 0.05 + 0.025)).unwrap();
            map.mark(c, crate::perception::map::cell_flags::EXPLORED | crate::perception::map::cell_flags::FREE);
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
