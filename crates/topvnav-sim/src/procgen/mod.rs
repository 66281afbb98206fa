//! Procedural houses: from a seed, a plausible multi-room house.
//!
//! The floor plan is a binary space partition of a rectangle into 4–12 rooms, sometimes
//! with two neighbouring cells merged into one L- or T-shaped room. Room types follow
//! size (the living room is the largest room, bathrooms and laundries the smallest);
//! doors join the rooms along a random spanning tree of the adjacency graph plus a few
//! extra loops, so every room is reachable. Most outer walls get a window (sill at 0.9 m,
//! top at 2.1 m): the camera sees out, the agent cannot pass. Each room is furnished from its
//! room type's [`Furnishing`], read from `data/furnishing.toml`: statistics of furnished real
//! floor plans (3D-FRONT) where they exist, cited estimates elsewhere, with the atypical
//! placements real homes have (tvs and desks in bedrooms, dining tables in living rooms). The
//! room layout is informative about where an object is, as in real homes, but the built-in
//! reasoner's commonsense is its own and does not copy these numbers. Objects never overlap in
//! 3-D, never cross a wall and keep doors clear.

mod furnish;
pub mod furnishing;

pub use furnishing::{prior_of, Furnishing, Item, Placement, Shape};

use crate::geom2d::signed_area2;
use crate::scene::{Door, Room, RoomType, Scene, Wall, Window, SCENE_FORMAT};
use furnish::furnish;
use topvnav_core::{Rng, WorldPoint};

/// Thickness of every generated wall, metres.
const WALL_THICKNESS: f64 = 0.1;
const WALL_HEIGHT: f64 = 2.6;
const MIN_ROOM_SIDE: f64 = 2.2;

/// An axis-aligned rectangle of the partition.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn w(&self) -> f64 {
        self.x1 - self.x0
    }
    fn h(&self) -> f64 {
        self.y1 - self.y0
    }
    fn area(&self) -> f64 {
        self.w() * self.h()
    }
    fn contains(&self, p: WorldPoint) -> bool {
        p.x > self.x0 && p.x < self.x1 && p.y > self.y0 && p.y < self.y1
    }
}

