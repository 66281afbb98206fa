//! Paired statistics for comparing two runs on the same episodes: the difference B − A of a
//! per-episode metric with a seeded percentile-bootstrap 95% interval over episodes, and, for
//! success, the exact McNemar test on the discordant pairs.
//!
//! Two runs of one agent on one split share every episode, so their metrics are paired: the
//! interval of the mean paired difference is much narrower than the difference of two
//! independent intervals, and it is the honest one. A difference counts as real only when its
//! interval excludes 0.

use serde::{Deserialize, Serialize};
use topvnav_core::Rng;

/// Resamples of the bootstrap.
pub const BOOTSTRAP_RESAMPLES: usize = 10_000;

/// The seed of the bootstrap, fixed so that a comparison always prints the same interval.
pub const BOOTSTRAP_SEED: u64 = 20_261_216;

/// The paired difference of one metric.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PairedDifference {
    /// Episodes compared.
    pub n: usize,
    /// Mean of A.
    pub mean_a: f64,
    /// Mean of B.
    pub mean_b: f64,
    /// Mean of B − A.
    pub delta: f64,
    /// Lower end of the 95% percentile-bootstrap interval of `delta`.
    pub low: f64,
    /// Upper end of that interval.
    pub high: f64,
}

impl PairedDifference {
    /// Whether the 95% interval excludes 0: the one case in which a difference is called real.
    pub fn excludes_zero(&self) -> bool {
        self.low > 0.0 || self.high < 0.0
    }
}

/// B − A over paired values `(a, b)` with its 95% percentile-bootstrap interval:
/// `resamples` resamples of the pairs with replacement, drawn by a generator seeded with
/// `seed`; the interval is the 2.5th and 97.5th percentiles of the resampled means. Returns
/// `None` for no pairs.
pub fn paired_difference(pairs: &[(f64, f64)], resamples: usize, seed: u64) -> Option<PairedDifference> {
    let n = pairs.len();
    if n == 0 {
        return None;
    }
    let d: Vec<f64> = pairs.iter().map(|(a, b)| b - a).collect();
    let mean = |v: &mut dyn Iterator<Item = f64>| v.sum::<f64>() / n as f64;
    let mean_a = mean(&mut pairs.iter().map(|p| p.0));
    let mean_b = mean(&mut pairs.iter().map(|p| p.1));
    let delta = mean(&mut d.iter().copied());
    let mut rng = Rng::new(seed);
    let mut means: Vec<f64> =
        (0..resamples.max(1)).map(|_| (0..n).map(|_| d[rng.below(n)]).sum::<f64>() / n as f64).collect();
    means.sort_by(f64::total_cmp);
    let at = |q: f64| means[((q * (means.len() - 1) as f64).round() as usize).min(means.len() - 1)];
    Some(PairedDifference { n, mean_a, mean_b, delta, low: at(0.025), high: at(0.975) })
}

/// The exact two-sided McNemar test: with `a_only` pairs where only A succeeded and `b_only`
/// where only B did, the probability under "both are equally good" (each discordant pair a
/// fair coin) of a split at least this uneven: min(1, 2 · P[Binomial(n, ½) ≤ min(a_only,
/// b_only)]), n = a_only + b_only; 1 when there are no discordant pairs.
pub fn mcnemar_exact(a_only: usize, b_only: usize) -> f64 {
    let n = a_only + b_only;
    if n == 0 {
        return 1.0;
    }
    let k = a_only.min(b_only);
    // Σ_{i ≤ k} C(n, i) / 2^n, in logarithms so that n in the thousands stays finite.
    let ln_half_n = -(n as f64) * std::f64::consts::LN_2;
    let mut ln_c = 0.0; // ln C(n, 0)
    let mut tail = 0.0;
    for i in 0..=k {
        if i > 0 {
            ln_c += ((n - i + 1) as f64).ln() - (i as f64).ln();
        }
        tail += (ln_c + ln_half_n).exp();
    }
    (2.0 * tail).min(1.0)
}

/// A whole comparison of two runs on their common episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Success rate, B − A.
    pub sr: PairedDifference,
    /// SPL, B − A.
    pub spl: PairedDifference,
    /// Soft SPL, B − A.
    pub soft_spl: PairedDifference,
    /// Episodes only A solved.
    pub a_only: usize,
    /// Episodes only B solved.
    pub b_only: usize,
    /// The exact McNemar p-value of the success counts.
    pub mcnemar_p: f64,
}

/// One episode's metrics as the comparison reads them: success, SPL, soft SPL.
pub type EpisodeOutcome = (bool, f64, f64);

/// Compares paired episode outcomes `(A, B)`; `None` when there are none.
pub fn compare(pairs: &[(EpisodeOutcome, EpisodeOutcome)]) -> Option<Comparison> {
    let metric = |f: fn(&EpisodeOutcome) -> f64| -> Option<PairedDifference> {
        let v: Vec<(f64, f64)> = pairs.iter().map(|(a, b)| (f(a), f(b))).collect();
        paired_difference(&v, BOOTSTRAP_RESAMPLES, BOOTSTRAP_SEED)
    };
    let a_only = pairs.iter().filter(|(a, b)| a.0 && !b.0).count();
    let b_only = pairs.iter().filter(|(a, b)| !a.0 && b.0).count();
    Some(Comparison {
        sr: metric(|o| f64::from(u8::from(o.0)))?,
        spl: metric(|o| o.1)?,
        soft_spl: metric(|o| o.2)?,
        a_only,
        b_only,
        mcnemar_p: mcnemar_exact(a_only, b_only),
    })
}

