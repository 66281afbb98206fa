//! The built-in commonsense reasoner (`--reasoner prior`): answers TopV-Nav's three
//! questions from the layout record and the step's context (not from pixels) with an
//! object–room co-occurrence table.
//!
//! It is a strong offline stand-in for an MLLM, not an MLLM: it knows that toilets are in
//! bathrooms and that sinks suggest bathrooms or kitchens, infers which rooms the objects
//! near each marker suggest, scores markers by how likely the goal is there (more when the
//! area still has frontiers to explore, less for a frontier the drawn path already passed
//! close to without clearing it, and optionally less for a short one, `full_frontier`),
//! predicts the target just beyond the frontier of the most promising area (at its centre
//! when the camera has seen all of it), and picks the DMS region where text boxes crowd
//! most. Scores can be made to fall off with the marker's distance from the agent
//! (`distance_scale`, off).
//! Deterministic: the same query always gets the same answer.

use topvnav_core::prompting::avpg::iou;
use topvnav_core::reasoning::reasoner::{
    MarkerScores, Query, Reasoner, ReasonerError, RegionAnswer, Reply, TargetAnswer,
};
use topvnav_core::{Category, WorldPoint};

/// The room kinds of the commonsense table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Room {
    /// Toilet, bath, shower.
    Bathroom,
    /// Bed.
    Bedroom,
    /// Sofa, tv, fireplace.
    Living,
    /// Stove, fridge, counter.
    Kitchen,
    /// Table and chairs.
    Dining,
    /// Desk.
    Office,
    /// Washing machine.
    Laundry,
    /// Gym equipment.
    Gym,
    /// Corridors.
    Hallway,
}

const ROOMS: usize = 9;

/// How strongly each category suggests each room (rows roughly sum to 1).
///
/// Written by hand from everyday commonsense (what a person, or a language model, would say
/// about where things are in a home), not from any dataset, and independently of the built-in
/// simulator's furnishing statistics (`crates/topvnav-sim/data/furnishing.toml`), which this
/// crate cannot read. Real homes are messier than this table: the houses also have desks,
/// tvs and stools in bedrooms and dining tables in living rooms; a test
/// (`crates/topvnav-sim/tests/furnishing.rs`) keeps the two apart.
pub fn rooms_of(c: Category) -> &'static [(Room, f64)] {
    use Category as C;
    use Room::*;
    match c {
        C::Toilet | C::Bathtub | C::Shower => &[(Bathroom, 1.0)],
        C::Sink => &[(Bathroom, 0.6), (Kitchen, 0.35), (Laundry, 0.05)],
        C::Towel => &[(Bathroom, 0.7), (Laundry, 0.2), (Gym, 0.1)],
        C::Bed | C::Nightstand | C::Wardrobe => &[(Bedroom, 1.0)],
        C::ChestOfDrawers => &[(Bedroom, 0.9), (Hallway, 0.1)],
        C::Clothes => &[(Bedroom, 0.5), (Laundry, 0.3), (Hallway, 0.2)],
        C::Sofa => &[(Living, 0.9), (Bedroom, 0.1)],
        C::CoffeeTable | C::Fireplace => &[(Living, 1.0)],
        C::Cushion => &[(Living, 0.7), (Bedroom, 0.3)],
        C::TvMonitor => &[(Living, 0.6), (Office, 0.2), (Bedroom, 0.1), (Gym, 0.1)],
        C::Seating => &[(Living, 0.6), (Hallway, 0.2), (Gym, 0.2)],
        C::Counter | C::Stove | C::Refrigerator | C::Dishwasher => &[(Kitchen, 1.0)],
        C::Stool => &[(Kitchen, 0.7), (Gym, 0.2), (Dining, 0.1)],
        C::Table => &[(Dining, 0.7), (Kitchen, 0.3)],
        C::Chair => &[(Dining, 0.6), (Office, 0.2), (Kitchen, 0.1), (Bedroom, 0.1)],
        C::Desk => &[(Office, 1.0)],
        C::Bookshelf => &[(Office, 0.7), (Living, 0.3)],
        C::WashingMachine => &[(Laundry, 1.0)],
        C::GymEquipment => &[(Gym, 1.0)],
        C::Picture => &[(Living, 0.4), (Bedroom, 0.3), (Dining, 0.2), (Hallway, 0.1)],
        C::Plant => &[(Living, 0.5), (Dining, 0.2), (Office, 0.15), (Hallway, 0.15)],
        C::Lamp => &[(Living, 0.5), (Bedroom, 0.4), (Dining, 0.1)],
        C::Cabinet => &[(Kitchen, 0.3), (Bathroom, 0.2), (Living, 0.2), (Office, 0.15), (Laundry, 0.15)],
    }
}

/// The likelihood every place gets when the prior knows no commonsense
/// ([`PriorConfig::uniform`]).
pub const UNIFORM_LIKELIHOOD: f64 = 0.5;

