//! Habitat's conventions, converted to ours in this one place.
//!
//! Habitat-sim's world frame is y up with the agent facing −z at zero rotation; its yaw is a
//! rotation about +y, counter-clockwise seen from above. Ours is x east, y north, z up with
//! headings counter-clockwise from +x ([`crate::geometry`]). So a Habitat point
//! `(x, y, z)` is our `(x, −z)` on the floor, and a Habitat yaw θ faces our heading θ + 90°.
//!
//! An ObjectNav agent in habitat-lab never sees world poses: it gets `gps` and `compass`
//! relative to the episode's start (`EpisodicGPSSensor`, `EpisodicCompassSensor`), as
//! `float32`. [`GpsCompass`] is exactly that reading, and [`GpsCompass::episode_pose`] turns
//! it into a pose in the *episode frame*: the start at the origin facing +x, +y to the
//! agent's left. The built-in simulator feeds the agent through the same reading, so the
//! agent sees bit-identical numbers from `topvnav eval`, the Python bindings and habitat-lab.

use crate::action::Action;
use crate::geometry::{wrap_angle, Pose, WorldPoint};
use serde::{Deserialize, Serialize};

/// A pose in Habitat-sim's world frame: position `[x, y, z]` (y up) and the yaw about +y,
/// radians (0 faces −z).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HabitatPose {
    /// `[x, y, z]`, metres, y up.
    pub position: [f64; 3],
    /// Rotation about +y, radians, counter-clockwise seen from above; 0 faces −z.
    pub yaw: f64,
}

impl HabitatPose {
    /// The yaw of a unit quaternion `[x, y, z, w]` that rotates about +y only (as
    /// habitat-lab's `start_rotation` and agent rotations do).
    pub fn yaw_of_quaternion(q: [f64; 4]) -> f64 {
        let [_, y, _, w] = q;
        wrap_angle(2.0 * y.atan2(w))
    }

    /// The same pose in our world frame: `(x, −z)`, heading yaw + 90°.
    pub fn to_world(&self) -> Pose {
        let [x, _, z] = self.position;
        Pose::new(WorldPoint::new(x, -z), wrap_angle(self.yaw + std::f64::consts::FRAC_PI_2))
    }

    /// The rotation as Habitat writes it: the quaternion `[x, y, z, w]` of the yaw about
    /// +y, `[0, sin(yaw/2), 0, cos(yaw/2)]`.
    pub fn rotation(&self) -> [f64; 4] {
        [0.0, (self.yaw / 2.0).sin(), 0.0, (self.yaw / 2.0).cos()]
    }

    /// The Habitat pose of a pose of ours, at height `y` (the inverse of [`Self::to_world`]).
    pub fn from_world(pose: Pose, y: f64) -> Self {
        Self {
            position: [pose.position.x, y, -pose.position.y],
            yaw: wrap_angle(pose.heading - std::f64::consts::FRAC_PI_2),
        }
    }
}

/// What habitat-lab's `EpisodicGPSSensor` (2-D) and `EpisodicCompassSensor` report:
/// `gps = [forward, right]` of the start, metres, and `compass` = the turn since the start,
/// radians counter-clockwise, both `float32` as habitat-lab returns them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GpsCompass {
    /// `[forward, right]` displacement from the start in the start's frame, metres.
    pub gps: [f32; 2],
    /// Heading change since the start, radians counter-clockwise, in (−π, π].
    pub compass: f32,
}

/// The episode frame of an episode that started at `start` (our world frame): the start at
/// the origin facing +x, +y to its left. Where the agent's numbers live.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpisodeFrame {
    /// The episode's start pose, world frame.
    pub start: Pose,
}

impl EpisodeFrame {
    /// A world point in the episode frame.
    pub fn from_world(&self, p: WorldPoint) -> WorldPoint {
        let f = self.start.forward();
        let d = p - self.start.position;
        WorldPoint::new(d.dot(f), d.dot(f.perp()))
    }

