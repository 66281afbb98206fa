//! A simulated detector: the detections a real detector and a depth camera would give,
//! made from the rendered frame with real detectors' mistakes.
//!
//! The ground-truth detector ([`topvnav_core::perception::detection::GroundTruthDetector`]) hands the
//! agent every visible instance with its exact mask, which no robot has. This one starts
//! from the same semantic image and then, per instance and per frame:
//!
//! 1. **misses** it with probability `1 − p`, where
//!    `p = r_c · f_size(n) · f_range(d) · f_occ(φ) · f_angle(θ)`: `r_c` the category's base
//!    recall (`recall`, or `hard_recall` for thin and small things), `f_size = n / (n +
//!    half_pixels)` of its `n` visible pixels, `f_range` falling linearly from 1 at
//!    `near_range` to `far_factor` at `far_range` of its median depth `d`, `f_occ = (1 −
//!    o)^occlusion_power` of the share `o` of its outline that borders something nearer
//!    (the frame's edge counts half), and `f_angle` falling linearly from 1 at `grazing_deg` to
//!    `grazing_factor` at 90° of the angle `θ` between the line of sight and its surface;
//! 2. **confuses** it with a look-alike category ([`look_alikes`]): an instance is
//!    confusable with probability `confusion` (drawn once per episode, as a real
//!    detector keeps mistaking the same armchair for a sofa), and a confusable instance
//!    carries the wrong label in a share `confusion_persistence` of its detections;
//! 3. **scores** it: a detection's score is logistic around `score_true` (less
//!    `score_quality_slope · (1 − p / r_c)`, so small, far, occluded views score lower) for
//!    a right label and around `score_false` for a wrong one, with spread `score_spread`;
//!    detections below `min_score` are not reported, so a threshold trades recall for
//!    precision;
//! 4. **blurs its mask**: the mask is dilated or eroded by up to `mask_morph` pixels (its
//!    rows filled between their ends, so it bleeds onto what lies behind and beside it,
//!    and its depth has outliers at the edges) and the box is jittered by `box_jitter` of
//!    its side.
//!
//! and adds **hallucinations**: a Poisson number (mean `hallucinations`) of false boxes
//! per frame, `hallucination_side` pixels on a side, anywhere in the frame (walls, floor,
//! furniture of other classes), of a category drawn from those asked for.
//!
//! Every random draw is keyed on (`seed`, episode, frame number, instance), so the same
//! episode gives the same detections on every run, in any order, on any machine.
//! `docs/detector-model.md` gives the model, its defaults and where they come from.

use serde::{Deserialize, Serialize};
use topvnav_core::perception::detection::{bounding_box, Detection, Detector, DetectorError};
use topvnav_core::rng::fnv1a;
use topvnav_core::{Category, Observation, Rng};

/// The simulated detector's rates, `[detector.simulated]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimulatedDetectorConfig {
    /// Seed of every random draw (with the episode and the frame).
    pub seed: u64,
    /// Base recall of a large, near, unoccluded, frontal instance.
    pub recall: f64,
    /// Base recall of thin and small categories ([`is_hard`]: tv_monitor, plant, picture,
    /// lamp, towel, cushion, clothes, stool).
    pub hard_recall: f64,
    /// Visible pixels at which the size factor is ½ (`n / (n + half_pixels)`).
    pub half_pixels: f64,
    /// Instances with fewer visible pixels are never detected.
    pub min_pixels: usize,
    /// Median depth up to which range does not lower the recall, metres.
    pub near_range: f64,
    /// Median depth at which the range factor has fallen to `far_factor`, metres; farther
    /// instances are never detected.
    pub far_range: f64,
    /// The range factor at `far_range`.
    pub far_factor: f64,
    /// Exponent of the visible share of the outline (0: occlusion does not matter).
    pub occlusion_power: f64,
    /// How far from face-on (the angle between the line of sight and the surface's
    /// normal) a view may be before recall falls, degrees.
    pub grazing_deg: f64,
    /// The angle factor at 90° (seen edge-on).
    pub grazing_factor: f64,
    /// Share of instances with look-alikes that the detector confuses (drawn once per
    /// instance and episode).
    pub confusion: f64,
    /// Share of a confusable instance's detections that carry the look-alike's label.
    pub confusion_persistence: f64,
    /// False detections per frame (the mean of a Poisson count).
    pub hallucinations: f64,
    /// Smallest side of a false box, pixels.
    pub hallucination_min_side: f64,
    /// Largest side of a false box, pixels.
    pub hallucination_max_side: f64,
    /// Centre of the score of a right label (before the quality term).
    pub score_true: f64,
    /// How much a poor view (small, far, occluded) lowers a right label's score centre.
    pub score_quality_slope: f64,
    /// Centre of the score of a wrong label or a false box.
    pub score_false: f64,
    /// Scale of the logistic score noise (0: scores are their centres).
    pub score_spread: f64,
    /// Detections scoring below this are not reported.
    pub min_score: f64,
    /// Masks are dilated or eroded by up to this many pixels (0: exact masks).
    pub mask_morph: u32,
    /// Standard deviation of each box edge, as a share of the box's side.
    pub box_jitter: f64,
}

