//! The floor plan: a house rectangle split into rooms, their outlines and their walls.

use crate::geom2d::signed_area2;
use crate::scene::Wall;
use topvnav_core::{Rng, WorldPoint};

/// The shortest side a partitioned room may have, metres.
pub(super) const MIN_ROOM_SIDE: f64 = 2.2;

/// An axis-aligned rectangle of the partition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Rect {
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) x1: f64,
    pub(super) y1: f64,
}

impl Rect {
    pub(super) fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    pub(super) fn h(&self) -> f64 {
        self.y1 - self.y0
    }
    pub(super) fn area(&self) -> f64 {
        self.w() * self.h()
    }
    pub(super) fn contains(&self, p: WorldPoint) -> bool {
        p.x > self.x0 && p.x < self.x1 && p.y > self.y0 && p.y < self.y1
    }
}

/// Rounds to the 10 cm grid plans are drawn on.
pub(super) fn snap(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

/// The width of a corridor, metres (real homes: 0.9–1.5 m; here wide enough to turn in).
const CORRIDOR_WIDTH: (f64, f64) = (1.2, 1.6);

/// The floor area of a group of rectangles, square metres.
pub(super) fn group_area(rects: &[Rect], g: &[usize]) -> f64 {
    g.iter().map(|&i| rects[i].area()).sum()
}

/// Splits a house-sized rectangle into `n` rooms, always splitting the largest room that
/// can still be split along its longer side. With `corridor`, a 1.2–1.6 m wide corridor first
/// runs the length of the house and the rooms are split on its two sides, so that many of
/// them open onto it; its index is returned with the rectangles.
pub(super) fn partition(rng: &mut Rng, n: usize, corridor: bool) -> (Vec<Rect>, Option<usize>) {
    let total = n as f64 * rng.range(12.0, 16.0);
    let aspect = rng.range(1.0, 1.6);
    let w = snap((total * aspect).sqrt());
    let h = snap(total / w);
    let mut rects = vec![Rect { x0: 0.0, y0: 0.0, x1: w, y1: h }];
    let mut hall = None;
    let width = snap(rng.range(CORRIDOR_WIDTH.0, CORRIDOR_WIDTH.1));
    if corridor && h >= 2.0 * MIN_ROOM_SIDE + width && n >= 3 {
        let y0 = snap((h * rng.range(0.4, 0.6) - width / 2.0).clamp(MIN_ROOM_SIDE, h - MIN_ROOM_SIDE - width));
        rects = vec![
            Rect { x0: 0.0, y0: 0.0, x1: w, y1: y0 },
            Rect { x0: 0.0, y0, x1: w, y1: y0 + width },
            Rect { x0: 0.0, y0: y0 + width, x1: w, y1: h },
        ];
        hall = Some(1);
    }
    while rects.len() < n {
        let mut order: Vec<usize> = (0..rects.len()).collect();
        order.sort_by(|&a, &b| rects[b].area().total_cmp(&rects[a].area()));
        let Some(&i) =
            order.iter().find(|&&i| Some(i) != hall && rects[i].w().max(rects[i].h()) >= 2.0 * MIN_ROOM_SIDE)
        else {
            break;
        };
        let r = rects[i];
        let vertical = r.w() >= r.h();
        let len = if vertical { r.w() } else { r.h() };
        let lo = MIN_ROOM_SIDE / len;
        let t = rng.range(lo.max(0.36), (1.0 - lo).min(0.64));
        if vertical {
            let x = snap(r.x0 + r.w() * t);
            rects[i] = Rect { x1: x, ..r };
            rects.push(Rect { x0: x, ..r });
        } else {
            let y = snap(r.y0 + r.h() * t);
            rects[i] = Rect { y1: y, ..r };
            rects.push(Rect { y0: y, ..r });
        }
    }
    (rects, hall)
}

/// A walk-in closet in a corner of a bedroom's rectangle: 1.6–2.2 m along one of the room's
/// sides (the longer one where it fits), 1.1–1.4 m deep. Returns the two rectangles left to the bedroom and the closet's, or
/// `None` when the bedroom would get too small for a bed (2.8 m across the rest).
pub(super) fn carve_closet(rng: &mut Rng, r: Rect) -> Option<([Rect; 2], Rect)> {
    let (cw, cd) = (snap(rng.range(1.6, 2.2)), snap(rng.range(1.1, 1.4)));
    let fits = |len: f64, across: f64| len - cw >= 1.2 && across - cd >= 2.8;
    // Along the longer side if it fits there, else along the shorter one.
    let along_x = if r.w() >= r.h() { fits(r.w(), r.h()) } else { !fits(r.h(), r.w()) };
    let (len, across) = if along_x { (r.w(), r.h()) } else { (r.h(), r.w()) };
    if !fits(len, across) {
        return None;
    }
    let (at_start, at_low) = (rng.chance(0.5), rng.chance(0.5));
    // (u, v): along and across the longer side, from the rectangle's low corner.
    let (cu, rest_u) = if at_start { ((0.0, cw), (cw, len)) } else { ((len - cw, len), (0.0, len - cw)) };
    let (cv, strip_v) = if at_low { ((0.0, cd), (cd, across)) } else { ((across - cd, across), (0.0, across - cd)) };
    let to_rect = |(u0, u1): (f64, f64), (v0, v1): (f64, f64)| {
        if along_x {
            Rect { x0: r.x0 + u0, x1: r.x0 + u1, y0: r.y0 + v0, y1: r.y0 + v1 }
        } else {
            Rect { x0: r.x0 + v0, x1: r.x0 + v1, y0: r.y0 + u0, y1: r.y0 + u1 }
        }
    };
    Some(([to_rect((0.0, len), strip_v), to_rect(rest_u, cv)], to_rect(cu, cv)))
}

/// Two neighbouring rectangles whose union is not a rectangle (an L or a T), if any; never
/// the corridor.
pub(super) fn l_shaped_pair(rects: &[Rect], rng: &mut Rng, corridor: Option<usize>) -> Option<(usize, usize)> {
    let mut pairs = Vec::new();
    for a in 0..rects.len() {
        for b in a + 1..rects.len() {
            if corridor == Some(a) || corridor == Some(b) {
                continue;
            }
            let (p, q) = (rects[a], rects[b]);
            let touch_x = (p.x1 - q.x0).abs() < 1e-6 || (q.x1 - p.x0).abs() < 1e-6;
            let touch_y = (p.y1 - q.y0).abs() < 1e-6 || (q.y1 - p.y0).abs() < 1e-6;
            let shared = if touch_x {
                p.y1.min(q.y1) - p.y0.max(q.y0)
            } else if touch_y {
                p.x1.min(q.x1) - p.x0.max(q.x0)
            } else {
                0.0
            };
            let same_span = if touch_x {
                (p.y0 - q.y0).abs() < 1e-6 && (p.y1 - q.y1).abs() < 1e-6
            } else {
                (p.x0 - q.x0).abs() < 1e-6 && (p.x1 - q.x1).abs() < 1e-6
            };
            if shared >= 1.5 && !same_span && p.area() + q.area() < 45.0 {
                pairs.push((a, b));
            }
        }
    }
    rng.choose(&pairs).copied()
}

/// The outline of a union of axis-aligned rectangles that share edges, counter-clockwise,
/// without collinear corners.
pub(super) fn outline(rects: &[Rect]) -> Vec<WorldPoint> {
    // Coordinate-compressed occupancy, then walk the boundary edges.
    let mut xs: Vec<f64> = rects.iter().flat_map(|r| [r.x0, r.x1]).collect();
    let mut ys: Vec<f64> = rects.iter().flat_map(|r| [r.y0, r.y1]).collect();
    for v in [&mut xs, &mut ys] {
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    }
    let inside = |i: isize, j: isize| -> bool {
        if i < 0 || j < 0 || i as usize + 1 >= xs.len() || j as usize + 1 >= ys.len() {
            return false;
        }
        let c =
            WorldPoint::new((xs[i as usize] + xs[i as usize + 1]) / 2.0, (ys[j as usize] + ys[j as usize + 1]) / 2.0);
        rects.iter().any(|r| r.contains(c))
    };
    // Directed boundary edges with the inside on the left, keyed by start vertex.
    let mut edges: Vec<((usize, usize), (usize, usize))> = Vec::new();
    for i in 0..xs.len() as isize - 1 {
        for j in 0..ys.len() as isize - 1 {
            if !inside(i, j) {
                continue;
            }
            let (iu, ju) = (i as usize, j as usize);
            if !inside(i, j - 1) {
                edges.push(((iu, ju), (iu + 1, ju)));
            }
            if !inside(i + 1, j) {
                edges.push(((iu + 1, ju), (iu + 1, ju + 1)));
            }
            if !inside(i, j + 1) {
                edges.push(((iu + 1, ju + 1), (iu, ju + 1)));
            }
            if !inside(i - 1, j) {
                edges.push(((iu, ju + 1), (iu, ju)));
            }
        }
    }
    let mut poly: Vec<(usize, usize)> = Vec::new();
    let Some(&(start, _)) = edges.first() else { return Vec::new() };
    let mut at = start;
    for _ in 0..edges.len() {
        let Some(&(_, next)) = edges.iter().find(|(a, _)| *a == at) else { break };
        poly.push(at);
        at = next;
        if at == start {
            break;
        }
    }
    // Drop collinear vertices.
    let pts: Vec<WorldPoint> = poly.iter().map(|&(i, j)| WorldPoint::new(xs[i], ys[j])).collect();
    let n = pts.len();
    let mut out: Vec<WorldPoint> = (0..n)
        .filter(|&k| {
            let (a, b, c) = (pts[(k + n - 1) % n], pts[k], pts[(k + 1) % n]);
            (b - a).cross(c - b).abs() > 1e-9
        })
        .map(|k| pts[k])
        .collect();
    if signed_area2(&out) < 0.0 {
        out.reverse();
    }
    out
}

/// A wall of the generated plan with the rooms on its two sides (`None` = outside).
#[derive(Debug, Clone)]
pub(super) struct PlanWall {
    /// The wall.
    pub(super) wall: Wall,
    /// The rooms on its two sides.
    pub(super) sides: Sides,
}

/// A run of wall along a line: from, to, and the rooms on its two sides.
type Run = (f64, f64, Sides);
/// The rooms on the two sides of a wall (`None` = outside).
pub(super) type Sides = (Option<usize>, Option<usize>);

/// Walls along every edge between two different rooms or between a room and outside.
pub(super) fn walls_of(rects: &[Rect], room_of_rect: &[usize]) -> Vec<PlanWall> {
    let room_at = |p: WorldPoint| rects.iter().position(|r| r.contains(p)).map(|i| room_of_rect[i]);
    let mut out = Vec::new();
    for horizontal in [true, false] {
        // Lines: y = c for horizontal walls, x = c for vertical ones.
        let mut lines: Vec<f64> =
            rects.iter().flat_map(|r| if horizontal { [r.y0, r.y1] } else { [r.x0, r.x1] }).collect();
        lines.sort_by(f64::total_cmp);
        lines.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        for &c in &lines {
            let mut cuts: Vec<f64> = rects
                .iter()
                .filter(|r| {
                    let (a, b) = if horizontal { (r.y0, r.y1) } else { (r.x0, r.x1) };
                    (a - c).abs() < 1e-9 || (b - c).abs() < 1e-9
                })
                .flat_map(|r| if horizontal { [r.x0, r.x1] } else { [r.y0, r.y1] })
                .collect();
            cuts.sort_by(f64::total_cmp);
            cuts.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
            let mut current: Option<Run> = None;
            for k in 0..cuts.len().saturating_sub(1) {
                let (a, b) = (cuts[k], cuts[k + 1]);
                let m = (a + b) / 2.0;
                let (lo, hi) = if horizontal {
                    (WorldPoint::new(m, c - 0.05), WorldPoint::new(m, c + 0.05))
                } else {
                    (WorldPoint::new(c - 0.05, m), WorldPoint::new(c + 0.05, m))
                };
                let sides = (room_at(lo), room_at(hi));
                let is_wall = sides.0 != sides.1;
                match current {
                    Some((s, e, cs)) if is_wall && cs == sides && (e - a).abs() < 1e-9 => current = Some((s, b, cs)),
                    _ => {
                        if let Some(seg) = current.take() {
                            out.push(plan_wall(horizontal, c, seg));
                        }
                        if is_wall {
                            current = Some((a, b, sides));
                        }
                    }
                }
            }
            if let Some(seg) = current {
                out.push(plan_wall(horizontal, c, seg));
            }
        }
    }
    out
}

fn plan_wall(horizontal: bool, c: f64, (a, b, sides): Run) -> PlanWall {
    let (from, to) = if horizontal {
        (WorldPoint::new(a, c), WorldPoint::new(b, c))
    } else {
        (WorldPoint::new(c, a), WorldPoint::new(c, b))
    };
    PlanWall { wall: Wall { from, to, thickness: None }, sides }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outline_of_an_l() {
        let l = outline(&[Rect { x0: 0.0, y0: 0.0, x1: 4.0, y1: 2.0 }, Rect { x0: 0.0, y0: 2.0, x1: 2.0, y1: 4.0 }]);
        assert_eq!(l.len(), 6);
        assert!((signed_area2(&l) - 24.0).abs() < 1e-9);
    }
}