/// The default distance discount of marker scores: none. A discount helped on part of the
/// earlier `val` and hurt overall (docs/experiments.md), so the scores stay distance-blind.
pub const DEFAULT_DISTANCE_SCALE: f64 = 0.0;

/// The default radius within which the drawn path makes a frontier "tried", metres
/// (chosen on the earlier `val`, docs/experiments.md; effect: docs/deviations.md).
pub const DEFAULT_TRIED_RADIUS: f64 = 1.0;

/// What a tried frontier still counts by default.
pub const DEFAULT_TRIED_WEIGHT: f64 = 0.25;

/// The default length from which a frontier counts fully: none (every frontier does).
pub const DEFAULT_FULL_FRONTIER: f64 = 0.0;

/// Settings of the prior reasoner: `[reasoner.prior]` of a topvnav configuration,
/// deserialised as it is (docs/config.md). It also answers for a model that failed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PriorConfig {
    /// Objects within this distance of a marker are its evidence, metres.
    pub evidence_radius: f64,
    /// Width of the distance weighting, metres.
    pub evidence_sigma: f64,
    /// Evidence mass that stands for "no idea" (keeps one far object from deciding).
    pub uncertainty: f64,
    /// How far beyond a frontier the target is predicted, metres.
    pub beyond: f64,
    /// Text boxes whose centres are this close count as crowding, pixels.
    pub crowd_px: f64,
    /// Distance discount of the marker scores, metres: α is multiplied by
    /// exp(−d / `distance_scale`) for a marker d metres from the agent (0: no discount).
    pub distance_scale: f64,
    /// A frontier whose midpoint the drawn path already passes this close to, metres, and
    /// that is still a frontier is a pocket the camera cannot see into.
    pub tried_radius: f64,
    /// What such a tried frontier still counts, in [0, 1].
    pub tried_weight: f64,
    /// A frontier this long counts fully, metres; a shorter one (a gap beside furniture
    /// rather than a doorway) counts in proportion (0: every frontier counts fully).
    pub full_frontier: f64,
    /// Forget the object–room table: every place is as likely as every other to hold the
    /// goal, and markers differ only by their frontiers. The ablation that measures what the
    /// commonsense knowledge is worth.
    pub uniform: bool,
}

impl Default for PriorConfig {
    fn default() -> Self {
        Self {
            evidence_radius: 3.0,
            evidence_sigma: 1.5,
            uncertainty: 0.3,
            beyond: 1.0,
            crowd_px: 120.0,
            distance_scale: DEFAULT_DISTANCE_SCALE,
            tried_radius: DEFAULT_TRIED_RADIUS,
            tried_weight: DEFAULT_TRIED_WEIGHT,
            full_frontier: DEFAULT_FULL_FRONTIER,
            uniform: false,
        }
    }
}

/// The commonsense reasoner.
#[derive(Debug, Clone, Copy, Default)]
pub struct PriorReasoner {
    /// Its settings.
    pub config: PriorConfig,
}

impl PriorReasoner {
    /// The probability mass of the goal's rooms in the evidence around `p`, in [0, 1].
    pub fn likelihood_near(&self, q: &Query, p: WorldPoint) -> f64 {
        self.likelihood_of(q.goal, q.context.now.objects.iter().map(|o| (o.category, o.centroid.distance(p))))
    }

    /// The probability mass of `goal`'s rooms in the evidence of objects `(category,
    /// distance in metres)` around a place, in [0, 1]: each object within `evidence_radius`
    /// (the goal's own instances aside) votes for its rooms with a Gaussian weight of its
    /// distance, and `uncertainty` stands for "no idea".
    pub fn likelihood_of(&self, goal: Category, objects: impl IntoIterator<Item = (Category, f64)>) -> f64 {
        if self.config.uniform {
            return UNIFORM_LIKELIHOOD;
        }
        let mut evidence = [0.0f64; ROOMS];
        for (category, d) in objects {
            if d > self.config.evidence_radius || category == goal {
                continue;
            }
            let w = (-(d * d) / (2.0 * self.config.evidence_sigma.powi(2))).exp();
            for (room, share) in rooms_of(category) {
                evidence[*room as usize] += w * share;
            }
        }
        let total: f64 = evidence.iter().sum();
        let hit: f64 = rooms_of(goal).iter().map(|(r, share)| evidence[*r as usize] * share).sum();
        hit / (total + self.config.uncertainty)
    }

    /// α of a key area from the goal rooms' `likelihood` around it and the share of it still
    /// open to exploration (`open`, in [0, 1]), before any distance discount.
    pub fn alpha(likelihood: f64, open: f64) -> f64 {
        likelihood * (0.5 + 0.5 * open) + 0.2 * open
    }

