//! Manhattan alignment: the direction of the walls, read off one depth frame, so the map's
//! grid can be laid parallel to them.
//!
//! An agent that knows only its pose relative to the episode's start (as in Habitat)
//! would otherwise draw its map in a frame turned by an arbitrary angle against the house.
//! Walls at 20° to a 5 cm grid come out as staircases, doors look narrower than they are,
//! and the planner squeezes through fewer of them. Most houses are built at right angles,
//! so one angle modulo 90° describes all their walls; the agent turns its frame by that
//! angle before it maps anything ([`crate::acting::agent::Agent`]).
//!
//! The estimate uses the rows near the horizon of a level camera: there a wall's pixels lie
//! at camera height, their depths trace the wall's line on the floor plane, and the chords
//! between nearby points on one straight surface give its direction. Chords vote, weighted
//! by length, in a histogram of angles modulo 90°; the peak is refined by a circular mean.

use crate::geometry::{wrap_angle, Pose};
use crate::perception::observation::Observation;
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// Settings of the wall-direction estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AlignmentConfig {
    /// Image rows used, counted upwards from the horizon row in steps of `row_step`.
    pub rows: u32,
    /// Pixels between the rows used.
    pub row_step: u32,
    /// Columns between the two ends of a chord.
    pub chord_columns: u32,
    /// Longest chord accepted, metres (longer ones span a depth jump).
    pub max_chord: f64,
    /// Fewest metres of straight surface the peak needs before the angle is believed.
    pub min_support: f64,
    /// Share of all chord length the peak needs (a cluttered view has no clear peak).
    pub min_share: f64,
}

impl Default for AlignmentConfig {
    fn default() -> Self {
        Self { rows: 5, row_step: 12, chord_columns: 8, max_chord: 0.4, min_support: 1.0, min_share: 0.35 }
    }
}

/// Histogram bins over one quarter turn.
const BINS: usize = 180;

/// The walls' direction in the frame of `camera_pose` (whose heading the camera faces),
/// radians in (−45°, 45°]; `None` when the frame shows too little straight surface or the
/// camera is tilted.
pub fn wall_direction(obs: &Observation, camera_pose: Pose, cfg: &AlignmentConfig) -> Option<f64> {
    if obs.camera.pitch.abs() > 1e-6 {
        return None;
    }
    let k = &obs.intrinsics;
    let depth = &obs.depth;
    if depth.width != k.width || depth.height != k.height || k.width < 2 * cfg.chord_columns {
        return None;
    }
    let valid = |d: f32| d.is_finite() && d > depth.min + 0.02 && d < depth.max - 0.02;
    // Chords as (angle in [0, 90°) in the camera frame, length).
    let mut chords: Vec<(f64, f64)> = Vec::new();
    let horizon = k.height / 2;
    let half = cfg.chord_columns / 2;
    for r in 0..cfg.rows {
        let Some(v) = horizon.checked_sub(r * cfg.row_step) else { break };
        // Camera-frame floor point (forward, left) of column u.
        let point = |u: u32| {
            let d = depth.get(u, v);
            valid(d).then(|| {
                let (a, _) = k.ray(u, v);
                (f64::from(d), -a * f64::from(d))
            })
        };
        let mut u = 0;
        while u + cfg.chord_columns < k.width {
            if let (Some(p), Some(m), Some(q)) = (point(u), point(u + half), point(u + cfg.chord_columns)) {
                let (dx, dy) = (q.0 - p.0, q.1 - p.1);
                let len = dx.hypot(dy);
                // The midpoint must lie on the chord: one flat surface, not a corner.
                let off = ((m.0 - p.0) * dy - (m.1 - p.1) * dx).abs() / len.max(1e-9);
                if len > 1e-3 && len < cfg.max_chord && off < 0.01 + 0.02 * len {
                    chords.push((dy.atan2(dx).rem_euclid(FRAC_PI_2), len));
                }
            }
            u += half;
        }
    }
    let total: f64 = chords.iter().map(|c| c.1).sum();
    if total < cfg.min_support {
        return None;
    }
    let bin_of = |a: f64| ((a / FRAC_PI_2 * BINS as f64) as usize).min(BINS - 1);
    let mut hist = [0.0f64; BINS];
    for &(a, w) in &chords {
        hist[bin_of(a)] += w;
    }
    // Peak of the histogram smoothed over ±2 bins (±1°), circularly.
    let window = |b: usize| (0..5).map(|i| hist[(b + BINS + i - 2) % BINS]).sum::<f64>();
    let peak = (0..BINS).max_by(|&a, &b| window(a).total_cmp(&window(b)))?;
    let peak_angle = (peak as f64 + 0.5) / BINS as f64 * FRAC_PI_2;
    // Circular mean of the chords within ±2° of the peak, on the 4θ circle.
    let (mut s, mut c, mut support) = (0.0, 0.0, 0.0);
    for &(a, w) in &chords {
        let d = wrap_angle(4.0 * (a - peak_angle)) / 4.0;
        if d.abs() <= 2f64.to_radians() {
            let t = 4.0 * a;
            s += w * t.sin();
            c += w * t.cos();
            support += w;
        }
    }
    if support < cfg.min_support || support < cfg.min_share * total {
        return None;
    }
    let in_camera = s.atan2(c) / 4.0;
    Some(quarter_turn_residue(in_camera + camera_pose.heading))
}