impl Default for SimulatedDetectorConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            recall: 0.9,
            hard_recall: 0.6,
            half_pixels: 300.0,
            min_pixels: 30,
            near_range: 2.0,
            far_range: 5.0,
            far_factor: 0.4,
            occlusion_power: 1.0,
            grazing_deg: 60.0,
            grazing_factor: 0.4,
            confusion: 0.1,
            confusion_persistence: 0.6,
            hallucinations: 0.2,
            hallucination_min_side: 20.0,
            hallucination_max_side: 160.0,
            score_true: 0.72,
            score_quality_slope: 0.2,
            score_false: 0.5,
            score_spread: 0.08,
            min_score: 0.3,
            mask_morph: 3,
            box_jitter: 0.05,
        }
    }
}

impl SimulatedDetectorConfig {
    /// A configuration that makes no mistakes: it equals the ground-truth detector with
    /// `min_pixels` and `max_depth` (every rate 1 or 0, exact masks, scores 1).
    pub fn perfect(min_pixels: usize, max_depth: f64) -> Self {
        Self {
            recall: 1.0,
            hard_recall: 1.0,
            half_pixels: 0.0,
            min_pixels,
            near_range: max_depth,
            far_range: max_depth,
            far_factor: 1.0,
            occlusion_power: 0.0,
            grazing_factor: 1.0,
            confusion: 0.0,
            hallucinations: 0.0,
            score_true: 1.0,
            score_quality_slope: 0.0,
            score_spread: 0.0,
            min_score: 0.0,
            mask_morph: 0,
            box_jitter: 0.0,
            ..Self::default()
        }
    }
}

/// Thin and small categories, detected less reliably (`hard_recall`).
pub fn is_hard(c: Category) -> bool {
    use Category::*;
    matches!(c, TvMonitor | Plant | Picture | Lamp | Towel | Cushion | Clothes | Stool)
}

/// The categories a detector mistakes `c` for: look-alike shapes and contexts.
pub fn look_alikes(c: Category) -> &'static [Category] {
    use Category::*;
    match c {
        Chair => &[Sofa, Stool, Seating],
        Sofa => &[Chair, Bed, Seating],
        Stool => &[Chair, Table],
        Seating => &[Chair, Sofa],
        Bed => &[Sofa],
        TvMonitor => &[Picture, Cabinet],
        Picture => &[TvMonitor],
        Toilet => &[Sink, Bathtub],
        Sink => &[Toilet, Counter],
        Bathtub => &[Toilet, Shower],
        Shower => &[Bathtub],
        Plant => &[Lamp],
        Lamp => &[Plant],
        Cabinet => &[ChestOfDrawers, Wardrobe, Nightstand],
        ChestOfDrawers => &[Cabinet, Nightstand],
        Nightstand => &[ChestOfDrawers, Table],
        Wardrobe => &[Cabinet],
        Table => &[Desk, CoffeeTable, Counter],
        Desk => &[Table],
        CoffeeTable => &[Table],
        Counter => &[Table, Cabinet],
        Refrigerator => &[Wardrobe],
        Dishwasher => &[WashingMachine, Cabinet],
        WashingMachine => &[Dishwasher],
        Stove => &[Counter],
        Towel => &[Clothes],
        Clothes => &[Towel],
        Cushion => &[Clothes],
        Bookshelf => &[Cabinet],
        Fireplace | GymEquipment => &[],
    }
}