/// Compares two runs' records on the episodes both contain (matched by id, in A's order).
pub fn compare_records(a: &[crate::EpisodeRecord], b: &[crate::EpisodeRecord]) -> Option<Comparison> {
    let by_id: std::collections::HashMap<&str, &crate::EpisodeRecord> =
        b.iter().map(|r| (r.episode_id.as_str(), r)).collect();
    let outcome = |r: &crate::EpisodeRecord| (r.metrics.success, r.metrics.spl, r.metrics.soft_spl);
    let pairs: Vec<_> =
        a.iter().filter_map(|r| by_id.get(r.episode_id.as_str()).map(|o| (outcome(r), outcome(o)))).collect();
    compare(&pairs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mcnemar_matches_the_binomial_tail_computed_by_hand() {
        // 10 discordant pairs split 2 : 8: 2 · (C(10,0) + C(10,1) + C(10,2)) / 2^10 =
        // 2 · (1 + 10 + 45) / 1024 = 0.109375.
        assert!((mcnemar_exact(2, 8) - 0.109375).abs() < 1e-12);
        assert!((mcnemar_exact(8, 2) - 0.109375).abs() < 1e-12, "symmetric");
        // 0 : 10: 2 / 1024.
        assert!((mcnemar_exact(0, 10) - 2.0 / 1024.0).abs() < 1e-12);
        // An even split is no evidence at all, and neither is no discordance.
        assert_eq!(mcnemar_exact(5, 5), 1.0);
        assert_eq!(mcnemar_exact(0, 0), 1.0);
        // 1 : 6: 2 · (1 + 7) / 128 = 0.125.
        assert!((mcnemar_exact(1, 6) - 0.125).abs() < 1e-12);
        // Large counts stay finite: 400 : 600 is far from even.
        let p = mcnemar_exact(400, 600);
        assert!(p > 0.0 && p < 1e-9, "{p}");
    }

    #[test]
    fn the_bootstrap_interval_agrees_with_the_normal_approximation_and_is_reproducible() {
        // 100 pairs: B alone succeeds in 8, A alone in 2: Δ = 0.06. The differences have
        // variance 0.10 − 0.06² = 0.0964, so the standard error is √(0.0964 / 100) = 0.03105
        // and the normal interval 0.06 ± 1.96 · 0.03105 = [−0.0009, 0.1209].
        let mut pairs = vec![(0.0, 1.0); 8];
        pairs.extend(vec![(1.0, 0.0); 2]);
        pairs.extend(vec![(1.0, 1.0); 60]);
        pairs.extend(vec![(0.0, 0.0); 30]);
        let d = paired_difference(&pairs, 10_000, 7).unwrap();
        assert_eq!(d.n, 100);
        assert!((d.delta - 0.06).abs() < 1e-12);
        assert!((d.mean_a - 0.62).abs() < 1e-12 && (d.mean_b - 0.68).abs() < 1e-12);
        assert!((d.low - -0.0009).abs() < 0.011, "{d:?}");
        assert!((d.high - 0.1209).abs() < 0.011, "{d:?}");
        assert!(!d.excludes_zero(), "8 : 2 of 100 is not a real difference");
        // Same seed, same interval; the interval always contains the estimate.
        assert_eq!(paired_difference(&pairs, 10_000, 7), Some(d));
        assert!(d.low <= d.delta && d.delta <= d.high);
        // Every pair differing by the same amount: the interval is that point.
        let same = paired_difference(&[(0.25, 0.5); 40], 1000, 1).unwrap();
        assert_eq!((same.low, same.delta, same.high), (0.25, 0.25, 0.25));
        assert!(same.excludes_zero());
        assert_eq!(paired_difference(&[], 10, 1), None);
    }

    #[test]
    fn a_comparison_counts_discordant_pairs_and_tests_them() {
        let win = ((false, 0.0, 0.1), (true, 0.5, 0.5));
        let loss = ((true, 0.8, 0.8), (false, 0.0, 0.2));
        let tie = ((true, 0.6, 0.6), (true, 0.6, 0.6));
        let mut pairs = vec![win; 8];
        pairs.extend([loss; 2]);
        pairs.extend([tie; 10]);
        let c = compare(&pairs).unwrap();
        assert_eq!((c.a_only, c.b_only), (2, 8));
        assert!((c.mcnemar_p - 0.109375).abs() < 1e-12);
        assert!((c.sr.delta - 6.0 / 20.0).abs() < 1e-12);
        // SPL: (8 · 0.5 − 2 · 0.8) / 20 = 0.12.
        assert!((c.spl.delta - 0.12).abs() < 1e-12);
        assert!(compare(&[]).is_none());
    }
}