/// `angle` modulo 90°, in (−45°, 45°].
pub fn quarter_turn_residue(angle: f64) -> f64 {
    let q = FRAC_PI_2;
    let r = (angle + q / 2.0).rem_euclid(q) - q / 2.0;
    if r <= -q / 2.0 + 1e-12 {
        r + q
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::WorldPoint;
    use crate::perception::observation::{CameraPose, DepthImage, Intrinsics, RgbImage};

    /// A level camera facing `heading` before one straight wall whose floor line passes 2.5 m
    /// ahead, its normal at `wall_deg` to the camera's axis (so the wall runs at
    /// `wall_deg` + 90°); planar depth computed exactly per pixel.
    fn wall_frame(wall_deg: f64, heading: f64) -> Observation<'static> {
        let k = Intrinsics::habitat_objectnav();
        let (s, c) = wall_deg.to_radians().sin_cos();
        let n = (c, s); // the wall's normal in the camera's (forward, left) frame
        let offset = n.0 * 2.5;
        let mut data = Vec::with_capacity(k.pixels());
        for v in 0..k.height {
            for u in 0..k.width {
                let (a, _) = k.ray(u, v);
                let denom = n.0 - n.1 * a;
                let t = if denom.abs() > 1e-9 { offset / denom } else { -1.0 };
                data.push(if t > 0.0 { t.clamp(0.5, 5.0) as f32 } else { 5.0 });
            }
        }
        let camera = CameraPose { pose: Pose::new(WorldPoint::new(1.0, 2.0), heading), height: 0.88, pitch: 0.0 };
        Observation {
            rgb: RgbImage::new(k.width, k.height),
            depth: DepthImage { width: k.width, height: k.height, data: data.into(), min: 0.5, max: 5.0 },
            semantic: None,
            camera,
            intrinsics: k,
        }
    }

    #[test]
    fn a_synthetic_wall_is_found_at_its_angle() {
        let heading = 0.3;
        for wall in [0.0, 10.0, 27.0, 40.0, -33.0] {
            let obs = wall_frame(wall, heading);
            let got = wall_direction(&obs, obs.camera.pose, &AlignmentConfig::default())
                .unwrap_or_else(|| panic!("wall at {wall}° not found"));
            let want = quarter_turn_residue(f64::to_radians(wall) + heading);
            let err = quarter_turn_residue(got - want).to_degrees();
            assert!(err.abs() < 0.2, "wall at {wall}°: found {:.3}°, want {:.3}°", got.to_degrees(), want.to_degrees());
        }
        // Nothing in range: no estimate. A tilted camera: no estimate.
        let mut empty = wall_frame(0.0, 0.0);
        empty.depth.data.to_mut().iter_mut().for_each(|d| *d = 5.0);
        assert_eq!(wall_direction(&empty, empty.camera.pose, &AlignmentConfig::default()), None);
        let mut tilted = wall_frame(10.0, 0.0);
        tilted.camera.pitch = 0.5;
        assert_eq!(wall_direction(&tilted, tilted.camera.pose, &AlignmentConfig::default()), None);
    }

    #[test]
    fn residues_fold_into_a_quarter_turn() {
        for (a, r) in [(0.0, 0.0), (30.0, 30.0), (60.0, -30.0), (100.0, 10.0), (-100.0, -10.0), (45.0, 45.0)] {
            let got = quarter_turn_residue(f64::to_radians(a)).to_degrees();
            assert!((got - r).abs() < 1e-9, "{a}° → {got}°, want {r}°");
        }
    }
}