/// What one frame shows of one instance: the facts the miss probability depends on.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceView {
    /// The instance id in the semantic image.
    pub id: u32,
    /// Its true category.
    pub category: Category,
    /// Its visible pixels, row-major indices.
    pub pixels: Vec<u32>,
    /// Median planar depth of those pixels, metres.
    pub depth: f64,
    /// Share of its outline that borders something nearer (counted whole) or the frame's
    /// edge (counted half), in [0, 1].
    pub occluded: f64,
    /// Angle between the line of sight and its surface across the middle row, degrees
    /// (90 seen face-on, 0 edge-on).
    pub facing_deg: f64,
}

/// Where a detection came from: the truth behind it, for tests and statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Truth {
    /// A real instance, labelled with its own category.
    Right(u32),
    /// A real instance, labelled with a look-alike's category.
    Confused(u32),
    /// A box on nothing of its category.
    Hallucinated,
}

/// The simulated detector of one agent.
#[derive(Debug, Clone)]
pub struct SimulatedDetector {
    /// The rates.
    pub config: SimulatedDetectorConfig,
    episode: u64,
    frame: u64,
}

impl SimulatedDetector {
    /// A detector with `config`, before any episode.
    pub fn new(config: SimulatedDetectorConfig) -> Self {
        Self { config, episode: 0, frame: 0 }
    }

    /// The probability that `view` is detected at all (before the score threshold).
    pub fn detection_probability(&self, view: &InstanceView) -> f64 {
        let c = &self.config;
        if view.pixels.len() < c.min_pixels || view.depth > c.far_range {
            return 0.0;
        }
        let base = if is_hard(view.category) { c.hard_recall } else { c.recall };
        base * self.quality(view)
    }

    /// The view's quality in [0, 1]: the product of the size, range, occlusion and angle
    /// factors.
    pub fn quality(&self, view: &InstanceView) -> f64 {
        let c = &self.config;
        let n = view.pixels.len() as f64;
        let size = if c.half_pixels > 0.0 { n / (n + c.half_pixels) } else { 1.0 };
        let range = if view.depth <= c.near_range || c.far_range <= c.near_range {
            1.0
        } else {
            let t = ((view.depth - c.near_range) / (c.far_range - c.near_range)).clamp(0.0, 1.0);
            1.0 - t * (1.0 - c.far_factor)
        };
        let occlusion = (1.0 - view.occluded).clamp(0.0, 1.0).powf(c.occlusion_power);
        // Degrees away from face-on; recall falls beyond `grazing_deg`, to `grazing_factor`
        // edge-on.
        let off = 90.0 - view.facing_deg.clamp(0.0, 90.0);
        let angle = if off <= c.grazing_deg || c.grazing_deg >= 90.0 {
            1.0
        } else {
            let t = ((off - c.grazing_deg) / (90.0 - c.grazing_deg)).clamp(0.0, 1.0);
            1.0 - t * (1.0 - c.grazing_factor)
        };
        size * range * occlusion * angle
    }

    /// The probability that a detection whose score centre is `centre` scores at least
    /// `min_score` (the logistic distribution's tail).
    pub fn pass_probability(&self, centre: f64) -> f64 {
        let c = &self.config;
        if c.score_spread <= 0.0 {
            return if centre >= c.min_score { 1.0 } else { 0.0 };
        }
        1.0 / (1.0 + (-(centre - c.min_score) / c.score_spread).exp())
    }

    /// The score centre of a right label on `view`.
    pub fn true_score_centre(&self, view: &InstanceView) -> f64 {
        self.config.score_true - self.config.score_quality_slope * (1.0 - self.quality(view))
    }

    /// Whether the instance `id` is one the detector confuses in this episode, and with
    /// what.
    pub fn confused_as(&self, id: u32, category: Category) -> Option<Category> {
        let alikes = look_alikes(category);
        let mut rng = Rng::new(mix(&[self.config.seed, self.episode, u64::from(id), 0xC0F5]));
        (!alikes.is_empty() && rng.chance(self.config.confusion)).then(|| alikes[rng.below(alikes.len())])
    }

    /// What `obs` shows of each instance.
    pub fn views(obs: &Observation) -> Result<Vec<InstanceView>, DetectorError> {
        Self::views_where(obs, |_, _| true)
    }

