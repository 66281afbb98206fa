//! The ObjectNav metrics exactly as habitat-lab defines them.
//!
//! * success: the agent called stop where the success rule holds;
//! * SPL = S · ℓ / max(p, ℓ), ℓ the geodesic distance from the start to the goal region
//!   and p the length of the path actually walked (Anderson et al., 2018);
//! * soft SPL = max(0, 1 − d_T / ℓ) · ℓ / max(p, ℓ), d_T the geodesic distance to the goal
//!   region where the agent ended (habitat-lab's `SoftSPL`);
//! * distance to goal: d_T itself.

use serde::{Deserialize, Serialize};

/// The outcome of one episode. A non-finite number is written as JSON's `null` and read
/// back as NaN ([`number_or_null`]), so a record holding one is still read.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Whether the episode succeeded.
    pub success: bool,
    /// Success weighted by path length.
    #[serde(deserialize_with = "number_or_null")]
    pub spl: f64,
    /// Progress towards the goal weighted by path length.
    #[serde(deserialize_with = "number_or_null")]
    pub soft_spl: f64,
    /// Geodesic distance from the final position to the goal region, metres.
    #[serde(deserialize_with = "number_or_null")]
    pub distance_to_goal: f64,
    /// Actions taken, the final stop included.
    pub steps: usize,
    /// Length of the walked path, metres.
    #[serde(deserialize_with = "number_or_null")]
    pub path_length: f64,
    /// Geodesic distance from the start to the goal region, metres (ℓ).
    #[serde(deserialize_with = "number_or_null")]
    pub geodesic_distance: f64,
}

/// A metric as written: a number, or `null`, which is how JSON writes a non-finite one (read
/// back as NaN).
pub fn number_or_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// SPL of one episode: `S · ℓ / max(p, ℓ)`.
pub fn spl(success: bool, shortest: f64, path: f64) -> f64 {
    if !success {
        return 0.0;
    }
    let denom = path.max(shortest);
    if denom <= 0.0 {
        1.0
    } else {
        shortest / denom
    }
}

/// Soft SPL of one episode: `max(0, 1 − d_T/ℓ) · ℓ / max(p, ℓ)`.
pub fn soft_spl(distance_to_goal: f64, shortest: f64, path: f64) -> f64 {
    if shortest <= 0.0 {
        return 1.0;
    }
    let soft_success = (1.0 - distance_to_goal / shortest).max(0.0);
    soft_success * shortest / path.max(shortest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_values() {
        // Walked 8 m where 5 m would do, and succeeded: 5/8.
        assert!((spl(true, 5.0, 8.0) - 0.625).abs() < 1e-12);
        // Failure scores 0 however short the path.
        assert_eq!(spl(false, 5.0, 5.0), 0.0);
        // A path shorter than ℓ (possible when success starts before the region's edge) caps at 1.
        assert_eq!(spl(true, 5.0, 4.0), 1.0);
        // Ended 2 m short of a 5 m goal after walking 10 m: (1 - 2/5) * 5/10 = 0.3.
        assert!((soft_spl(2.0, 5.0, 10.0) - 0.3).abs() < 1e-12);
        // Ended farther away than the start: soft success clamps to 0.
        assert_eq!(soft_spl(7.0, 5.0, 3.0), 0.0);
        // Reached the region on an optimal path: 1.
        assert!((soft_spl(0.0, 5.0, 5.0) - 1.0).abs() < 1e-12);
    }
}
