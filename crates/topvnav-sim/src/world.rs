//! A scene compiled for simulation: every wall piece and object box as an upright prism
//! in one spatial index, plus a raster of which room each floor point belongs to.

use crate::bvh::Bvh;
use crate::geom2d::{Aabb, OrientedRect};
use crate::scene::{RoomType, Scene};
use topvnav_core::{Category, WorldPoint};

/// What a prism is part of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// A wall piece (beside a door, or the lintel above one), or an unnamed obstacle.
    Wall,
    /// A box of an object: its index in `Scene::objects`.
    Object(usize),
}

/// A rectangle on the floor plane extruded from `z0` to `z1` above the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prism {
    /// The footprint.
    pub rect: OrientedRect,
    /// Bottom height, metres.
    pub z0: f64,
    /// Top height, metres.
    pub z1: f64,
    /// What it belongs to.
    pub surface: Surface,
}

/// Resolution of the room raster, metres per cell.
const ROOM_RASTER: f64 = 0.1;
const NO_ROOM: u16 = u16::MAX;

/// A [`Scene`] ready for rendering, collision and geodesics.
#[derive(Debug, Clone)]
pub struct World {
    /// The source scene.
    pub scene: Scene,
    /// Every wall piece and object box.
    pub prisms: Vec<Prism>,
    bvh: Bvh,
    /// The walls alone (prism indices), and their own BVH: line-of-sight tests ask only
    /// about walls.
    walls: Vec<u32>,
    wall_bvh: Bvh,
    /// Bounding box of all rooms.
    pub bounds: Aabb,
    room_raster: Vec<u16>,
    raster_dims: (usize, usize),
}

impl World {
    /// Compiles a validated scene.
    pub fn new(scene: Scene) -> Self {
        let mut prisms = Vec::new();
        let h = scene.wall_height;
        for (wi, wall) in scene.walls.iter().enumerate() {
            let t = scene.thickness_of(wall);
            let len = wall.length();
            let dir = (wall.to - wall.from) * (1.0 / len);
            // Openings along this wall, as (start, end, bottom, top) in metres from `from`
            // and above the floor: doors from the floor, windows from their sill.
            let along = |c: WorldPoint, width: f64| {
                let c = (c - wall.from).dot(dir);
                (c - width / 2.0, c + width / 2.0)
            };
            let mut openings: Vec<(f64, f64, f64, f64)> = scene
                .doors
                .iter()
                .filter(|d| scene.wall_of_door(d) == Some(wi))
                .map(|d| {
                    let (s0, s1) = along(d.center, d.width);
                    (s0, s1, 0.0, d.height)
                })
                .chain(scene.windows.iter().filter(|w| scene.wall_of_opening(w.center, w.width) == Some(wi)).map(|w| {
                    let (s0, s1) = along(w.center, w.width);
                    (s0, s1, w.sill, w.top)
                }))
                .collect();
            openings.sort_by(|a, b| a.0.total_cmp(&b.0));
            let at = |s: f64| wall.from + dir * s;
            let mut cursor = 0.0;
            for &(s0, s1, bottom, top) in &openings {
                if s0 > cursor + 1e-6 {
                    let ext0 = if cursor == 0.0 { t / 2.0 } else { 0.0 };
                    prisms.push(wall_piece(at(cursor - ext0), at(s0), t, 0.0, h));
                }
                if s1 > s0 && bottom > 0.0 {
                    prisms.push(wall_piece(at(s0), at(s1), t, 0.0, bottom));
                }
                if s1 > s0 && top < h {
                    prisms.push(wall_piece(at(s0), at(s1), t, top, h));
                }
                cursor = cursor.max(s1);
            }
            if len > cursor + 1e-6 {
                let ext0 = if cursor == 0.0 { t / 2.0 } else { 0.0 };
                prisms.push(wall_piece(at(cursor - ext0), at(len + t / 2.0), t, 0.0, h));
            }
        }
        for (oi, obj) in scene.objects.iter().enumerate() {
            for b in &obj.boxes {
                let (z0, z1) = b.z_range();
                prisms.push(Prism { rect: b.footprint(), z0, z1, surface: Surface::Object(oi) });
            }
        }
        // Unnamed solids are seen and bumped into as walls are (no instance, no category).
        for b in &scene.obstacles {
            let (z0, z1) = b.z_range();
            prisms.push(Prism { rect: b.footprint(), z0, z1, surface: Surface::Wall });
        }
        let bvh = Bvh::build(&prisms.iter().map(|p| p.rect.aabb()).collect::<Vec<_>>());
        let walls: Vec<u32> =
            (0..prisms.len() as u32).filter(|&i| prisms[i as usize].surface == Surface::Wall).collect();
        let wall_bvh = Bvh::build(&walls.iter().map(|&i| prisms[i as usize].rect.aabb()).collect::<Vec<_>>());
        let bounds = Aabb::of_points(scene.rooms.iter().flat_map(|r| r.polygon.iter().copied()));
        let nx = (bounds.size().x / ROOM_RASTER).ceil() as usize + 1;
        let ny = (bounds.size().y / ROOM_RASTER).ceil() as usize + 1;
        let room_raster = room_raster(&scene, bounds, nx, ny);
        Self { scene, prisms, bvh, walls, wall_bvh, bounds, room_raster, raster_dims: (nx, ny) }
    }