fn snap(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

/// Generates the house of `seed`. The same seed gives the same scene, byte for byte.
pub fn generate_house(seed: u64) -> Scene {
    let mut rng = Rng::derive(seed, "house");
    let n_rooms = rng.int_in(4, 12);
    let merge = n_rooms >= 5 && rng.chance(0.45);
    let leaves = n_rooms + usize::from(merge);
    let rects = partition(&mut rng, leaves);
    // Rooms as groups of rectangles.
    let mut groups: Vec<Vec<usize>> = (0..rects.len()).map(|i| vec![i]).collect();
    if merge {
        if let Some((a, b)) = l_shaped_pair(&rects, &mut rng) {
            groups.retain(|g| g[0] != a && g[0] != b);
            groups.push(vec![a, b]);
        }
    }
    groups.sort_by(|a, b| group_area(&rects, b).total_cmp(&group_area(&rects, a)));
    let types = room_types(&mut rng, groups.len());
    let room_of_rect = {
        let mut m = vec![0usize; rects.len()];
        for (gi, g) in groups.iter().enumerate() {
            for &r in g {
                m[r] = gi;
            }
        }
        m
    };
    let rooms: Vec<Room> = groups
        .iter()
        .zip(&types)
        .map(|(g, &t)| Room { room_type: t, polygon: outline(&g.iter().map(|&i| rects[i]).collect::<Vec<_>>()) })
        .collect();
    let walls = walls_of(&rects, &room_of_rect);
    let doors = place_doors(&mut rng, &walls, rooms.len());
    let windows = place_windows(&mut Rng::derive(seed, "windows"), &walls);
    let mut scene = Scene {
        format: SCENE_FORMAT.to_string(),
        name: format!("procgen-{seed}"),
        wall_height: WALL_HEIGHT,
        wall_thickness: WALL_THICKNESS,
        rooms,
        walls: walls.iter().map(|w| w.wall.clone()).collect(),
        doors,
        windows,
        objects: Vec::new(),
    };
    furnish(&mut scene, &mut Rng::derive(seed, "furniture"));
    scene
}

fn group_area(rects: &[Rect], g: &[usize]) -> f64 {
    g.iter().map(|&i| rects[i].area()).sum()
}

/// Splits a house-sized rectangle into `n` rooms, always splitting the largest room that
/// can still be split along its longer side.
fn partition(rng: &mut Rng, n: usize) -> Vec<Rect> {
    let total = n as f64 * rng.range(12.0, 16.0);
    let aspect = rng.range(1.0, 1.6);
    let w = snap((total * aspect).sqrt());
    let h = snap(total / w);
    let mut rects = vec![Rect { x0: 0.0, y0: 0.0, x1: w, y1: h }];
    while rects.len() < n {
        let mut order: Vec<usize> = (0..rects.len()).collect();
        order.sort_by(|&a, &b| rects[b].area().total_cmp(&rects[a].area()));
        let Some(&i) = order.iter().find(|&&i| rects[i].w().max(rects[i].h()) >= 2.0 * MIN_ROOM_SIDE) else {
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
    rects
}

/// Two neighbouring rectangles whose union is not a rectangle (an L or a T), if any.
fn l_shaped_pair(rects: &[Rect], rng: &mut Rng) -> Option<(usize, usize)> {
    let mut pairs = Vec::new();
    for a in 0..rects.len() {
        for b in a + 1..rects.len() {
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

/// Room types for `n` rooms sorted by decreasing area.
fn room_types(rng: &mut Rng, n: usize) -> Vec<RoomType> {
    use RoomType::*;
    let mut types = vec![LivingRoom, Kitchen, Bedroom, Bathroom];
    let mut extra = vec![DiningRoom, Bedroom, Office, Bathroom, Hallway, Laundry, Gym, Bedroom];
    rng.shuffle(&mut extra);
    types.extend(extra.into_iter().take(n.saturating_sub(4)));
    types.truncate(n);
    // Typical sizes decide which room gets which type; jitter keeps houses varied.
    let typical = |t: RoomType| match t {
        LivingRoom => 30.0,
        DiningRoom => 15.0,
        Kitchen => 14.0,
        Bedroom => 14.0,
        Gym => 13.0,
        Office => 11.0,
        Hallway => 9.0,
        Laundry => 6.0,
        Bathroom => 5.0,
    };
    let mut keyed: Vec<(f64, RoomType)> = types.into_iter().map(|t| (typical(t) + rng.range(-3.0, 3.0), t)).collect();
    keyed.sort_by(|a, b| b.0.total_cmp(&a.0));
    keyed.into_iter().map(|(_, t)| t).collect()
}

/// The outline of a union of axis-aligned rectangles that share edges, counter-clockwise,
/// without collinear corners.
fn outline(rects: &[Rect]) -> Vec<WorldPoint> {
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
struct PlanWall {
    wall: Wall,
    sides: Sides,
}

/// A run of wall along a line: from, to, and the rooms on its two sides.
type Run = (f64, f64, Sides);
/// The rooms on the two sides of a wall (`None` = outside).
type Sides = (Option<usize>, Option<usize>);

/// Walls along every edge between two different rooms or between a room and outside.
fn walls_of(rects: &[Rect], room_of_rect: &[usize]) -> Vec<PlanWall> {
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

/// Doors along a random spanning tree of the room adjacency graph, plus a few loops.
fn place_doors(rng: &mut Rng, walls: &[PlanWall], n_rooms: usize) -> Vec<Door> {
    let mut candidates: Vec<(usize, usize, usize)> = walls
        .iter()
        .enumerate()
        .filter_map(|(i, w)| match w.sides {
            (Some(a), Some(b)) if w.wall.length() >= 1.4 => Some((i, a, b)),
            _ => None,
        })
        .collect();
    rng.shuffle(&mut candidates);
    let mut parent: Vec<usize> = (0..n_rooms).collect();
    fn find(p: &mut [usize], x: usize) -> usize {
        let mut r = x;
        while p[r] != r {
            r = p[r];
        }
        p[x] = r;
        r
    }
    let mut doors = Vec::new();
    let mut joined = std::collections::BTreeSet::new();
    for &(wi, a, b) in &candidates {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra] = rb;
            joined.insert((a.min(b), a.max(b)));
            doors.push(door_on(rng, &walls[wi].wall));
        }
    }
    for &(wi, a, b) in &candidates {
        if !joined.contains(&(a.min(b), a.max(b))) && rng.chance(0.25) {
            joined.insert((a.min(b), a.max(b)));
            doors.push(door_on(rng, &walls[wi].wall));
        }
    }
    doors
}

/// Windows in outer walls (walls with a room on one side only): one in 70% of those at
/// least 1.6 m long, 0.8–1.8 m wide, at least 0.3 m from the wall's ends.
fn place_windows(rng: &mut Rng, walls: &[PlanWall]) -> Vec<Window> {
    let mut out = Vec::new();
    for w in walls {
        let outer = matches!(w.sides, (Some(_), None) | (None, Some(_)));
        let len = w.wall.length();
        if !outer || len < 1.6 || !rng.chance(0.7) {
            continue;
        }
        let width = snap(rng.range(0.8, (len - 0.6).min(1.8)));
        let margin = 0.3 + width / 2.0;
        let t = if len - 2.0 * margin > 0.0 { snap(rng.range(margin, len - margin)) } else { len / 2.0 };
        let t = t.clamp(width / 2.0 + 0.05, len - width / 2.0 - 0.05);
        out.push(Window { center: w.wall.from + (w.wall.to - w.wall.from) * (t / len), width, sill: 0.9, top: 2.1 });
    }
    out
}

fn door_on(rng: &mut Rng, wall: &Wall) -> Door {
    let len = wall.length();
    let width = snap(rng.range(0.85, 1.0)).min(len - 0.4);
    let margin = 0.2 + width / 2.0;
    let t = if len - 2.0 * margin > 0.0 { rng.range(margin, len - margin) } else { len / 2.0 };
    let t = snap(t).clamp(width / 2.0 + 0.05, len - width / 2.0 - 0.05);
    Door { center: wall.from + (wall.to - wall.from) * (t / len), width, height: 2.1 }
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
