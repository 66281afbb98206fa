//! Plane geometry the simulator is built from: oriented rectangles (the footprint of
//! every wall piece and furniture box), polygons (room footprints) and axis-aligned
//! bounding boxes for the spatial index.

use topvnav_core::WorldPoint;

/// An axis-aligned box on the floor plane, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower-left corner.
    pub min: WorldPoint,
    /// Upper-right corner.
    pub max: WorldPoint,
}

impl Aabb {
    /// The empty box (union identity).
    pub const EMPTY: Aabb = Aabb {
        min: WorldPoint::new(f64::INFINITY, f64::INFINITY),
        max: WorldPoint::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    };

    /// The smallest box containing all `points`.
    pub fn of_points(points: impl IntoIterator<Item = WorldPoint>) -> Self {
        points.into_iter().fold(Self::EMPTY, |b, p| b.including(p))
    }

    /// This box grown to contain `p`.
    pub fn including(self, p: WorldPoint) -> Self {
        Aabb {
            min: WorldPoint::new(self.min.x.min(p.x), self.min.y.min(p.y)),
            max: WorldPoint::new(self.max.x.max(p.x), self.max.y.max(p.y)),
        }
    }

    /// The union of two boxes.
    pub fn union(self, o: Aabb) -> Self {
        self.including(o.min).including(o.max)
    }

    /// The box grown by `m` metres on every side.
    pub fn grown(self, m: f64) -> Self {
        Aabb {
            min: WorldPoint::new(self.min.x - m, self.min.y - m),
            max: WorldPoint::new(self.max.x + m, self.max.y + m),
        }
    }

    /// Centre point.
    pub fn center(&self) -> WorldPoint {
        (self.min + self.max) * 0.5
    }

    /// Width and height.
    pub fn size(&self) -> WorldPoint {
        self.max - self.min
    }

    /// Euclidean distance from `p` to the box (0 inside).
    pub fn distance(&self, p: WorldPoint) -> f64 {
        let dx = (self.min.x - p.x).max(p.x - self.max.x).max(0.0);
        let dy = (self.min.y - p.y).max(p.y - self.max.y).max(0.0);
        dx.hypot(dy)
    }

    /// Whether `p` lies in the box (edges included).
    pub fn contains(&self, p: WorldPoint) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Entry and exit parameters of the ray `o + s·d` (with `inv` = 1/d per axis), if it
    /// crosses the box for some `s` in `[0, s_max]`.
    #[inline]
    pub fn ray_hit(&self, o: WorldPoint, inv: WorldPoint, s_max: f64) -> Option<(f64, f64)> {
        let tx0 = (self.min.x - o.x) * inv.x;
        let tx1 = (self.max.x - o.x) * inv.x;
        let ty0 = (self.min.y - o.y) * inv.y;
        let ty1 = (self.max.y - o.y) * inv.y;
        let t0 = tx0.min(tx1).max(ty0.min(ty1)).max(0.0);
        let t1 = tx0.max(tx1).min(ty0.max(ty1)).min(s_max);
        // NaN (a zero direction component with the origin on the slab's edge) fails both tests.
        (t0 <= t1).then_some((t0, t1))
    }
}

/// A rectangle of any orientation: the footprint of a furniture box or a wall piece.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedRect {
    /// Centre, metres.
    pub center: WorldPoint,
    /// Half the size along the rectangle's own u (first) and v (second) axes.
    pub half: (f64, f64),
    /// Unit vector of the u axis; v is u turned 90° counter-clockwise.
    pub axis: WorldPoint,
}

impl OrientedRect {
    /// A rectangle from its centre, full size along u and v, and the yaw of u (radians).
    pub fn new(center: WorldPoint, size: (f64, f64), yaw: f64) -> Self {
        Self { center, half: (size.0 / 2.0, size.1 / 2.0), axis: WorldPoint::from_heading(yaw) }
    }