    /// An episode-frame point in the world frame.
    pub fn to_world(&self, p: WorldPoint) -> WorldPoint {
        let f = self.start.forward();
        self.start.position + f * p.x + f.perp() * p.y
    }
}

impl GpsCompass {
    /// The reading of an agent at `now` (our world frame) in an episode that started at
    /// `start`, computed as habitat-lab 0.3 computes it, operation for operation, so the
    /// agent gets the same `float32` numbers from the built-in simulator as from
    /// habitat-lab over it: the start position rounded to `float32` (habitat-lab's
    /// `EpisodicGPSSensor` does `np.array(start_position, dtype=np.float32)`), the offset
    /// rotated into the start's frame with numpy-quaternion's arithmetic
    /// (`q · v · q⁻¹`), and the compass as `atan2` of the rotated heading vector
    /// (`EpisodicCompassSensor`), which is −π, not +π, at a half turn when the rounding
    /// says so.
    pub fn of(start: Pose, now: Pose) -> Self {
        let s = HabitatPose::from_world(start, 0.0);
        let n = HabitatPose::from_world(now, 0.0);
        let q0 = Quat::from_coeffs(s.rotation());
        // GPS: the offset from the float32 origin, rotated by the start's inverse.
        let origin = s.position.map(|v| f64::from(v as f32));
        let d = [n.position[0] - origin[0], n.position[1] - origin[1], n.position[2] - origin[2]];
        let r = q0.inverse().rotate(d);
        // Compass: the agent's rotation relative to the start, read off its heading vector.
        let rel = Quat::from_coeffs(n.rotation()).inverse().mul(q0);
        let h = rel.rotate([0.0, 0.0, -1.0]);
        Self { gps: [(-r[2]) as f32, r[0] as f32], compass: h[0].atan2(-h[2]) as f32 }
    }

    /// The pose in the episode frame: the start at the origin facing +x, +y to its left.
    pub fn episode_pose(&self) -> Pose {
        Pose::new(WorldPoint::new(f64::from(self.gps[0]), -f64::from(self.gps[1])), f64::from(self.compass))
    }
}

/// A quaternion `w + xi + yj + zk` with numpy-quaternion's arithmetic, operation for
/// operation (its `quaternion_multiply` and `quaternion_inverse`), which habitat-lab's
/// sensors use: the same inputs give the same bits.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Quat {
    w: f64,
    x: f64,
    y: f64,
    z: f64,
}

impl Quat {
    /// From habitat-lab's coefficient order `[x, y, z, w]` (`quaternion_from_coeff`).
    fn from_coeffs([x, y, z, w]: [f64; 4]) -> Self {
        Self { w, x, y, z }
    }

    /// The Hamilton product `self · o`.
    fn mul(self, o: Quat) -> Quat {
        let q = self;
        Quat {
            w: q.w * o.w - q.x * o.x - q.y * o.y - q.z * o.z,
            x: q.w * o.x + q.x * o.w + q.y * o.z - q.z * o.y,
            y: q.w * o.y - q.x * o.z + q.y * o.w + q.z * o.x,
            z: q.w * o.z + q.x * o.y - q.y * o.x + q.z * o.w,
        }
    }

    /// The conjugate over the squared norm.
    fn inverse(self) -> Quat {
        let norm = self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z;
        Quat { w: self.w / norm, x: -self.x / norm, y: -self.y / norm, z: -self.z / norm }
    }

    /// `v` rotated as habitat-lab's `quaternion_rotate_vector` rotates it: the imaginary
    /// part of `(q · v) · q⁻¹`.
    fn rotate(self, v: [f64; 3]) -> [f64; 3] {
        let r = self.mul(Quat { w: 0.0, x: v[0], y: v[1], z: v[2] }).mul(self.inverse());
        [r.x, r.y, r.z]
    }
}

/// How a depth image's numbers encode metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DepthEncoding {
    /// Metres along the optical axis.
    #[default]
    Metres,
    /// habitat-lab's `normalize_depth: True`: `(d − min) / (max − min)`, in [0, 1].
    Normalized,
}

