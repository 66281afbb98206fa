//! Potential Target Driven exploration (paper, "Potential Target Driven Mechanism",
//! Eqs. 6–8): the MLLM's predicted target p_target and marker scores α_i fused into a
//! value map
//!
//! P(x) = Σ_i α_i · N(x | m_i, σ_i²) + β · N(x | p_target, σ_t²)            (Eq. 8)
//!
//! with α_i and β as the peak values of the bumps and each σ chosen so that its bump falls
//! to 0.1 (of its peak) at the farthest marker. The moving location is the argmax of P over
//! cells the agent can reach. The "Max" variant ("w/o Fusion" in the paper's Tab. 5) takes
//! the pointwise maximum of the same weighted bumps instead of their sum,
//!
//! P_max(x) = max( max_i α_i · N(x | m_i, σ_i²), β · N(x | p_target, σ_t²) ),
//!
//! so the moving location is the best single candidate, and β still decides whether the
//! target or the best marker wins.

use crate::geometry::WorldPoint;
use crate::perception::map::Cell;
use serde::{Deserialize, Serialize};

/// How scores and target become a moving location.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Fusion {
    /// Gaussian probability fusion (Eq. 8).
    #[default]
    Gaussian,
    /// No fusion: the pointwise maximum of the weighted bumps, so the single best-scored
    /// candidate (a marker at α_i or the target at β) wins.
    Max,
}

impl std::str::FromStr for Fusion {
    type Err = String;

    /// The names of the configuration file: `gaussian`, `max`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "gaussian" => Ok(Self::Gaussian),
            "max" => Ok(Self::Max),
            other => Err(format!("fusion is \"gaussian\" or \"max\", not {other:?}")),
        }
    }
}

/// Which other point each bump's σ is measured to. The paper: "σ_i and σ_target are
/// dynamically calculated to ensure that the probability map can gradually decrease to 0.1
/// at its farthest marker".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Spread {
    /// The farthest other point, the paper's words: in a house with markers 10 m apart
    /// every bump is 4–6 m wide, and the sum of many such bumps peaks near the markers'
    /// centre of mass rather than at any of them.
    #[default]
    Farthest,
    /// The nearest other point: each bump covers its own key area, and the argmax stays at
    /// the best of them (the target's bump, at β = 0.5, unless a marker scores higher).
    Nearest,
}

/// PTD's settings, with the paper's β.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PtdConfig {
    /// Peak value of the target's bump (paper: 0.5).
    pub beta: f64,
    /// How the bumps combine: Gaussian (Eq. 8's sum) or Max.
    pub mode: Fusion,
    /// Width used when there is no other point to measure the spread by, metres.
    pub default_sigma: f64,
    /// Which other point each σ is measured to.
    pub spread: Spread,
    /// The widest a bump may be, metres (0: no bound, as in the paper). With markers
    /// spread over a large house the paper's rule makes every bump house-wide and the sum
    /// peaks at the markers' centre of mass; a bound keeps each one local there and changes
    /// nothing in a small house. Not in the paper; 1.0 m chosen on the earlier `val`
    /// (docs/experiments.md, 2026-12-15; effect: docs/deviations.md).
    pub max_sigma: f64,
}

impl Default for PtdConfig {
    fn default() -> Self {
        Self { beta: 0.5, mode: Fusion::Gaussian, default_sigma: 1.5, spread: Spread::Farthest, max_sigma: 1.0 }
    }
}

/// One bump of the fused map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bump {
    /// Centre, world metres.
    pub center: WorldPoint,
    /// Peak value.
    pub peak: f64,
    /// Spread, metres.
    pub sigma: f64,
}

impl Bump {
    /// The bump's value at `x`.
    #[inline]
    pub fn at(&self, x: WorldPoint) -> f64 {
        let d2 = (x - self.center).dot(x - self.center);
        self.peak * (-d2 / (2.0 * self.sigma * self.sigma)).exp()
    }
}