    /// The rectangle covering the segment `a`–`b` with the given thickness, extended by
    /// `extend` metres past both ends (walls are extended by half their thickness so
    /// corners close).
    pub fn from_segment(a: WorldPoint, b: WorldPoint, thickness: f64, extend: f64) -> Self {
        let d = b - a;
        let len = d.norm();
        Self { center: (a + b) * 0.5, half: (len / 2.0 + extend, thickness / 2.0), axis: d * (1.0 / len) }
    }

    /// `p` in the rectangle's own frame (u, v), metres from the centre.
    #[inline]
    pub fn to_local(&self, p: WorldPoint) -> WorldPoint {
        let d = p - self.center;
        WorldPoint::new(d.dot(self.axis), d.dot(self.axis.perp()))
    }

    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [WorldPoint; 4] {
        let u = self.axis * self.half.0;
        let v = self.axis.perp() * self.half.1;
        [self.center - u - v, self.center + u - v, self.center + u + v, self.center - u + v]
    }

    /// Bounding box.
    pub fn aabb(&self) -> Aabb {
        Aabb::of_points(self.corners())
    }

    /// Whether `p` lies inside (edges included).
    pub fn contains(&self, p: WorldPoint) -> bool {
        let l = self.to_local(p);
        l.x.abs() <= self.half.0 && l.y.abs() <= self.half.1
    }

    /// Euclidean distance from `p` to the rectangle (0 inside).
    pub fn distance(&self, p: WorldPoint) -> f64 {
        let l = self.to_local(p);
        let dx = (l.x.abs() - self.half.0).max(0.0);
        let dy = (l.y.abs() - self.half.1).max(0.0);
        dx.hypot(dy)
    }

    /// The point of the rectangle nearest to `p` (`p` itself when inside).
    pub fn nearest_point(&self, p: WorldPoint) -> WorldPoint {
        let l = self.to_local(p);
        let u = l.x.clamp(-self.half.0, self.half.0);
        let v = l.y.clamp(-self.half.1, self.half.1);
        self.center + self.axis * u + self.axis.perp() * v
    }

    /// Points along the outline, at most `spacing` metres apart, corners included.
    pub fn outline(&self, spacing: f64) -> impl Iterator<Item = WorldPoint> {
        let c = self.corners();
        let spacing = spacing.max(1e-3);
        (0..4).flat_map(move |k| {
            let (a, b) = (c[k], c[(k + 1) % 4]);
            let n = (a.distance(b) / spacing).ceil().max(1.0) as usize;
            (0..n).map(move |i| a + (b - a) * (i as f64 / n as f64))
        })
    }

    /// Whether two rectangles overlap (separating-axis test; touching counts as apart).
    pub fn overlaps(&self, o: &OrientedRect) -> bool {
        let axes = [self.axis, self.axis.perp(), o.axis, o.axis.perp()];
        let (ca, cb) = (self.corners(), o.corners());
        axes.iter().all(|ax| {
            let (a0, a1) = project(&ca, *ax);
            let (b0, b1) = project(&cb, *ax);
            a0 < b1 - 1e-9 && b0 < a1 - 1e-9
        })
    }

    /// Where the ray `o + s·d` enters and leaves the rectangle: `(s_in, s_out, n_in)` with
    /// `n_in` the outward unit normal of the side it enters through (the origin may be
    /// inside, then `s_in < 0`). `None` when it misses or the rectangle lies behind.
    #[inline]
    pub fn ray_interval(&self, o: WorldPoint, d: WorldPoint) -> Option<(f64, f64, WorldPoint)> {
        self.ray_interval_from(self.to_local(o), d)
    }