impl DepthEncoding {
    /// Metres for one encoded value of a sensor ranging `min..max` metres.
    pub fn decode(self, value: f32, min: f32, max: f32) -> f32 {
        match self {
            DepthEncoding::Metres => value,
            DepthEncoding::Normalized => min + value.clamp(0.0, 1.0) * (max - min),
        }
    }

    /// The encoded value of `metres` (the inverse of [`Self::decode`] inside the range).
    pub fn encode(self, metres: f32, min: f32, max: f32) -> f32 {
        match self {
            DepthEncoding::Metres => metres,
            DepthEncoding::Normalized => ((metres - min) / (max - min)).clamp(0.0, 1.0),
        }
    }

    /// Every value of a depth image clipped to `min..max` metres (habitat-lab's depth sensor
    /// clips before it encodes) and encoded, in place, in one pass that the compiler
    /// vectorises (a frame is 307,200 values; called value by value from another crate,
    /// the encoding cost five times as much).
    pub fn encode_clipped(self, values: &mut [f32], min: f32, max: f32) {
        values.iter_mut().for_each(|v| *v = self.encode(v.clamp(min, max), min, max));
    }

    /// Metres for every value of an encoded depth image (a value that is not finite reads
    /// as `max`: no return), in one pass that the compiler vectorises: the encoding is
    /// chosen once outside the loop, and the function is compiled here once (never inlined
    /// into a caller, where the loop was found compiled value by value, 2–3 times slower).
    #[inline(never)]
    pub fn decode_all(self, values: &[f32], min: f32, max: f32) -> Vec<f32> {
        let span = max - min;
        match self {
            DepthEncoding::Metres => values.iter().map(|&v| if v.is_finite() { v } else { max }).collect(),
            DepthEncoding::Normalized => {
                values.iter().map(|&v| if v.is_finite() { min + v.clamp(0.0, 1.0) * span } else { max }).collect()
            }
        }
    }
}

/// The camera's tilt after `action` from `pitch`, radians: look_up and look_down tilt by
/// `tilt_deg`, clamped to ±`max_tilt_deg`; other actions keep it. Habitat reports no tilt,
/// so an agent fed by habitat-lab tracks it with this, the same rule the simulator applies.
pub fn tilt_after(pitch: f64, action: Action, tilt_deg: f64, max_tilt_deg: f64) -> f64 {
    let sign = match action {
        Action::LookUp => 1.0,
        Action::LookDown => -1.0,
        _ => return pitch,
    };
    let max = max_tilt_deg.to_radians();
    (pitch + sign * tilt_deg.to_radians()).clamp(-max, max)
}

