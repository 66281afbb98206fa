//! Furnishing a room: objects from the room type's furnishing, placed so that they never
//! overlap in 3-D, never cross a wall and keep doors clear.

use super::furnishing::{prior_of, Item, Placement, Shape};
use super::WALL_THICKNESS;
use crate::geom2d::{polygon_contains, OrientedRect};
use crate::scene::{Object, ObjectBox, RoomType, Scene};
use topvnav_core::{Rng, WorldPoint};

/// The boxes of a shape of size `(w, d, h)` whose frame has its origin at the footprint's
/// centre, x along the front and y towards the front, rotated by `yaw`, at `center`.
fn shape_boxes(shape: Shape, [w, d, h]: [f64; 3], center: WorldPoint, yaw: f64, elevation: f64) -> Vec<ObjectBox> {
    let ax = WorldPoint::from_heading(yaw);
    let ay = ax.perp();
    let at = |ox: f64, oy: f64| center + ax * ox + ay * oy;
    // Millimetres and tenths of a milliradian keep files readable.
    let mm = |v: f64| (v * 1000.0).round() / 1000.0;
    let b = |c: WorldPoint, sx: f64, sy: f64, sz: f64, el: f64| ObjectBox {
        center: WorldPoint::new(mm(c.x), mm(c.y)),
        size: [mm(sx), mm(sy), mm(sz)],
        yaw: (yaw * 10_000.0).round() / 10_000.0,
        elevation: mm(elevation + el),
    };
    match shape {
        Shape::Block => vec![b(center, w, d, h, 0.0)],
        Shape::Bed => vec![b(at(0.0, 0.04), w, d - 0.08, 0.5, 0.0), b(at(0.0, -d / 2.0 + 0.04), w, 0.08, h + 0.5, 0.0)],
        Shape::Sofa | Shape::Chair => {
            let back = if shape == Shape::Sofa { 0.2 } else { 0.07 };
            let seat_h = if shape == Shape::Sofa { 0.45 } else { 0.46 };
            vec![b(at(0.0, back / 2.0), w, d - back, seat_h, 0.0), b(at(0.0, -d / 2.0 + back / 2.0), w, back, h, 0.0)]
        }
        Shape::Table => {
            let leg = 0.06;
            let mut v = vec![b(center, w, d, 0.05, h - 0.05)];
            for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                v.push(b(at(sx * (w / 2.0 - leg), sy * (d / 2.0 - leg)), leg, leg, h - 0.05, 0.0));
            }
            v
        }
        Shape::Toilet => vec![b(at(0.0, 0.09), w, d - 0.18, 0.4, 0.0), b(at(0.0, -d / 2.0 + 0.09), w, 0.18, h, 0.0)],
    }
}

/// The least width kept clear along the wall at a door, metres (a narrow door still needs room
/// to approach it at an angle).
const DOOR_ZONE_WIDTH: f64 = 1.25;

/// How deep the clear zone at a door reaches, both sides together, metres (room for an agent to
/// pass through and turn).
const DOOR_ZONE_DEPTH: f64 = 1.6;

/// How many poses an object gets before its room goes without it.
const ATTEMPTS: usize = 150;

/// Furnishes every room of `scene` from its room type's furnishing.
/// `passages` are further floor areas to keep clear (across open-plan openings).
pub(super) fn furnish(scene: &mut Scene, passages: &[OrientedRect], rng: &mut Rng) {
    let wall_rects: Vec<OrientedRect> = scene
        .walls
        .iter()
        .map(|w| OrientedRect::from_segment(w.from, w.to, scene.thickness_of(w), scene.thickness_of(w) / 2.0))
        .collect();
    // Doors need a clear zone on both sides, as deep as an agent needs to turn through.
    let door_zones: Vec<OrientedRect> = scene
        .doors
        .iter()
        .filter_map(|d| {
            let w = &scene.walls[scene.wall_of_door(d)?];
            let yaw = (w.to - w.from).y.atan2((w.to - w.from).x);
            // A closet is looked into from its door, not turned around in.
            let n = WorldPoint::from_heading(yaw).perp() * 0.3;
            let closet = [d.center + n, d.center - n]
                .iter()
                .any(|&p| scene.room_at(p).is_some_and(|r| scene.rooms[r].room_type == RoomType::Closet));
            let depth = if closet { 1.2 } else { DOOR_ZONE_DEPTH };
            Some(OrientedRect::new(d.center, ((d.width + 0.3).max(DOOR_ZONE_WIDTH), depth), yaw))
        })
        .chain(passages.iter().copied())
        .collect();
    let mut next_id = 1u32;
    for ri in 0..scene.rooms.len() {
        let room = scene.rooms[ri].clone();
        for it in prior_of(room.room_type) {
            if !rng.chance(it.p) {
                continue;
            }
            let count = rng.int_in(it.count.0, it.count.1);
            for _ in 0..count {
                for attempt in 0..ATTEMPTS {
                    // Later attempts try the smallest size, so that a room that can hold the
                    // item at all gets it (the file's frequencies hold in small rooms too).
                    let spread = if attempt < ATTEMPTS / 2 { 1.0 } else { 0.0 };
                    let size = it.size.map(|(lo, hi)| lo + (hi - lo) * spread * rng.range(0.0, 1.0));
                    let Some((center, yaw, elevation)) = propose(rng, it, size, attempt, &room.polygon, &scene.objects)
                    else {
                        break;
                    };
                    let boxes = shape_boxes(it.shape, size, center, yaw, elevation);
                    if fits(&boxes, &room.polygon, &wall_rects, &door_zones, &scene.objects) {
                        scene.objects.push(Object { id: next_id, category: it.category, boxes });
                        next_id += 1;
                        break;
                    }
                }
            }
        }
    }
}