    /// What `obs` shows of each instance that passes `keep(pixels, median depth)`; the
    /// others are left out before their outline and facing angle are measured (a view the
    /// detector cannot see at all need not be measured).
    fn views_where(obs: &Observation, keep: impl Fn(usize, f64) -> bool) -> Result<Vec<InstanceView>, DetectorError> {
        let sem = obs.semantic.as_ref().ok_or(DetectorError::MissingInput("semantic image"))?;
        let (w, h) = (sem.width as usize, sem.height as usize);
        let mut pixels: Vec<Vec<u32>> = vec![Vec::new(); sem.categories.len()];
        let mut last: Option<(u32, usize)> = None;
        for (i, &id) in sem.ids.iter().enumerate() {
            if id == 0 {
                continue;
            }
            let k = match last {
                Some((lid, k)) if lid == id => k,
                _ => match sem.categories.binary_search_by_key(&id, |(cid, _)| *cid) {
                    Ok(k) => {
                        last = Some((id, k));
                        k
                    }
                    Err(_) => continue,
                },
            };
            pixels[k].push(i as u32);
        }
        let depth = &obs.depth.data;
        let focal = obs.intrinsics.focal();
        let mut out = Vec::new();
        for ((id, category), px) in sem.categories.iter().copied().zip(pixels) {
            if px.is_empty() {
                continue;
            }
            let mut ds: Vec<f32> = px.iter().map(|&i| depth[i as usize]).collect();
            let mid = ds.len() / 2;
            let median = f64::from(*ds.select_nth_unstable_by(mid, f32::total_cmp).1);
            if !keep(px.len(), median) {
                continue;
            }
            // The outline: each row's two ends, and each column's two ends (a row-run
            // outline, cheap and enough for a share).
            let (mut rows, mut cols) = (Ends::new(h), Ends::new(w));
            for &i in &px {
                let (u, v) = (i as usize % w, i as usize / w);
                rows.add(v, u);
                cols.add(u, v);
            }
            // Outline pixel `a` and its outside neighbour `b` (None: beyond the frame's edge):
            // hidden by something nearer counts 2, cut by the frame's edge 1 (a detector
            // still knows a bed cut off at the frame's bottom), in units of half a pixel.
            let near = |a: usize, b: Option<usize>| -> usize {
                match b {
                    None => 1,
                    Some(b) => 2 * usize::from(sem.ids[b] != id && depth[b] < depth[a] - 0.05),
                }
            };
            let (mut outline, mut hidden) = (0usize, 0usize);
            for (v, lo, hi) in rows.iter() {
                let (a, b) = (v * w + lo, v * w + hi);
                outline += 4;
                hidden += near(a, lo.checked_sub(1).map(|l| v * w + l));
                hidden += near(b, (hi + 1 < w).then_some(b + 1));
            }
            for (u, lo, hi) in cols.iter() {
                let (a, b) = (lo * w + u, hi * w + u);
                outline += 4;
                hidden += near(a, lo.checked_sub(1).map(|l| l * w + u));
                hidden += near(b, (hi + 1 < h).then_some(b + w));
            }
            let occluded = if outline == 0 { 0.0 } else { hidden as f64 / outline as f64 };
            // The surface across the middle row of the instance: its two ends' points.
            let facing_deg = rows
                .middle()
                .map(|(v, lo, hi)| {
                    let cx = w as f64 / 2.0;
                    let point = |u: usize| {
                        let d = f64::from(depth[v * w + u]);
                        ((u as f64 + 0.5 - cx) * d / focal, d)
                    };
                    let (p0, p1) = (point(lo), point(hi));
                    let (sx, sz) = (p1.0 - p0.0, p1.1 - p0.1);
                    let (mx, mz) = ((p0.0 + p1.0) / 2.0, (p0.1 + p1.1) / 2.0);
                    let (ls, lm) = (sx.hypot(sz), mx.hypot(mz));
                    if ls < 1e-9 || lm < 1e-9 {
                        return 90.0;
                    }
                    // Angle between the line of sight and the surface segment.
                    let cos = ((sx * mx + sz * mz) / (ls * lm)).abs().min(1.0);
                    cos.acos().to_degrees()
                })
                .unwrap_or(90.0);
            out.push(InstanceView { id, category, pixels: px, depth: median, occluded, facing_deg });
        }
        Ok(out)
    }