    /// The index of the room under `p`, to 10 cm (a raster lookup, for shading and
    /// statistics; use [`Scene::room_at`] for the exact answer).
    #[inline]
    pub fn room_index_at(&self, p: WorldPoint) -> Option<usize> {
        let i = topvnav_core::geometry::floor((p.x - self.bounds.min.x) / ROOM_RASTER);
        let j = topvnav_core::geometry::floor((p.y - self.bounds.min.y) / ROOM_RASTER);
        if i < 0.0 || j < 0.0 {
            return None;
        }
        let (i, j) = (i as usize, j as usize);
        if i >= self.raster_dims.0 || j >= self.raster_dims.1 {
            return None;
        }
        match self.room_raster[j * self.raster_dims.0 + i] {
            NO_ROOM => None,
            r => Some(r as usize),
        }
    }

    /// Whether `p` lies on the floor of some room: the raster first, the exact polygons
    /// where the raster says no but `p` is within the house's bounds (its 10 cm cells can
    /// miss a sliver along a room's edge).
    #[inline]
    pub fn is_indoors(&self, p: WorldPoint) -> bool {
        self.room_index_at(p).is_some() || (self.bounds.contains(p) && self.scene.room_at(p).is_some())
    }

    /// The type of the room under `p`.
    pub fn room_type_at(&self, p: WorldPoint) -> Option<RoomType> {
        self.room_index_at(p).map(|r| self.scene.rooms[r].room_type)
    }

    /// The category of object index `oi`.
    pub fn category(&self, oi: usize) -> Category {
        self.scene.objects[oi].category
    }

    /// Whether a disc of radius `r` at `p` touches any prism that starts below `height`
    /// (a wall, or furniture the agent's body would hit).
    pub fn disc_collides(&self, p: WorldPoint, r: f64, height: f64) -> bool {
        self.bvh.any_within(p, r, |i| {
            let pr = &self.prisms[i];
            pr.z0 < height && pr.rect.distance(p) < r
        })
    }

    /// Distance from `p` to the nearest prism starting below `height`, up to `limit`
    /// (`limit` when nothing is nearer).
    pub fn clearance(&self, p: WorldPoint, height: f64, limit: f64) -> f64 {
        let mut best = limit;
        self.bvh.any_within(p, limit, |i| {
            let pr = &self.prisms[i];
            if pr.z0 < height {
                best = best.min(pr.rect.distance(p));
            }
            false
        });
        best
    }

    /// Whether the segment `a`–`b` on the floor plane crosses a wall piece that reaches
    /// down to `height` (walls block sight; furniture does not, it is lower than the eye).
    pub fn wall_between(&self, a: WorldPoint, b: WorldPoint, height: f64) -> bool {
        let d = b - a;
        let mut blocked = false;
        self.wall_bvh.ray(a, d, 1.0, |j, s| {
            let pr = &self.prisms[self.walls[j] as usize];
            if pr.z0 <= height && pr.z1 >= height {
                if let Some((s_in, _, _)) = pr.rect.ray_interval(a, d) {
                    if s_in <= 1.0 {
                        blocked = true;
                        return -1.0;
                    }
                }
            }
            s
        });
        blocked
    }

    /// How far the floor-plane ray `a + s·dir` (`dir` a unit vector) runs before a wall that
    /// stands from `z0` up to at least `z1` stops it, metres; `max` when none does within
    /// `max`. (The parts of a wall around a window or above a door do not stop it.)
    pub fn wall_distance(&self, a: WorldPoint, dir: WorldPoint, max: f64, (z0, z1): (f64, f64)) -> f64 {
        let mut best = max;
        self.wall_bvh.ray(a, dir, max, |j, s| {
            let pr = &self.prisms[self.walls[j] as usize];
            if pr.z0 <= z0 + 1e-9 && pr.z1 >= z1 - 1e-9 {
                if let Some((s_in, _, _)) = pr.rect.ray_interval(a, dir) {
                    best = best.min(s_in.max(0.0));
                }
            }
            s.min(best)
        });
        best
    }

    /// Calls `visit(prism index, s_max)` for the prisms the floor-plane ray `o + s·d` crosses,
    /// nearest first; `visit` returns the new `s_max`.
    #[inline]
    pub fn ray_prisms(&self, o: WorldPoint, d: WorldPoint, s_max: f64, visit: impl FnMut(usize, f64) -> f64) {
        self.bvh.ray(o, d, s_max, visit);
    }