/// σ so that a bump centred on `c` falls to 0.1 of its peak at the farthest (or nearest,
/// per `spread`) of `others` other than `c` itself: exp(−D² / 2σ²) = 0.1 ⇔ σ = D / √(2 ln 10).
pub fn sigma_for(c: WorldPoint, others: &[WorldPoint], default: f64, spread: Spread) -> f64 {
    let distances = others.iter().map(|o| o.distance(c)).filter(|d| *d >= 1e-6);
    let d = match spread {
        Spread::Farthest => distances.reduce(f64::max),
        Spread::Nearest => distances.reduce(f64::min),
    };
    match d {
        Some(d) => d / (2.0 * std::f64::consts::LN_10).sqrt(),
        None => default,
    }
}

/// The bumps of Eq. 8 for markers `(centre, α)` and an optional target.
pub fn bumps(markers: &[(WorldPoint, f64)], target: Option<WorldPoint>, cfg: &PtdConfig) -> Vec<Bump> {
    let mut points: Vec<WorldPoint> = markers.iter().map(|m| m.0).collect();
    points.extend(target);
    let sigma = |c: WorldPoint| {
        let s = sigma_for(c, &points, cfg.default_sigma, cfg.spread);
        if cfg.max_sigma > 0.0 {
            s.min(cfg.max_sigma)
        } else {
            s
        }
    };
    let mut out: Vec<Bump> = markers.iter().map(|&(c, a)| Bump { center: c, peak: a, sigma: sigma(c) }).collect();
    if let Some(t) = target {
        out.push(Bump { center: t, peak: cfg.beta, sigma: sigma(t) });
    }
    out
}

/// P(x): the sum of the bumps at `x` (Eq. 8), or their maximum for [`Fusion::Max`].
pub fn value(bumps: &[Bump], x: WorldPoint, fusion: Fusion) -> f64 {
    let each = bumps.iter().map(|b| b.at(x));
    match fusion {
        Fusion::Gaussian => each.sum(),
        Fusion::Max => each.fold(0.0, f64::max),
    }
}

/// The fused value over candidate cells, and its argmax.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValueMap {
    /// The bumps.
    pub bumps: Vec<Bump>,
    /// `(cell, world centre, P)` of every candidate cell.
    pub values: Vec<(Cell, WorldPoint, f64)>,
    /// Index of the best candidate in `values`.
    pub best: Option<usize>,
}

impl ValueMap {
    /// Evaluates P (fused by `fusion`) at every candidate; ties go to the earlier candidate.
    pub fn new(bumps: Vec<Bump>, candidates: impl IntoIterator<Item = (Cell, WorldPoint)>, fusion: Fusion) -> Self {
        let values: Vec<(Cell, WorldPoint, f64)> =
            candidates.into_iter().map(|(c, p)| (c, p, value(&bumps, p, fusion))).collect();
        Self { best: Self::best_of(&values), bumps, values }
    }

    /// Every value times `factor(cell)`, and the argmax again: P weighed by something
    /// outside Eq. 8, such as the path to the cell.
    pub fn weighed(mut self, factor: impl Fn(Cell) -> f64) -> Self {
        for v in &mut self.values {
            v.2 *= factor(v.0);
        }
        self.best = Self::best_of(&self.values);
        self
    }

    /// The first of the highest values.
    fn best_of(values: &[(Cell, WorldPoint, f64)]) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, v) in values.iter().enumerate() {
            if best.is_none_or(|b| v.2 > values[b].2) {
                best = Some(i);
            }
        }
        best
    }

    /// The moving location: the best candidate's world position.
    pub fn argmax(&self) -> Option<WorldPoint> {
        self.best.map(|i| self.values[i].1)
    }
}