    /// [`OrientedRect::ray_interval`] from an origin already in the rectangle's frame,
    /// `l = self.to_local(o)`: many rays from one origin pay for the change of frame once.
    #[inline]
    pub fn ray_interval_from(&self, l: WorldPoint, d: WorldPoint) -> Option<(f64, f64, WorldPoint)> {
        let v = self.axis.perp();
        let dl = WorldPoint::new(d.dot(self.axis), d.dot(v));
        let (mut s_in, mut s_out) = (f64::NEG_INFINITY, f64::INFINITY);
        let mut n_in = self.axis;
        for (k, (oc, dc, h)) in [(l.x, dl.x, self.half.0), (l.y, dl.y, self.half.1)].into_iter().enumerate() {
            let ax = if k == 0 { self.axis } else { v };
            if dc.abs() < 1e-12 {
                if oc.abs() > h {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / dc;
            let (t0, t1) = ((-h - oc) * inv, (h - oc) * inv);
            let (near, far, n) = if t0 < t1 { (t0, t1, ax * -1.0) } else { (t1, t0, ax) };
            if near > s_in {
                s_in = near;
                n_in = n;
            }
            s_out = s_out.min(far);
        }
        (s_in <= s_out && s_out > 0.0).then_some((s_in, s_out, n_in))
    }
}

fn project(points: &[WorldPoint; 4], axis: WorldPoint) -> (f64, f64) {
    points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        let t = p.dot(axis);
        (lo.min(t), hi.max(t))
    })
}

/// Twice the signed area of a polygon (positive when counter-clockwise).
pub fn signed_area2(poly: &[WorldPoint]) -> f64 {
    (0..poly.len()).map(|i| poly[i].cross(poly[(i + 1) % poly.len()])).sum()
}

/// Area-weighted centroid of a simple polygon.
pub fn polygon_centroid(poly: &[WorldPoint]) -> WorldPoint {
    let a2 = signed_area2(poly);
    if a2.abs() < 1e-12 {
        return poly.iter().fold(WorldPoint::default(), |s, p| s + *p) * (1.0 / poly.len().max(1) as f64);
    }
    let mut c = WorldPoint::default();
    for i in 0..poly.len() {
        let (p, q) = (poly[i], poly[(i + 1) % poly.len()]);
        c = c + (p + q) * p.cross(q);
    }
    c * (1.0 / (3.0 * a2))
}

/// Even–odd point-in-polygon test.
pub fn polygon_contains(poly: &[WorldPoint], p: WorldPoint) -> bool {
    let mut inside = false;
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + n - 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
    }
    inside
}

/// Distance from `p` to the infinite line through `a` and `b` (`a ≠ b`).
pub fn line_distance(p: WorldPoint, a: WorldPoint, b: WorldPoint) -> f64 {
    let d = b - a;
    ((p - a).x * d.y - (p - a).y * d.x).abs() / d.norm()
}