    /// What frontier `i` still promises, in [0, 1]: 1, or `tried_weight` when the path
    /// already went within `tried_radius` of it and it is still a frontier (a pocket
    /// behind furniture the camera cannot see into).
    pub fn openness(&self, q: &Query, i: usize) -> f64 {
        let f = &q.context.now.frontiers[i];
        let r = self.config.tried_radius;
        let tried = r > 0.0 && q.context.now.history.iter().any(|h| h.distance(f.midpoint_world) <= r);
        let size = match self.config.full_frontier {
            full if full > 0.0 => (f.cells.len() as f64 * q.layout.map.cell_size() / full).min(1.0),
            _ => 1.0,
        };
        size * if tried { self.config.tried_weight } else { 1.0 }
    }

    /// α for every marker: likelihood of the goal's rooms around it, raised when the area
    /// still has frontiers (the goal may be just out of sight there; a tried frontier counts
    /// `tried_weight`), optionally discounted with the marker's distance from the agent
    /// (`distance_scale`).
    pub fn scores(&self, q: &Query) -> Vec<(u32, f64)> {
        q.context
            .markers
            .iter()
            .map(|m| {
                let frontier_share =
                    m.members.iter().filter_map(|k| k.frontier()).map(|i| self.openness(q, i)).sum::<f64>()
                        / m.members.len().max(1) as f64;
                let mut alpha = Self::alpha(self.likelihood_near(q, m.centroid), frontier_share);
                if self.config.distance_scale > 0.0 {
                    alpha *= (-m.centroid.distance(q.context.now.pose.position) / self.config.distance_scale).exp();
                }
                (m.id, alpha.clamp(0.0, 1.0))
            })
            .collect()
    }
}

impl Reasoner for PriorReasoner {
    fn name(&self) -> String {
        "prior".into()
    }

    fn select_region(&mut self, q: &Query) -> Result<Reply<RegionAnswer>, ReasonerError> {
        let boxes = &q.layout.text_boxes;
        let crowd = |i: usize| {
            let (cx, cy) = boxes[i].center();
            let near = boxes
                .iter()
                .enumerate()
                .filter(|(j, b)| {
                    *j != i && {
                        let (x, y) = b.center();
                        (x - cx).hypot(y - cy) <= self.config.crowd_px
                    }
                })
                .count();
            let overlap: f64 =
                boxes.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, b)| iou(&boxes[i].rect, &b.rect)).sum();
            (near, overlap)
        };
        let best = (0..boxes.len()).max_by(|&a, &b| {
            let (na, oa) = crowd(a);
            let (nb, ob) = crowd(b);
            na.cmp(&nb).then(oa.total_cmp(&ob)).then(b.cmp(&a))
        });
        let center = match best {
            Some(i) => boxes[i].world,
            None => q.context.now.pose.position,
        };
        Ok(Reply::plain(RegionAnswer { center }))
    }

    fn predict_target(&mut self, q: &Query) -> Result<Reply<TargetAnswer>, ReasonerError> {
        let scores = self.scores(q);
        // The most promising area, with or without a frontier: one the camera has seen all
        // of may still hide the goal from the detector (behind a shower, under a table), and
        // its centre is a closer second look.
        let pick = scores.iter().max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0))).map(|(id, _)| *id);
        let explored_centre = q.context.now.history.iter().fold(WorldPoint::default(), |s, p| s + *p)
            * (1.0 / q.context.now.history.len().max(1) as f64);
        let target = match pick.and_then(|id| q.context.markers.iter().find(|m| m.id == id)) {
            Some(m) => {
                // Beyond the area's frontier nearest its marker, away from where the agent has been.
                let f = m
                    .members
                    .iter()
                    .filter_map(|k| k.frontier())
                    .map(|i| (self.openness(q, i), q.context.now.frontiers[i].midpoint_world))
                    .min_by(|a, b| {
                        b.0.total_cmp(&a.0).then(a.1.distance(m.centroid).total_cmp(&b.1.distance(m.centroid)))
                    })
                    .map(|(_, w)| w);
                match f {
                    Some(f) => {
                        let d = f - explored_centre;
                        let n = d.norm();
                        if n > 1e-6 {
                            f + d * (self.config.beyond / n)
                        } else {
                            f
                        }
                    }
                    None => m.centroid,
                }
            }
            None => q
                .context
                .now
                .frontiers
                .first()
                .map(|f| f.midpoint_world)
                .ok_or(ReasonerError::NothingToAsk("no markers and no frontiers"))?,
        };
        Ok(Reply::plain(TargetAnswer { target }))
    }

    fn score_markers(&mut self, q: &Query) -> Result<Reply<MarkerScores>, ReasonerError> {
        if q.context.markers.is_empty() {
            return Err(ReasonerError::NothingToAsk("no markers"));
        }
        Ok(Reply::plain(MarkerScores { scores: self.scores(q) }))
    }
}
