//! TopV-Nav's decision (paper, Fig. 2): key-area markers, the AVPG map image, Dynamic Map
//! Scaling, Potential Target Driven fusion, and the moving location — a [`GoalSelector`]
//! for the agent loop, with every component switchable for the paper's ablations.

use crate::agent::{Decision, DecisionContext, GoalSelector, NearestFrontier};
use crate::avpg::{self, AvpgOptions, Layout};
use crate::dms::{self, Zoom};
use crate::geometry::WorldPoint;
use crate::key_area::{markers_of, KeyAreaConfig, KeyAreas};
use crate::observation::RgbImage;
use crate::ptd::{self, Fusion, PtdConfig};
use crate::reasoner::{MarkerScores, Query, Reasoner, ReasonerStats, RegionAnswer, Reply, StepContext, TargetAnswer};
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
    /// Candidates this close to a visited position are avoided while others exist, metres.
    pub visited_radius: f64,
    /// Only cells within this distance of a frontier midpoint are candidate moving
    /// locations (while any exist), metres. The default 0 lets every reachable explored cell
    /// compete, as the paper describes; 1.5 was tried (val first 100: SR 83% vs 85%,
    /// val-mini 93% vs 90%: inconclusive) and is left as an option.
    pub frontier_reach: f64,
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
        }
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
}

/// The TopV-Nav decision maker.
pub struct TopVNav {
    /// Its switches.
    pub config: TopVNavConfig,
    reasoner: Box<dyn Reasoner>,
    last: Option<DecisionLog>,
    fallbacks: u32,
    calls: u32,
}

impl TopVNav {
    /// TopV-Nav asking `reasoner`.
    pub fn new(config: TopVNavConfig, reasoner: Box<dyn Reasoner>) -> Self {
        Self { config, reasoner, last: None, fallbacks: 0, calls: 0 }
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
        s
    }

    fn last_log(&self) -> Option<&DecisionLog> {
        self.last.as_ref()
    }

    fn select(&mut self, ctx: &DecisionContext) -> Option<Decision> {
        let cfg = self.config;
        let markers = markers_of(ctx.frontiers, ctx.objects, &cfg.key_areas);
        if markers.areas.is_empty() && ctx.frontiers.is_empty() {
            return None;
        }
        let scene = avpg::Scene {
            map: ctx.map,
            objects: ctx.objects,
            frontiers: ctx.frontiers,
            markers: &markers.areas,
            agent: ctx.pose,
            history: ctx.history,
        };
        let full_view = avpg::default_view(&scene, &cfg.avpg);
        let full = avpg::render(&scene, full_view, &cfg.avpg);
        let context = StepContext {
            step: ctx.step,
            agent: ctx.pose,
            objects: ctx.objects,
            frontiers: ctx.frontiers,
            markers: &markers.areas,
            history: ctx.history,
        };
        let mut log = DecisionLog {
            step: ctx.step,
            full,
            zoom: None,
            markers: markers.clone(),
            region: None,
            target: None,
            scores: None,
            value_map: None,
            goal: None,
            fallback: None,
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
        {
            let (image, layout) = match &log.zoom {
                Some((_, img, l)) => (img, l),
                None => (&log.full.0, &log.full.1),
            };
            let q = Query { image, layout, goal: ctx.goal, context };
            if cfg.ptd && cfg.fused_query {
                self.calls += 1;
                if let Ok((t, s)) = self.reasoner.target_and_scores(&q) {
                    log.target = Some(t);
                    log.scores = Some(s);
                }
            } else {
                if cfg.ptd {
                    self.calls += 1;
                    log.target = self.reasoner.predict_target(&q).ok();
                }
                if !markers.areas.is_empty() {
                    self.calls += 1;
                    log.scores = self.reasoner.score_markers(&q).ok();
                }
            }
        }
        let alpha = |id: u32| {
            log.scores
                .as_ref()
                .and_then(|s| s.answer.scores.iter().find(|(i, _)| *i == id).map(|(_, a)| *a))
                .unwrap_or(0.0)
        };
        let scored: Vec<(WorldPoint, f64)> = markers.areas.iter().map(|m| (m.centroid, alpha(m.id))).collect();
        let p = ctx.pose.position;
        let candidates: Vec<_> = ctx
            .planner
            .reachable_free_cells(ctx.map, p)
            .into_iter()
            .filter(|(_, w)| w.distance(p) >= cfg.min_goal_distance)
            .collect();
        // Prefer places not yet visited, so that decisions push exploration forward.
        let fresh: Vec<_> = candidates
            .iter()
            .copied()
            .filter(|(_, w)| ctx.history.iter().all(|h| h.distance(*w) > cfg.visited_radius))
            .collect();
        let candidates = if fresh.is_empty() { candidates } else { fresh };
        let near_frontier: Vec<_> = if cfg.frontier_reach > 0.0 {
            candidates
                .iter()
                .copied()
                .filter(|(_, w)| ctx.frontiers.iter().any(|f| f.midpoint_world.distance(*w) <= cfg.frontier_reach))
                .collect()
        } else {
            Vec::new()
        };
        let candidates = if near_frontier.is_empty() { candidates } else { near_frontier };
        let target = log.target.as_ref().map(|t| t.answer.target);
        let goal = if cfg.ptd && cfg.fusion.fusion == Fusion::Gaussian && (target.is_some() || !scored.is_empty()) {
            let vm = ptd::ValueMap::new(ptd::bumps(&scored, target, &cfg.fusion), candidates);
            let g = vm.argmax();
            log.value_map = Some(vm);
            g
        } else {
            // Max (or PTD off): the best-scored marker, reached at its nearest reachable cell.
            ptd::best_marker(&scored)
                .and_then(|m| candidates.iter().min_by(|a, b| a.1.distance(m).total_cmp(&b.1.distance(m))).map(|c| c.1))
        };
        let decision = match goal {
            Some(g) => Some(Decision { goal: g, tolerance: cfg.goal_tolerance }),
            None => {
                self.fallbacks += 1;
                log.fallback = Some("no reachable moving location from the reasoner's answers".into());
                NearestFrontier.select(ctx)
            }
        };
        log.goal = decision.as_ref().map(|d| d.goal);
        self.last = Some(log);
        decision
    }
}