    /// The detections of `categories` (all when empty) in `obs`, each with the truth behind
    /// it; advances the frame count.
    pub fn detect_explained(
        &mut self,
        obs: &Observation,
        categories: &[Category],
    ) -> Result<Vec<(Detection, Truth)>, DetectorError> {
        let (min_pixels, far_range) = (self.config.min_pixels, self.config.far_range);
        // The views `detection_probability` gives 0; leaving them out draws nothing from
        // any other view's random stream, so the detections are the same.
        let views = Self::views_where(obs, |n, depth| n >= min_pixels && depth <= far_range)?;
        let frame = self.frame;
        self.frame += 1;
        let c = self.config;
        let (w, h) = (obs.depth.width, obs.depth.height);
        let wanted = |cat: Category| categories.is_empty() || categories.contains(&cat);
        let mut out = Vec::new();
        for view in &views {
            let mut rng = Rng::new(mix(&[c.seed, self.episode, frame, u64::from(view.id)]));
            let p = self.detection_probability(view);
            if !rng.chance(p) {
                continue;
            }
            let confused = self.confused_as(view.id, view.category).filter(|_| rng.chance(c.confusion_persistence));
            let (category, centre, truth) = match confused {
                Some(other) => (other, c.score_false, Truth::Confused(view.id)),
                None => (view.category, self.true_score_centre(view), Truth::Right(view.id)),
            };
            let score = centre + c.score_spread * logistic(&mut rng);
            if score < c.min_score || !wanted(category) {
                continue;
            }
            let (mask, bbox) = blur(&view.pixels, w, h, c.mask_morph, c.box_jitter, &mut rng);
            out.push((Detection { category, score: score.clamp(0.0, 1.0) as f32, bbox, mask: Some(mask) }, truth));
        }
        let mut rng = Rng::new(mix(&[c.seed, self.episode, frame, 0x4A11]));
        let pool: &[Category] = if categories.is_empty() { Category::ALL } else { categories };
        for _ in 0..poisson(&mut rng, c.hallucinations) {
            let category = pool[rng.below(pool.len())];
            let lo = c.hallucination_min_side.max(1.0);
            let hi = c.hallucination_max_side.max(lo);
            let side = lo * (hi / lo).powf(rng.next_f64());
            let aspect = 2f64.powf(rng.range(-1.0, 1.0));
            let (bw, bh) = ((side * aspect.sqrt()).min(f64::from(w)), (side / aspect.sqrt()).min(f64::from(h)));
            let u0 = rng.range(0.0, f64::from(w) - bw) as u32;
            let v0 = rng.range(0.0, f64::from(h) - bh) as u32;
            let bbox = [u0, v0, (u0 + bw.max(1.0) as u32).min(w), (v0 + bh.max(1.0) as u32).min(h)];
            let score = c.score_false + c.score_spread * logistic(&mut rng);
            if score < c.min_score {
                continue;
            }
            out.push((
                Detection { category, score: score.clamp(0.0, 1.0) as f32, bbox, mask: None },
                Truth::Hallucinated,
            ));
        }
        Ok(out)
    }
}

impl Detector for SimulatedDetector {
    fn detect(&mut self, obs: &Observation, categories: &[Category]) -> Result<Vec<Detection>, DetectorError> {
        Ok(self.detect_explained(obs, categories)?.into_iter().map(|(d, _)| d).collect())
    }

    fn begin_episode(&mut self, episode: &str) {
        self.episode = fnv1a(episode.as_bytes());
        self.frame = 0;
    }
}

/// The first and last index seen along each line (row or column).
struct Ends {
    lo: Vec<u32>,
    hi: Vec<u32>,
}

impl Ends {
    fn new(lines: usize) -> Self {
        Self { lo: vec![u32::MAX; lines], hi: vec![0; lines] }
    }

    #[inline]
    fn add(&mut self, line: usize, at: usize) {
        self.lo[line] = self.lo[line].min(at as u32);
        self.hi[line] = self.hi[line].max(at as u32);
    }