/// A candidate pose (centre, yaw, elevation) for an item; `None` when its anchor is absent.
fn propose(
    rng: &mut Rng,
    it: &Item,
    [w, d, _h]: [f64; 3],
    attempt: usize,
    poly: &[WorldPoint],
    placed: &[Object],
) -> Option<(WorldPoint, f64, f64)> {
    let n = poly.len();
    let against_wall = |rng: &mut Rng, gap: f64| {
        let k = rng.below(n);
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        let len = a.distance(b);
        let dir = (b - a) * (1.0 / len);
        let inward = dir.perp();
        let margin = w / 2.0 + WALL_THICKNESS / 2.0 + 0.02;
        let t = if len > 2.0 * margin { rng.range(margin, len - margin) } else { len / 2.0 };
        let c = a + dir * t + inward * (WALL_THICKNESS / 2.0 + gap + d / 2.0);
        (c, dir.y.atan2(dir.x))
    };
    let bbox = crate::geom2d::Aabb::of_points(poly.iter().copied());
    match it.placement {
        Placement::Wall => {
            let (c, yaw) = against_wall(rng, 0.03);
            Some((c, yaw, 0.0))
        }
        Placement::WallAt(el) => {
            let (c, yaw) = against_wall(rng, 0.0);
            Some((c, yaw, el + rng.range(-0.05, 0.1)))
        }
        Placement::Center => {
            // Near the centroid, straying further as attempts fail (an L-shaped room's centroid
            // may lie in a corner, or in a doorway's clear zone).
            let r = 0.4 + 0.02 * attempt as f64;
            let c = if attempt < ATTEMPTS / 2 {
                crate::geom2d::polygon_centroid(poly) + WorldPoint::new(rng.range(-r, r), rng.range(-r, r))
            } else {
                WorldPoint::new(rng.range(bbox.min.x, bbox.max.x), rng.range(bbox.min.y, bbox.max.y))
            };
            let yaw = if bbox.size().x >= bbox.size().y { 0.0 } else { std::f64::consts::FRAC_PI_2 };
            Some((c, yaw, 0.0))
        }
        Placement::Free => {
            let c = WorldPoint::new(rng.range(bbox.min.x, bbox.max.x), rng.range(bbox.min.y, bbox.max.y));
            Some((c, rng.range(0.0, std::f64::consts::TAU), 0.0))
        }
        Placement::Around(anchor) | Placement::On(anchor) => {
            let candidates: Vec<&Object> =
                placed.iter().filter(|o| o.category == anchor && polygon_contains(poly, o.boxes[0].center)).collect();
            let o = *rng.choose(&candidates)?;
            let base = &o.boxes[0];
            let ax = WorldPoint::from_heading(base.yaw);
            let ay = ax.perp();
            let (hw, hd) = (base.size[0] / 2.0, base.size[1] / 2.0);
            if let Placement::On(_) = it.placement {
                let ox = rng.range(-(hw - w / 2.0).max(0.0), (hw - w / 2.0).max(0.0));
                let oy = rng.range(-(hd - d / 2.0).max(0.0), (hd - d / 2.0).max(0.0));
                let top = base.elevation + base.size[2];
                Some((base.center + ax * ox + ay * oy, base.yaw, top))
            } else {
                // One of the four sides, facing the anchor.
                let side = rng.below(4);
                let along = rng.range(-0.6, 0.6);
                let (offset, facing) = match side {
                    0 => (ay * (hd + d / 2.0 + 0.05) + ax * (along * hw), base.yaw + std::f64::consts::PI),
                    1 => (ay * -(hd + d / 2.0 + 0.05) + ax * (along * hw), base.yaw),
                    2 => (ax * (hw + d / 2.0 + 0.05) + ay * (along * hd), base.yaw + std::f64::consts::FRAC_PI_2),
                    _ => (ax * -(hw + d / 2.0 + 0.05) + ay * (along * hd), base.yaw - std::f64::consts::FRAC_PI_2),
                };
                // The chair's front (+y of its frame) points at the anchor.
                Some((base.center + offset, facing, 0.0))
            }
        }
    }
}

/// Whether boxes stay inside the room, clear of walls, doors and other objects (in 3-D).
fn fits(
    boxes: &[ObjectBox],
    poly: &[WorldPoint],
    walls: &[OrientedRect],
    doors: &[OrientedRect],
    placed: &[Object],
) -> bool {
    boxes.iter().all(|b| {
        let f = b.footprint();
        let (z0, z1) = b.z_range();
        f.corners().iter().all(|c| polygon_contains(poly, *c))
            && walls.iter().all(|w| !w.overlaps(&f))
            && (z0 >= 2.1 || doors.iter().all(|dz| !dz.overlaps(&f)))
            && placed.iter().all(|o| {
                o.boxes.iter().all(|ob| {
                    let (oz0, oz1) = ob.z_range();
                    let z_overlap = z0 < oz1 - 1e-6 && oz0 < z1 - 1e-6;
                    !(z_overlap && ob.footprint().overlaps(&f))
                })
            })
    })
}
