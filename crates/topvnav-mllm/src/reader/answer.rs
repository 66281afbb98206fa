//! The reader's answers: the built-in commonsense of [`crate::prior::rooms_of`] applied to
//! what was read off the picture, in pixels, with distances in metres through the scale
//! the grid (or the prompt) gives.
//!
//! The rules are the prior reasoner's ([`PriorReasoner::likelihood_of`],
//! [`PriorReasoner::alpha`] and its default settings), with read things in place of the
//! layout record: a marker's key area is where its leader line ends; its evidence is the
//! labels read around it, as far as a path around the drawn walls and furniture leads; it is
//! open when frontier pixels lie within 1.5 m of it, and an open part the path already passed
//! within the tried radius counts the tried weight. A target is never placed on a drawn
//! obstacle.

use super::picture::Picture;
use crate::prior::PriorReasoner;
use topvnav_core::Category;

/// The scale assumed when neither grid nor prompt gives one, pixels per metre: an image
/// spanning 20 m, a typical explored area (the reader cannot know better without a grid).
pub const GUESSED_SPAN_M: f64 = 20.0;

/// Frontier pixels this close to a key area make it open, metres.
const OPEN_RADIUS: f64 = 1.5;

/// What the picture means for the goal.
pub struct Judgement<'a> {
    /// What was read.
    pub picture: &'a Picture,
    /// The goal.
    pub goal: Category,
    /// Pixels per metre.
    pub scale: f64,
    /// The commonsense and its settings (the `prior` reasoner's defaults).
    pub prior: PriorReasoner,
}

fn dist(a: (f64, f64), b: (f64, f64)) -> f64 {
    (a.0 - b.0).hypot(a.1 - b.1)
}

impl Judgement<'_> {
    /// The probability mass of the goal's rooms in the labels read around pixel `p`: the
    /// labels a path around the drawn walls leads to within the evidence radius, at that
    /// path's length (straight lines where the picture draws no obstacles).
    pub fn likelihood_near(&self, p: (f64, f64)) -> f64 {
        let labels = &self.picture.labels;
        let walls = &self.picture.walls;
        if walls.is_empty() || labels.is_empty() {
            return self
                .prior
                .likelihood_of(self.goal, labels.iter().map(|l| (l.category, dist(l.center(), p) / self.scale)));
        }
        let reach = walls.reach(p, self.prior.config.evidence_radius * self.scale);
        self.prior.likelihood_of(
            self.goal,
            labels
                .iter()
                .filter_map(|l| Some((l.category, reach.to(l.center())?.max(dist(l.center(), p)) / self.scale))),
        )
    }

    /// What a frontier pixel still promises: 1, or a quarter where the path passed close.
    fn openness(&self, f: (f64, f64)) -> f64 {
        let c = &self.prior.config;
        let tried = self.picture.path.iter().any(|p| dist(*p, f) / self.scale <= c.tried_radius);
        if tried {
            c.tried_weight
        } else {
            1.0
        }
    }

    /// The frontier cells near a key area at pixel `a`, with their openness.
    fn open_near(&self, a: (f64, f64)) -> Vec<((f64, f64), f64)> {
        self.picture
            .frontier
            .iter()
            .filter(|f| dist(**f, a) / self.scale <= OPEN_RADIUS)
            .map(|f| (*f, self.openness(*f)))
            .collect()
    }

    /// α of a key area at pixel `a`: the goal rooms' likelihood around it, raised where it
    /// is still open.
    pub fn score(&self, a: (f64, f64)) -> f64 {
        let open = self.open_near(a);
        let share = if open.is_empty() { 0.0 } else { open.iter().map(|o| o.1).sum::<f64>() / open.len() as f64 };
        PriorReasoner::alpha(self.likelihood_near(a), share).clamp(0.0, 1.0)
    }

    /// α of every marker read, in the picture's marker order (one path search around the
    /// walls each; [`Self::target`] takes these so that a question asking for both pays once).
    pub fn scores(&self) -> Vec<f64> {
        self.picture.markers.iter().map(|m| self.score(m.anchor)).collect()
    }

    /// Where the goal probably is, pixels, never on a drawn obstacle (moved to the nearest
    /// open cell), given [`Self::scores`]: see [`Self::unchecked_target`].
    pub fn target(&self, scores: &[f64]) -> (f64, f64) {
        self.picture.walls.nearest_open(self.unchecked_target(scores))
    }

    /// Beyond the most open frontier of the best key area (away from the path), or that area
    /// itself; without markers, the frontier nearest the robot; with nothing at all, the robot
    /// (or the image's centre).
    fn unchecked_target(&self, scores: &[f64]) -> (f64, f64) {
        let p = self.picture;
        let centre = (f64::from(p.width) / 2.0, f64::from(p.height) / 2.0);
        let agent = p.agent.unwrap_or(centre);
        let best = scores.iter().copied().zip(&p.markers).max_by(|a, b| a.0.total_cmp(&b.0));
        let Some((_, m)) = best else {
            return p
                .frontier
                .iter()
                .copied()
                .min_by(|a, b| dist(*a, agent).total_cmp(&dist(*b, agent)))
                .unwrap_or(agent);
        };
        let open = self.open_near(m.anchor);
        let Some((f, _)) =
            open.iter().max_by(|a, b| a.1.total_cmp(&b.1).then(dist(b.0, m.anchor).total_cmp(&dist(a.0, m.anchor))))
        else {
            return m.anchor;
        };
        let walked = if p.path.is_empty() {
            agent
        } else {
            let n = p.path.len() as f64;
            (p.path.iter().map(|q| q.0).sum::<f64>() / n, p.path.iter().map(|q| q.1).sum::<f64>() / n)
        };
        let (dx, dy) = (f.0 - walked.0, f.1 - walked.1);
        let n = dx.hypot(dy);
        if n > 1e-6 {
            let k = self.prior.config.beyond * self.scale / n;
            ((f.0 + dx * k).clamp(0.0, f64::from(p.width)), (f.1 + dy * k).clamp(0.0, f64::from(p.height)))
        } else {
            *f
        }
    }

    /// The region that most needs a closer look, pixels: the text-box patch with the most
    /// other patches within 120 px, larger patches (boxes merged by overlap) first; the
    /// robot when no box is drawn.
    pub fn region(&self) -> (f64, f64) {
        let p = self.picture;
        let centre = |r: &[f64; 4]| ((r[0] + r[2]) / 2.0, (r[1] + r[3]) / 2.0);
        let crowd = |i: usize| {
            let c = centre(&p.blobs[i].rect);
            let near = self.prior.config.crowd_px;
            p.blobs.iter().enumerate().filter(|(j, b)| *j != i && dist(centre(&b.rect), c) <= near).count()
        };
        (0..p.blobs.len())
            .max_by(|&a, &b| crowd(a).cmp(&crowd(b)).then(p.blobs[a].pixels.cmp(&p.blobs[b].pixels)).then(b.cmp(&a)))
            .map(|i| centre(&p.blobs[i].rect))
            .or(p.agent)
            .unwrap_or((f64::from(p.width) / 2.0, f64::from(p.height) / 2.0))
    }
}