    /// The distance from `p` to object `oi`'s nearest box footprint, metres.
    pub fn object_distance(&self, oi: usize, p: WorldPoint) -> f64 {
        self.scene.objects[oi].boxes.iter().map(|b| b.footprint().distance(p)).fold(f64::INFINITY, f64::min)
    }

    /// Whether some point of object `oi`'s footprint within `reach` of `p` is in plain
    /// sight from `p` (no wall reaching `height` in between): the nearest point, or else a
    /// point of the outline (every 5 cm). The nearest point of a bed may hide behind a
    /// door frame while the rest of it lies in view half a metre away; a clear line to any
    /// inner point would cross the outline, closer, so the outline suffices.
    pub fn object_in_view(&self, oi: usize, p: WorldPoint, reach: f64, height: f64) -> bool {
        let boxes = &self.scene.objects[oi].boxes;
        let near = |q: WorldPoint| q.distance(p) <= reach && !self.wall_between(p, q, height);
        boxes.iter().any(|b| {
            let f = b.footprint();
            f.distance(p) <= reach && (near(f.nearest_point(p)) || f.outline(0.05).any(near))
        })
    }

    /// The point of object `oi`'s footprint nearest to `p`.
    pub fn object_nearest_point(&self, oi: usize, p: WorldPoint) -> WorldPoint {
        self.scene.objects[oi]
            .boxes
            .iter()
            .map(|b| b.footprint().nearest_point(p))
            .min_by(|a, b| a.distance(p).total_cmp(&b.distance(p)))
            .unwrap_or(p)
    }
}

/// Which room each raster cell's centre lies in (the first room that contains it, as
/// [`Scene::room_at`] decides; [`NO_ROOM`] outside), by scanlines: per row, the crossings of
/// each room's edges with the row's centre line, sorted, and the cells between pairs. The
/// crossings and comparisons are those of [`crate::geom2d::polygon_contains`], so the answer is the same,
/// at a cost of rows × corners instead of cells × corners.
fn room_raster(scene: &Scene, bounds: Aabb, nx: usize, ny: usize) -> Vec<u16> {
    let mut raster = vec![NO_ROOM; nx * ny];
    let centre_x = |i: usize| bounds.min.x + (i as f64 + 0.5) * ROOM_RASTER;
    let mut xs: Vec<f64> = Vec::new();
    for (r, room) in scene.rooms.iter().enumerate() {
        let poly = &room.polygon;
        let n = poly.len();
        for j in 0..ny {
            let y = (bounds.min + WorldPoint::new(0.0, (j as f64 + 0.5) * ROOM_RASTER)).y;
            xs.clear();
            for k in 0..n {
                let (a, b) = (poly[k], poly[(k + n - 1) % n]);
                if (a.y > y) != (b.y > y) {
                    xs.push((b.x - a.x) * (y - a.y) / (b.y - a.y) + a.x);
                }
            }
            xs.sort_by(f64::total_cmp);
            // A centre x is inside when an odd number of crossings lie beyond it: between
            // the crossings 2k (included) and 2k + 1 (excluded).
            for pair in xs.chunks_exact(2) {
                let guess = ((pair[0] - bounds.min.x) / ROOM_RASTER - 1.5).floor().max(0.0) as usize;
                let mut i = guess.min(nx);
                while i < nx && centre_x(i) < pair[0] {
                    i += 1;
                }
                while i < nx && centre_x(i) < pair[1] {
                    let cell = &mut raster[j * nx + i];
                    if *cell == NO_ROOM {
                        *cell = r as u16;
                    }
                    i += 1;
                }
            }
        }
    }
    raster
}

fn wall_piece(a: WorldPoint, b: WorldPoint, t: f64, z0: f64, z1: f64) -> Prism {
    Prism { rect: OrientedRect::from_segment(a, b, t, 0.0), z0, z1, surface: Surface::Wall }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom2d::polygon_contains;

    #[test]
    fn the_scanline_room_raster_is_the_point_in_polygon_answer_at_every_cell() {
        for seed in [1, 7, 42, 1234, 99_999] {
            let scene = crate::procgen::generate_house(seed);
            let world = World::new(scene.clone());
            let (nx, ny) = world.raster_dims;
            for j in 0..ny {
                for i in 0..nx {
                    let p = world.bounds.min
                        + WorldPoint::new((i as f64 + 0.5) * ROOM_RASTER, (j as f64 + 0.5) * ROOM_RASTER);
                    let want = scene.rooms.iter().position(|r| polygon_contains(&r.polygon, p));
                    assert_eq!(world.room_index_at(p), want, "seed {seed}, cell ({i}, {j})");
                }
            }
        }
    }
}