    /// `(line, first, last)` of every line with a pixel.
    fn iter(&self) -> impl Iterator<Item = (usize, usize, usize)> + '_ {
        self.lo
            .iter()
            .zip(&self.hi)
            .enumerate()
            .filter(|(_, (lo, _))| **lo != u32::MAX)
            .map(|(l, (lo, hi))| (l, *lo as usize, *hi as usize))
    }

    /// The middle one of the lines with a pixel.
    fn middle(&self) -> Option<(usize, usize, usize)> {
        let n = self.iter().count();
        self.iter().nth(n / 2)
    }
}

/// The mask and box a detector with blurred edges gives for `pixels`: with `morph` 0 and
/// no jitter, the pixels themselves and their exact box.
fn blur(pixels: &[u32], w: u32, h: u32, morph: u32, jitter: f64, rng: &mut Rng) -> (Vec<u32>, [u32; 4]) {
    let mask: Vec<u32> = if morph == 0 {
        pixels.to_vec()
    } else {
        // Rows filled between their ends, then grown or shrunk by k pixels each way.
        let k = rng.int_in(0, 2 * morph as usize) as i64 - morph as i64;
        let mut rows = Ends::new(h as usize);
        for &i in pixels {
            rows.add((i / w) as usize, (i % w) as usize);
        }
        let lines: Vec<(usize, usize, usize)> = rows.iter().collect();
        let mut out = Vec::new();
        let (v_first, v_last) = (lines[0].0 as i64, lines[lines.len() - 1].0 as i64);
        for v in (v_first - k.max(0)).max(0)..=(v_last + k.max(0)).min(i64::from(h) - 1) {
            // The rows within |k| of v that have pixels: their union (k > 0) or, if all are
            // there, their intersection (k < 0).
            let window = lines.iter().filter(|(l, _, _)| (*l as i64 - v).abs() <= k.abs());
            let (lo, hi) = if k >= 0 {
                let (lo, hi) =
                    window.fold((i64::MAX, i64::MIN), |(a, b), (_, lo, hi)| (a.min(*lo as i64), b.max(*hi as i64)));
                (lo - k, hi + k)
            } else {
                let rows_in: Vec<_> = window.collect();
                if (rows_in.len() as i64) < 2 * k.abs() + 1 {
                    continue;
                }
                let lo = rows_in.iter().map(|(_, lo, _)| *lo as i64).max().unwrap_or(0);
                let hi = rows_in.iter().map(|(_, _, hi)| *hi as i64).min().unwrap_or(-1);
                (lo - k, hi + k)
            };
            let (lo, hi) = (lo.max(0), hi.min(i64::from(w) - 1));
            for u in lo..=hi {
                out.push(v as u32 * w + u as u32);
            }
        }
        if out.is_empty() {
            pixels.to_vec()
        } else {
            out
        }
    };
    let [mut u0, mut v0, mut u1, mut v1] = bounding_box(&mask, w);
    if jitter > 0.0 {
        let (bw, bh) = (f64::from(u1 - u0), f64::from(v1 - v0));
        let mut edge = |x: u32, side: f64, max: u32| {
            (f64::from(x) + jitter * side * normal(rng)).round().clamp(0.0, f64::from(max)) as u32
        };
        let (a, b, c, d) = (edge(u0, bw, w), edge(v0, bh, h), edge(u1, bw, w), edge(v1, bh, h));
        let (a, c) = (a.min(c.saturating_sub(1)), c.max(a + 1).min(w));
        let (b, d) = (b.min(d.saturating_sub(1)), d.max(b + 1).min(h));
        (u0, v0, u1, v1) = (a, b, c, d);
    }
    (mask, [u0, v0, u1, v1])
}

/// One seed from several keys (SplitMix64's finaliser over each).
fn mix(keys: &[u64]) -> u64 {
    keys.iter().fold(0x5851_F42D_4C95_7F2D, |h, k| {
        let mut z = (h ^ k).wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    })
}

/// A standard logistic draw.
fn logistic(rng: &mut Rng) -> f64 {
    let u = rng.next_f64().clamp(1e-12, 1.0 - 1e-12);
    (u / (1.0 - u)).ln()
}