/// The action of a habitat-lab ObjectNav action index (0 stop, 1 move_forward, 2 turn_left,
/// 3 turn_right, 4 look_up, 5 look_down), or `None` for any other number.
pub fn action_of_index(index: i64) -> Option<Action> {
    usize::try_from(index).ok().and_then(|i| Action::ALL.get(i).copied())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() < tol
    }

    #[test]
    fn habitat_yaws_face_the_headings_computed_by_hand() {
        // yaw 0 faces −z = north; +90° (CCW) faces −x = west; 180° faces +z = south;
        // −90° faces +x = east; 45° faces north-west.
        for (yaw_deg, heading_deg) in [(0.0, 90.0), (90.0, 180.0), (180.0, -90.0), (-90.0, 0.0), (45.0, 135.0)] {
            let p = HabitatPose { position: [1.5, 0.2, -3.0], yaw: f64::to_radians(yaw_deg) };
            let w = p.to_world();
            assert!(close(w.position.x, 1.5, 1e-12) && close(w.position.y, 3.0, 1e-12), "{w:?}");
            assert!(close(wrap_angle(w.heading - f64::to_radians(heading_deg)), 0.0, 1e-12), "yaw {yaw_deg}: {w:?}");
            // Habitat's own facing vector R_y(θ)·(0, 0, −1) = (−sin θ, 0, −cos θ) is ours (x, −z).
            let (s, c) = p.yaw.sin_cos();
            let f = w.forward();
            assert!(close(f.x, -s, 1e-12) && close(f.y, c, 1e-12));
            let back = HabitatPose::from_world(w, 0.2);
            assert!(close(back.position[2], -3.0, 1e-12) && close(wrap_angle(back.yaw - p.yaw), 0.0, 1e-12));
        }
        // A quaternion about +y by 90°: [0, sin 45°, 0, cos 45°].
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(close(HabitatPose::yaw_of_quaternion([0.0, h, 0.0, h]), FRAC_PI_2, 1e-12));
        assert!(close(HabitatPose::yaw_of_quaternion([0.0, 1.0, 0.0, 0.0]).abs(), PI, 1e-12));
    }

    #[test]
    fn gps_and_compass_read_as_habitat_lab_computes_them() {
        let near = |r: GpsCompass, gps: [f64; 2], compass: f64| {
            close(f64::from(r.gps[0]), gps[0], 1e-6)
                && close(f64::from(r.gps[1]), gps[1], 1e-6)
                && close(f64::from(r.compass), compass, 1e-6)
        };
        // Start at (2, 1) facing north. One metre north and two east of it, turned to face
        // west: forward 1, right 2, compass +90°.
        let start = Pose::new(WorldPoint::new(2.0, 1.0), FRAC_PI_2);
        let r = GpsCompass::of(start, Pose::new(WorldPoint::new(4.0, 2.0), PI));
        assert!(near(r, [1.0, 2.0], FRAC_PI_2), "{r:?}");
        let e = r.episode_pose();
        assert!(close(e.position.x, 1.0, 1e-6) && close(e.position.y, -2.0, 1e-6));
        // Start facing east, agent 3 m behind it facing south-east: forward −3, right 0, −45°.
        let start = Pose::new(WorldPoint::new(0.0, 0.0), 0.0);
        let r = GpsCompass::of(start, Pose::new(WorldPoint::new(-3.0, 0.0), -PI / 4.0));
        assert!(near(r, [-3.0, 0.0], -PI / 4.0), "{r:?}");
        // Compass wraps: start facing 170°, now −170° is a 20° left turn.
        let start = Pose::new(WorldPoint::new(0.0, 0.0), f64::to_radians(170.0));
        let r = GpsCompass::of(start, Pose::new(WorldPoint::new(0.0, 0.0), f64::to_radians(-170.0)));
        assert!(close(f64::from(r.compass), f64::to_radians(20.0), 1e-6), "{}", r.compass);
        // A half turn reads ±π: habitat-lab's atan2 picks the sign from rounding, and so do we.
        let r = GpsCompass::of(start, Pose::new(WorldPoint::new(0.0, 0.0), f64::to_radians(-10.0)));
        assert_eq!(r.compass.abs(), std::f32::consts::PI, "{}", r.compass);
        // At the start habitat-lab reads the float32 rounding of the start position, not 0:
        // at (0.1, 0.2) facing east (Habitat [0.1, 0, −0.2]) the origin rounds to
        // 0.10000000149011612 and −0.20000000298023224, so forward (east, +x) reads
        // 0.1 − 0.10000000149… = −1.49e-9 and right (south, +z) −0.2 + 0.20000000298… = 2.98e-9.
        let start = Pose::new(WorldPoint::new(0.1, 0.2), 0.0);
        let r = GpsCompass::of(start, start);
        let (fx, fz) = (0.1 - f64::from(0.1f32), -0.2 - f64::from(-0.2f32));
        assert!(close(fx, -1.4901161e-9, 1e-15) && close(fz, 2.9802322e-9, 1e-15));
        assert!(close(f64::from(r.gps[0]), fx, 1e-15) && close(f64::from(r.gps[1]), fz, 1e-15), "{r:?}");
        assert_eq!(r.compass, 0.0);
        // Where the start is exact in float32 the start reads exactly zero.
        let start = Pose::new(WorldPoint::new(2.5, -1.25), FRAC_PI_2);
        let r = GpsCompass::of(start, start);
        assert_eq!((r.gps, r.compass), ([0.0, 0.0], 0.0));
        // The episode frame and back: start (2, 1) facing north; (4, 2) is 1 ahead, 2 right.
        let frame = EpisodeFrame { start: Pose::new(WorldPoint::new(2.0, 1.0), FRAC_PI_2) };
        let e = frame.from_world(WorldPoint::new(4.0, 2.0));
        assert!(close(e.x, 1.0, 1e-12) && close(e.y, -2.0, 1e-12), "{e:?}");
        let w = frame.to_world(e);
        assert!(close(w.x, 4.0, 1e-12) && close(w.y, 2.0, 1e-12), "{w:?}");
    }

    #[test]
    fn whole_images_encode_and_decode_as_their_values_do() {
        // Values below, inside and above a 0.5–5 m range (and one of each end exactly), and
        // encoded values outside [0, 1], not finite, or in between.
        let metres: Vec<f32> = (0..2000).map(|k| -0.3 + k as f32 * 0.00313).chain([0.5, 5.0]).collect();
        let (lo, hi) = (0.5f32, 5.0f32);
        for enc in [DepthEncoding::Normalized, DepthEncoding::Metres] {
            let mut all = metres.clone();
            enc.encode_clipped(&mut all, lo, hi);
            for (&m, &e) in metres.iter().zip(&all) {
                assert_eq!(e.to_bits(), enc.encode(m.clamp(lo, hi), lo, hi).to_bits(), "{enc:?} {m}");
            }
            let encoded: Vec<f32> = all.iter().copied().chain([f32::NAN, f32::INFINITY, -0.25, 1.5, 0.3]).collect();
            let decoded = enc.decode_all(&encoded, lo, hi);
            for (&v, &d) in encoded.iter().zip(&decoded) {
                let want = if v.is_finite() { enc.decode(v, lo, hi) } else { hi };
                assert_eq!(d.to_bits(), want.to_bits(), "{enc:?} {v}");
            }
        }
        // habitat-lab's normalisation of 2.75 m in 0.5–5 m is 0.5, and back.
        let mut v = [2.75f32];
        DepthEncoding::Normalized.encode_clipped(&mut v, lo, hi);
        assert_eq!(v[0], 0.5);
        assert_eq!(DepthEncoding::Normalized.decode_all(&v, lo, hi), vec![2.75]);
    }

    #[test]
    fn depth_encodings_round_trip_and_actions_have_habitat_indices() {
        let n = DepthEncoding::Normalized;
        assert_eq!(n.encode(0.5, 0.5, 5.0), 0.0);
        assert_eq!(n.encode(5.0, 0.5, 5.0), 1.0);
        assert!(close(f64::from(n.decode(0.5, 0.5, 5.0)), 2.75, 1e-6));
        assert_eq!(DepthEncoding::Metres.decode(3.25, 0.5, 5.0), 3.25);
        assert_eq!(action_of_index(0), Some(Action::Stop));
        assert_eq!(action_of_index(3), Some(Action::TurnRight));
        assert_eq!(action_of_index(5), Some(Action::LookDown));
        assert_eq!(action_of_index(6), None);
        assert_eq!(action_of_index(-1), None);
        // Two looks up from level reach the 60° limit; a third stays there.
        let mut p = 0.0;
        for _ in 0..3 {
            p = tilt_after(p, Action::LookUp, 30.0, 60.0);
        }
        assert!(close(p, PI / 3.0, 1e-12));
        assert_eq!(tilt_after(p, Action::MoveForward, 30.0, 60.0), p);
        assert!(close(tilt_after(0.0, Action::LookDown, 30.0, 60.0), -PI / 6.0, 1e-12));
    }
}