/// Distance from `p` to the segment `a`–`b`.
pub fn segment_distance(p: WorldPoint, a: WorldPoint, b: WorldPoint) -> f64 {
    let d = b - a;
    let len2 = d.dot(d);
    let t = if len2 > 0.0 { ((p - a).dot(d) / len2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + d * t)
}

/// Whether closed segments `a`–`b` and `c`–`d` share a point.
pub fn segments_intersect(a: WorldPoint, b: WorldPoint, c: WorldPoint, d: WorldPoint) -> bool {
    let o = |p: WorldPoint, q: WorldPoint, r: WorldPoint| {
        let v = (q - p).cross(r - p);
        if v.abs() < 1e-12 {
            0
        } else if v > 0.0 {
            1
        } else {
            -1
        }
    };
    let on = |p: WorldPoint, q: WorldPoint, r: WorldPoint| {
        r.x >= p.x.min(q.x) - 1e-12
            && r.x <= p.x.max(q.x) + 1e-12
            && r.y >= p.y.min(q.y) - 1e-12
            && r.y <= p.y.max(q.y) + 1e-12
    };
    let (o1, o2, o3, o4) = (o(a, b, c), o(a, b, d), o(c, d, a), o(c, d, b));
    if o1 != o2 && o3 != o4 && o1 != 0 && o2 != 0 && o3 != 0 && o4 != 0 {
        return true;
    }
    (o1 == 0 && on(a, b, c)) || (o2 == 0 && on(a, b, d)) || (o3 == 0 && on(c, d, a)) || (o4 == 0 && on(c, d, b))
}

/// The first pair of edges `(i, j)` of a closed polygon that touch although they are not
/// neighbours, or neighbours that fold back onto each other; `None` for a simple polygon.
pub fn self_intersection(poly: &[WorldPoint]) -> Option<(usize, usize)> {
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        for j in i + 1..n {
            let (c, d) = (poly[j], poly[(j + 1) % n]);
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if adjacent {
                // Neighbours share one vertex; they are bad only if they overlap along a line.
                let shared = if j == i + 1 { b } else { a };
                let (p, q) = if j == i + 1 { (a, d) } else { (b, c) };
                let (u, v) = (p - shared, q - shared);
                if u.cross(v).abs() < 1e-12 && u.dot(v) > 0.0 {
                    return Some((i, j));
                }
            } else if segments_intersect(a, b, c, d) {
                return Some((i, j));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> WorldPoint {
        WorldPoint::new(x, y)
    }

    #[test]
    fn oriented_rect_distance_and_ray() {
        let r = OrientedRect::new(p(0.0, 0.0), (2.0, 1.0), std::f64::consts::FRAC_PI_2);
        // Rotated 90°: 1 m wide in x, 2 m tall in y.
        assert!(r.contains(p(0.4, 0.9)));
        assert!(!r.contains(p(0.6, 0.0)));
        assert!((r.distance(p(2.5, 0.0)) - 2.0).abs() < 1e-12);
        let (s_in, s_out, n) = r.ray_interval(p(-3.0, 0.0), p(1.0, 0.0)).unwrap();
        assert!((s_in - 2.5).abs() < 1e-12 && (s_out - 3.5).abs() < 1e-12);
        assert!((n.x + 1.0).abs() < 1e-12 && n.y.abs() < 1e-12);
        assert!(r.ray_interval(p(-3.0, 5.0), p(1.0, 0.0)).is_none());
        assert!(r.ray_interval(p(3.0, 0.0), p(1.0, 0.0)).is_none());
    }

    #[test]
    fn overlap_uses_separating_axes() {
        let a = OrientedRect::new(p(0.0, 0.0), (2.0, 2.0), 0.0);
        let b = OrientedRect::new(p(2.3, 0.0), (2.0, 2.0), std::f64::consts::FRAC_PI_4);
        // b's corner reaches to 2.3 - 1.414 = 0.886 < 1: overlap.
        assert!(a.overlaps(&b));
        let c = OrientedRect::new(p(2.5, 0.0), (2.0, 2.0), std::f64::consts::FRAC_PI_4);
        assert!(!a.overlaps(&c));
    }

    #[test]
    fn polygons() {
        let l = [p(0.0, 0.0), p(4.0, 0.0), p(4.0, 2.0), p(2.0, 2.0), p(2.0, 4.0), p(0.0, 4.0)];
        assert_eq!(signed_area2(&l), 24.0);
        assert!(polygon_contains(&l, p(1.0, 3.0)));
        assert!(!polygon_contains(&l, p(3.0, 3.0)));
        assert_eq!(self_intersection(&l), None);
        let bow = [p(0.0, 0.0), p(2.0, 2.0), p(2.0, 0.0), p(0.0, 2.0)];
        assert_eq!(self_intersection(&bow), Some((0, 2)));
        let c = polygon_centroid(&[p(0.0, 0.0), p(2.0, 0.0), p(2.0, 2.0), p(0.0, 2.0)]);
        assert!((c.x - 1.0).abs() < 1e-12 && (c.y - 1.0).abs() < 1e-12);
    }
}