/// The marker with the highest α (ties: the first): where the agent goes with PTD off.
pub fn best_marker(markers: &[(WorldPoint, f64)]) -> Option<WorldPoint> {
    markers
        .iter()
        .fold(None::<(WorldPoint, f64)>, |b, &(c, a)| match b {
            Some((_, ba)) if ba >= a => b,
            _ => Some((c, a)),
        })
        .map(|(c, _)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(lo: f64, hi: f64, step: f64) -> Vec<(Cell, WorldPoint)> {
        let n = ((hi - lo) / step) as i32;
        (0..=n)
            .flat_map(|i| {
                (0..=n).map(move |j| {
                    (Cell::new(j, i), WorldPoint::new(lo + f64::from(i) * step, lo + f64::from(j) * step))
                })
            })
            .collect()
    }

    #[test]
    fn with_beta_zero_the_map_peaks_at_the_marker_scored_one() {
        let cfg = PtdConfig { beta: 0.0, max_sigma: 0.0, ..PtdConfig::default() };
        // The other markers score 0: with broad bumps, non-zero neighbours would pull the
        // sum's peak off the marker (that is the point of fusing).
        let markers =
            [(WorldPoint::new(1.0, 1.0), 0.0), (WorldPoint::new(4.0, 2.0), 1.0), (WorldPoint::new(2.0, 5.0), 0.0)];
        let vm = ValueMap::new(
            bumps(&markers, Some(WorldPoint::new(0.0, 5.0)), &cfg),
            grid(0.0, 6.0, 0.05),
            Fusion::Gaussian,
        );
        let best = vm.argmax().unwrap();
        assert!(best.distance(WorldPoint::new(4.0, 2.0)) < 0.08, "{best:?}");
        // Each bump falls to 0.1 of its peak at its farthest point: marker 2's farthest is
        // the target at distance √(16 + 9) = 5.
        let b = &vm.bumps[1];
        assert!((b.at(WorldPoint::new(4.0, 2.0) + WorldPoint::new(5.0, 0.0)) / b.peak - 0.1).abs() < 1e-9);
        assert_eq!(best_marker(&markers), Some(WorldPoint::new(4.0, 2.0)));
    }

    #[test]
    fn with_the_nearest_spread_a_cluster_of_weaker_markers_no_longer_outweighs_the_target() {
        // The target (β = 0.5) at the origin; four markers scoring 0.25 in a 1 m cluster 3 m east.
        let t = WorldPoint::new(0.0, 0.0);
        let markers = [
            (WorldPoint::new(3.0, 0.0), 0.25),
            (WorldPoint::new(3.0, 1.0), 0.25),
            (WorldPoint::new(3.0, -1.0), 0.25),
            (WorldPoint::new(4.0, 0.0), 0.25),
        ];
        let cells = grid(-1.0, 5.0, 0.05);
        let k = (2.0 * std::f64::consts::LN_10).sqrt();
        // Farthest (the paper's words): the bumps are 3–4 m wide and the cluster's sum
        // (≈ 0.97 at (3, 0)) beats the target's own peak.
        let paper = PtdConfig { max_sigma: 0.0, ..PtdConfig::default() };
        let far = ValueMap::new(bumps(&markers, Some(t), &paper), cells.clone(), Fusion::Gaussian);
        assert!((far.bumps[0].sigma - 3.0 / k).abs() < 1e-12, "(3, 0)'s farthest point is the target");
        assert!((far.bumps[4].sigma - 4.0 / k).abs() < 1e-12);
        let g = far.argmax().unwrap();
        assert!(g.x > 2.5 && g.y.abs() < 0.3, "{g:?}");
        // Nearest: each bump falls to 0.1 at its nearest neighbour (1 m in the cluster, 3 m
        // for the target), and the argmax is the target.
        let cfg = PtdConfig { spread: Spread::Nearest, ..paper };
        let near = ValueMap::new(bumps(&markers, Some(t), &cfg), cells, Fusion::Gaussian);
        assert!((near.bumps[0].sigma - 1.0 / k).abs() < 1e-12);
        assert!((near.bumps[4].sigma - 3.0 / k).abs() < 1e-12);
        assert!(near.argmax().unwrap().distance(t) < 0.08, "{:?}", near.argmax());
        // A lone bump has no neighbour: the default width.
        assert_eq!(sigma_for(t, &[t], 1.5, Spread::Nearest), 1.5);
        // Bounded at 0.6 m, every bump is cut to 0.6 m: the cluster sums to at most
        // 0.25 + 0.75 · exp(−1 / 0.72) ≈ 0.44 < β, and the target wins again.
        let cfg = PtdConfig { max_sigma: 0.6, ..paper };
        let capped = ValueMap::new(bumps(&markers, Some(t), &cfg), grid(-1.0, 5.0, 0.05), Fusion::Gaussian);
        assert!(capped.bumps.iter().all(|b| b.sigma == 0.6));
        assert!(capped.argmax().unwrap().distance(t) < 0.08, "{:?}", capped.argmax());
        let loose = PtdConfig { max_sigma: 10.0, ..paper };
        assert_eq!(bumps(&markers, Some(t), &loose), far.bumps, "a bound above every σ changes nothing");
    }

    #[test]
    fn a_lone_target_pulls_the_goal_towards_it() {
        let cfg = PtdConfig::default();
        // Only cells in x ∈ [0, 3] are reachable; the target lies at (6, 0), unexplored.
        let reachable: Vec<(Cell, WorldPoint)> = grid(0.0, 3.0, 0.05);
        let vm = ValueMap::new(bumps(&[], Some(WorldPoint::new(6.0, 1.0)), &cfg), reachable, Fusion::Gaussian);
        let best = vm.argmax().unwrap();
        // The reachable cell nearest the target: (3, 1).
        assert!(best.distance(WorldPoint::new(3.0, 1.0)) < 0.08, "{best:?}");
        assert_eq!(vm.bumps[0].peak, 0.5);
        // With markers too, the target still shifts the argmax its way.
        let markers = [(WorldPoint::new(1.0, 1.0), 0.5), (WorldPoint::new(2.5, 1.0), 0.5)];
        let without =
            ValueMap::new(bumps(&markers, None, &cfg), grid(0.0, 3.0, 0.05), Fusion::Gaussian).argmax().unwrap();
        let with = ValueMap::new(
            bumps(&markers, Some(WorldPoint::new(6.0, 1.0)), &cfg),
            grid(0.0, 3.0, 0.05),
            Fusion::Gaussian,
        )
        .argmax()
        .unwrap();
        assert!(with.x > without.x, "{with:?} vs {without:?}");
    }

    #[test]
    fn max_fusion_lets_beta_decide_between_the_target_and_the_best_marker() {
        // The target at the origin; markers at (3, 0) scoring 0.5 and (3, 1) scoring 0.45.
        let t = WorldPoint::new(0.0, 0.0);
        let markers = [(WorldPoint::new(3.0, 0.0), 0.5), (WorldPoint::new(3.0, 1.0), 0.45)];
        let cells = grid(-1.0, 5.0, 0.05);
        let run = |beta: f64, fusion: Fusion| {
            let cfg = PtdConfig { beta, max_sigma: 0.0, ..PtdConfig::default() };
            ValueMap::new(bumps(&markers, Some(t), &cfg), cells.clone(), fusion)
        };
        // Max, β 0.4: every bump peaks at its centre, so P_max ≤ 0.5 everywhere and equals
        // 0.5 only at (3, 0) (there the (3, 1) bump reads 0.45 · e^(−1/2σ²) ≈ 0.357 with
        // σ = √10 / √(2 ln 10) ≈ 1.474, the target's 0.4 · e^(−9/2σ²) ≈ 0.050).
        let low = run(0.4, Fusion::Max);
        let best = low.values[low.best.unwrap()];
        assert!(best.1.distance(WorldPoint::new(3.0, 0.0)) < 1e-9, "{best:?}");
        assert!((best.2 - 0.5).abs() < 1e-12, "{best:?}");
        let s = 10f64.sqrt() / (2.0 * std::f64::consts::LN_10).sqrt();
        let beside = value(&low.bumps, WorldPoint::new(3.0, 0.0), Fusion::Gaussian);
        let by_hand = 0.5 + 0.45 * (-1.0 / (2.0 * s * s)).exp() + 0.4 * (-9.0 / (2.0 * s * s)).exp();
        assert!((beside - by_hand).abs() < 1e-12, "{beside} vs {by_hand}");
        // Max, β 0.6: the target outscores every marker and is the moving location.
        let high = run(0.6, Fusion::Max);
        assert!(high.argmax().unwrap().distance(t) < 1e-9, "{:?}", high.argmax());
        // Gaussian, β 0.4: the two markers' bumps add up between them, and the sum's peak
        // lies off both markers, which the pointwise maximum never does.
        let fused = run(0.4, Fusion::Gaussian).argmax().unwrap();
        assert!(fused.y > 0.05 && fused.y < 0.95, "{fused:?}");
    }
}