/// A standard normal draw (Box–Muller).
fn normal(rng: &mut Rng) -> f64 {
    let u = rng.next_f64().max(1e-300);
    let v = rng.next_f64();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// A Poisson draw with mean `mean` (Knuth's product of uniforms; the means here are small).
fn poisson(rng: &mut Rng, mean: f64) -> usize {
    if mean <= 0.0 {
        return 0;
    }
    let limit = (-mean.min(50.0)).exp();
    let (mut k, mut p) = (0, 1.0);
    loop {
        p *= rng.next_f64();
        if p <= limit {
            return k;
        }
        k += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(n: usize, depth: f64, occluded: f64, facing_deg: f64, category: Category) -> InstanceView {
        InstanceView { id: 1, category, pixels: (0..n as u32).collect(), depth, occluded, facing_deg }
    }

    #[test]
    fn the_miss_probability_is_the_product_of_its_factors() {
        let d = SimulatedDetector::new(SimulatedDetectorConfig::default());
        // 300 px (size ½), 1.5 m (range 1), no occlusion, face-on: 0.9 · ½.
        assert!((d.detection_probability(&view(300, 1.5, 0.0, 90.0, Category::Bed)) - 0.45).abs() < 1e-12);
        // A hard category: 0.6 · ½.
        assert!((d.detection_probability(&view(300, 1.5, 0.0, 90.0, Category::Plant)) - 0.30).abs() < 1e-12);
        // 3.5 m, halfway from 2 to 5 m: range factor 1 − ½ · 0.6 = 0.7; 900 px: size ¾.
        let p = d.detection_probability(&view(900, 3.5, 0.0, 90.0, Category::Bed));
        assert!((p - 0.9 * 0.75 * 0.7).abs() < 1e-12, "{p}");
        // Half the outline hidden: × ½. Seen at 15° (75° from face-on, halfway from 60 to
        // 90): angle factor 1 − ½ · 0.6 = 0.7.
        let p = d.detection_probability(&view(900, 1.0, 0.5, 15.0, Category::Bed));
        assert!((p - 0.9 * 0.75 * 0.5 * 0.7).abs() < 1e-12, "{p}");
        // Too small or too far: never.
        assert_eq!(d.detection_probability(&view(29, 1.0, 0.0, 90.0, Category::Bed)), 0.0);
        assert_eq!(d.detection_probability(&view(5000, 5.01, 0.0, 90.0, Category::Bed)), 0.0);
    }

    #[test]
    fn the_score_tail_is_the_logistic_one() {
        let d = SimulatedDetector::new(SimulatedDetectorConfig::default());
        // Centre 0.3 + 0.08 · ln 3 passes the 0.3 threshold with probability 3/4.
        let p = d.pass_probability(0.3 + 0.08 * 3f64.ln());
        assert!((p - 0.75).abs() < 1e-12, "{p}");
        let mut rng = Rng::new(7);
        let n = 200_000;
        let above = (0..n).filter(|_| 0.3 + 0.08 * 3f64.ln() + 0.08 * logistic(&mut rng) >= 0.3).count();
        assert!((above as f64 / n as f64 - 0.75).abs() < 0.005);
    }

    #[test]
    fn a_grown_mask_is_the_filled_rows_widened_by_k() {
        // A 10 × 10 square at (20, 20) in a 64 × 48 frame, grown by 2 (k drawn as +2 for
        // this seed is checked by the size): 14 × 14 = 196 pixels; shrunk by 2: 6 × 6.
        let (w, h) = (64u32, 48u32);
        let sq: Vec<u32> = (20..30).flat_map(|v| (20..30).map(move |u| v * w + u)).collect();
        let mut sizes = std::collections::BTreeSet::new();
        for seed in 0..64 {
            let (m, b) = blur(&sq, w, h, 2, 0.0, &mut Rng::new(seed));
            sizes.insert(m.len());
            let side = (m.len() as f64).sqrt() as u32;
            assert_eq!(side * side, m.len() as u32, "a square stays a square");
            assert_eq!(b, [20 + 5 - side / 2, 20 + 5 - side / 2, 25 + side / 2, 25 + side / 2]);
        }
        assert_eq!(sizes.into_iter().collect::<Vec<_>>(), vec![36, 64, 100, 144, 196]);
    }

    #[test]
    fn poisson_draws_have_the_mean_asked_for() {
        let mut rng = Rng::new(3);
        let n = 100_000;
        let total: usize = (0..n).map(|_| poisson(&mut rng, 0.3)).sum();
        // Mean 0.3, standard error sqrt(0.3 / n) = 0.0017.
        assert!((total as f64 / n as f64 - 0.3).abs() < 0.007);
    }
}
