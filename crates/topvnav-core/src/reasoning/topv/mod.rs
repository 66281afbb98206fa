//! TopV-Nav's decision (paper, Fig. 2): key-area markers, the AVPG map image, Dynamic Map
//! Scaling, Potential Target Driven fusion, and the moving location — a [`GoalSelector`]
//! for the agent loop, with every component switchable for the paper's ablations.

use crate::geometry::WorldPoint;
use crate::perception::frontier::FrontierDistance;
use crate::perception::map::Cell;
use crate::prompting::avpg::{self, AvpgOptions};
use crate::prompting::dms;
use crate::prompting::key_area::{markers_of, KeyAreaConfig};
use crate::reasoning::decision::{Decision, DecisionContext, DecisionLog, GoalSelector, NearestFrontier};
use crate::reasoning::ptd::{self, PtdConfig};
use crate::reasoning::reasoner::{Query, Reasoner, ReasonerStats, StepContext};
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
    fn ask(&mut self, ctx: &DecisionContext, markers: crate::prompting::key_area::KeyAreas) -> DecisionLog {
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
            let mut vm = ptd::ValueMap::new(ptd::bumps(scored, target, &cfg.fusion), candidates, cfg.fusion.mode);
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
mod tests;
