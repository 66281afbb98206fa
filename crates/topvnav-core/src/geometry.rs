//! World geometry: points in metres in the world frame, and agent poses.
//!
//! The world frame is right-handed with x east, y north and z up. Headings are
//! radians counter-clockwise from +x. Everything here is in metres; grid cells and
//! pixels have their own types in the crates that own those grids, so a pixel never
//! passes for a metre.

use serde::{Deserialize, Serialize};
use std::ops::{Add, Mul, Sub};

/// A point (or a displacement) on the floor plane, in metres, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct WorldPoint {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
}

impl WorldPoint {
    /// A point from its east and north coordinates in metres.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// The unit vector pointing along `heading` (radians counter-clockwise from +x).
    pub fn from_heading(heading: f64) -> Self {
        Self::new(heading.cos(), heading.sin())
    }

    /// Euclidean length of this point seen as a vector from the origin. A square root of
    /// the sum of squares (one instruction) rather than `f64::hypot` (a libm call guarding
    /// against overflow beyond 1e154 m, which no house reaches): distances are measured
    /// millions of times a decision.
    #[inline]
    pub fn norm(self) -> f64 {
        (self.x * self.x + self.y * self.y).sqrt()
    }

    /// Euclidean distance to `other`, metres.
    #[inline]
    pub fn distance(self, other: Self) -> f64 {
        (self - other).norm()
    }

    /// Dot product.
    pub fn dot(self, other: Self) -> f64 {
        self.x * other.x + self.y * other.y
    }

    /// The z component of the 3D cross product (positive when `other` is counter-clockwise).
    pub fn cross(self, other: Self) -> f64 {
        self.x * other.y - self.y * other.x
    }

    /// This vector turned 90° counter-clockwise.
    pub fn perp(self) -> Self {
        Self::new(-self.y, self.x)
    }

    /// Whether both coordinates are finite numbers.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for WorldPoint {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y)
    }
}

impl Sub for WorldPoint {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y)
    }
}

impl Mul<f64> for WorldPoint {
    type Output = Self;
    fn mul(self, k: f64) -> Self {
        Self::new(self.x * k, self.y * k)
    }
}

impl From<[f64; 2]> for WorldPoint {
    fn from(a: [f64; 2]) -> Self {
        Self::new(a[0], a[1])
    }
}

impl From<WorldPoint> for [f64; 2] {
    fn from(p: WorldPoint) -> Self {
        [p.x, p.y]
    }
}

/// Where the agent stands and which way it faces, on the floor plane.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position of the agent's centre, metres, world frame.
    pub position: WorldPoint,
    /// Radians counter-clockwise from +x.
    pub heading: f64,
}

impl Pose {
    /// A pose from a position and a heading in radians.
    pub const fn new(position: WorldPoint, heading: f64) -> Self {
        Self { position, heading }
    }

    /// The unit vector the agent faces.
    pub fn forward(&self) -> WorldPoint {
        WorldPoint::from_heading(self.heading)
    }
}

/// `angle` wrapped into (-π, π].
pub fn wrap_angle(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let a = angle.rem_euclid(TAU);
    if a > PI {
        a - TAU
    } else {
        a
    }
}

/// ⌊x⌋, bit for bit what `f64::floor` gives (but for the sign of a zero), without the libm
/// call that `floor` becomes on a baseline x86-64 target (no SSE4.1 rounding instruction):
/// the per-pixel and per-point paths (map cells, the room raster, floor tiles) call it
/// hundreds of thousands of times a frame.
#[inline]
pub fn floor(x: f64) -> f64 {
    // Below 2⁵² every magnitude fits an i64; at and above it every f64 is an integer, and
    // NaN and the infinities keep `f64::floor`'s answer.
    if x.abs() < 4_503_599_627_370_496.0 {
        let t = (x as i64) as f64;
        if t > x {
            t - 1.0
        } else {
            t
        }
    } else {
        x.floor()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_is_f64_floor() {
        let xs =
            [0.0, 0.5, 1.0, 1.5, -0.5, -1.0, -1.5, -2.000_000_1, 2.999_999_9, 1e15 + 0.5, -1e15 - 0.5, 4.6e15, -9e18];
        for x in xs {
            assert_eq!(floor(x), x.floor(), "{x}");
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(floor(x).to_bits(), x.floor().to_bits(), "{x}");
        }
        let mut rng = crate::Rng::new(7);
        for _ in 0..100_000 {
            let x = (rng.next_f64() - 0.5) * 2000.0;
            assert_eq!(floor(x), x.floor(), "{x}");
        }
    }
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_stays_in_half_open_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI + 0.25) - 0.25).abs() < 1e-12);
    }

    #[test]
    fn points_serialise_as_pairs() {
        let p = WorldPoint::new(7.0, 9.5);
        assert_eq!(serde_json::to_string(&p).unwrap(), "[7.0,9.5]");
        let q: WorldPoint = serde_json::from_str("[1.5, -2]").unwrap();
        assert_eq!(q, WorldPoint::new(1.5, -2.0));
        assert_eq!(WorldPoint::new(3.0, 4.0).norm(), 5.0);
        assert_eq!(WorldPoint::new(1.0, 0.0).cross(WorldPoint::new(0.0, 1.0)), 1.0);
    }
}
