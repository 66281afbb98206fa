//! The RGB-D-semantic camera: a pinhole model from the horizontal field of view, ray
//! cast against the scene's prisms through the 2-D BVH.
//!
//! Every surface in a house is an upright prism, the floor or the ceiling, so a ray is
//! solved in two parts: the BVH finds the prisms its floor-plane shadow crosses, and for
//! each the height of the ray at entry decides exactly whether it hits a side, the top
//! or the bottom. With the camera level (pitch 0, the usual case) all pixels of one image
//! column share the same floor-plane ray, so the BVH is walked once per column rather
//! than once per pixel. A tilted camera's pixels each have their own floor-plane direction:
//! the prisms are sorted once per frame into bins of direction by the arc each footprint
//! covers ([`DirectionBins`]), and each pixel tests its bin's prisms exactly.

mod bins;

use crate::scene::RoomType;
use crate::world::{Surface, World};
use bins::DirectionBins;
use serde::{Deserialize, Serialize};
use topvnav_core::geometry::floor;
use topvnav_core::{CameraPose, Category, DepthImage, Intrinsics, RgbImage, SemanticImage, WorldPoint};

/// The sensor suite, with Habitat ObjectNav's values as defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Horizontal field of view, degrees.
    pub hfov_deg: f64,
    /// Camera height above the floor, metres.
    pub camera_height: f64,
    /// Nearest depth reported; nearer surfaces read this, metres.
    pub min_depth: f32,
    /// Farthest depth reported; farther surfaces read this, metres.
    pub max_depth: f32,
    /// Whether the colour image is drawn. Not a setting (never read from or written to a
    /// configuration file): the evaluation switches it off when nothing reads colour (the
    /// built-in detectors read depth and semantics only), which saves the shading, about
    /// a third of a frame. Off, [`Frame::rgb`] is an empty 0 × 0 image.
    #[serde(skip)]
    pub colour: bool,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            hfov_deg: 79.0,
            camera_height: 0.88,
            min_depth: 0.5,
            max_depth: 5.0,
            colour: true,
        }
    }
}

impl SensorConfig {
    /// The pinhole intrinsics of these sensors.
    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics { width: self.width, height: self.height, hfov: self.hfov_deg.to_radians() }
    }
}

/// The three images of one camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Colour (0 × 0 when [`SensorConfig::colour`] is off).
    pub rgb: RgbImage,
    /// Planar depth in metres, clamped to the sensor's range; where nothing is in range
    /// (the outside of the house) it reads the sensor's maximum.
    pub depth: DepthImage<'static>,
    /// Instance ids of objects (0 for floor, walls and ceiling).
    pub semantic: SemanticImage<'static>,
}

/// What a ray hit, and where along it (planar depth, metres).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Hit {
    s: f64,
    normal: [f64; 3],
    what: Hit3,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Hit3 {
    Floor,
    Ceiling,
    Wall,
    Object(usize),
}

/// Farthest distance a ray is followed, metres (larger than any house).
const FAR: f64 = 200.0;

/// The nearest hit of a ray on prism `(z0, z1)` whose footprint it crosses over
/// `[s_in, s_out]`, entering through a side with outward normal `n_in`; `h` is the camera
/// height and `dz` the ray's rise per metre of depth.
#[inline]
fn hit_prism(z0: f64, z1: f64, s_in: f64, s_out: f64, n_in: WorldPoint, h: f64, dz: f64) -> Option<(f64, [f64; 3])> {
    if s_in >= 0.0 {
        let z = h + s_in * dz;
        if z >= z0 && z <= z1 {
            return Some((s_in, [n_in.x, n_in.y, 0.0]));
        }
        if z > z1 && dz < 0.0 {
            let s = (z1 - h) / dz;
            return (s <= s_out).then_some((s, [0.0, 0.0, 1.0]));
        }
        if z < z0 && dz > 0.0 {
            let s = (z0 - h) / dz;
            return (s <= s_out).then_some((s, [0.0, 0.0, -1.0]));
        }
        None
    } else if h > z1 && dz < 0.0 {
        let s = (z1 - h) / dz;
        (s <= s_out).then_some((s, [0.0, 0.0, 1.0]))
    } else if h < z0 && dz > 0.0 {
        let s = (z0 - h) / dz;
        (s <= s_out).then_some((s, [0.0, 0.0, -1.0]))
    } else {
        None
    }
}

/// The floor or ceiling hit of a ray rising `dz` per metre from height `h`.
#[inline]
fn floor_or_ceiling(h: f64, dz: f64, ceiling: f64) -> Hit {
    if dz < -1e-12 {
        Hit { s: -h / dz, normal: [0.0, 0.0, 1.0], what: Hit3::Floor }
    } else if dz > 1e-12 {
        Hit { s: (ceiling - h) / dz, normal: [0.0, 0.0, -1.0], what: Hit3::Ceiling }
    } else {
        Hit { s: FAR, normal: [0.0, 0.0, 1.0], what: Hit3::Floor }
    }
}

fn surface_hit(surface: Surface) -> Hit3 {
    match surface {
        Surface::Wall => Hit3::Wall,
        Surface::Object(oi) => Hit3::Object(oi),
    }
}

/// One crossing of a column's floor-plane ray with a prism footprint.
#[derive(Debug, Clone, Copy)]
struct Crossing {
    s_in: f64,
    s_out: f64,
    n_in: WorldPoint,
    prism: u32,
}

/// The camera's basis, computed once per frame so the per-pixel work is multiply-adds.
struct Basis {
    forward: WorldPoint,
    right: WorldPoint,
    sin_pitch: f64,
    cos_pitch: f64,
}

impl Basis {
    fn new(camera: &CameraPose) -> Self {
        let forward = camera.pose.forward();
        let (sin_pitch, cos_pitch) = camera.pitch.sin_cos();
        Self { forward, right: WorldPoint::new(forward.y, -forward.x), sin_pitch, cos_pitch }
    }

    /// Same as [`CameraPose::ray_direction`].
    #[inline]
    fn ray(&self, a: f64, b: f64) -> [f64; 3] {
        let along = self.cos_pitch + b * self.sin_pitch;
        [
            along * self.forward.x + a * self.right.x,
            along * self.forward.y + a * self.right.y,
            self.sin_pitch - b * self.cos_pitch,
        ]
    }
}

/// Columns per tile of the render loop.
const TILE: usize = 16;

/// A placeholder hit, overwritten before it is read.
const NO_HIT: Hit = Hit { s: 0.0, normal: [0.0; 3], what: Hit3::Floor };

/// The prism crossings of the floor-plane ray `o + s·d`, sorted by entry, up to the first
/// floor-to-ceiling wall (which hides everything behind it).
fn column_crossings(world: &World, o: WorldPoint, d: WorldPoint, ceiling: f64, out: &mut Vec<Crossing>) {
    out.clear();
    world.ray_prisms(o, d, FAR, |pi, s_max| {
        let pr = &world.prisms[pi];
        match pr.rect.ray_interval(o, d) {
            Some((s_in, s_out, n_in)) if s_in <= s_max => {
                out.push(Crossing { s_in, s_out, n_in, prism: pi as u32 });
                if pr.surface == Surface::Wall && pr.z0 <= 0.0 && pr.z1 >= ceiling && s_in >= 0.0 {
                    s_in
                } else {
                    s_max
                }
            }
            _ => s_max,
        }
    });
    out.sort_unstable_by(|x, y| x.s_in.total_cmp(&y.s_in));
}

/// The three output images of a frame being written, and which objects they show.
struct Canvas<'a> {
    world: &'a World,
    /// Whether `rgb` is written, and the depth sensor's range.
    colour: bool,
    min_depth: f32,
    max_depth: f32,
    /// The camera's floor position and height.
    o: WorldPoint,
    h: f64,
    rgb: Vec<u8>,
    depth: Vec<f32>,
    ids: Vec<u32>,
    /// Which of the scene's objects some pixel shows.
    seen: Vec<bool>,
}

impl Canvas<'_> {
    /// Writes pixel `i` from its ray `dir` and the nearest hit along it (inlined into each
    /// render loop: it runs once per pixel).
    #[inline(always)]
    fn write(&mut self, i: usize, dir: [f64; 3], hit: Hit) {
        let world = self.world;
        if let Hit3::Object(oi) = hit.what {
            self.seen[oi] = true;
        }
        let p = WorldPoint::new(self.o.x + hit.s * dir[0], self.o.y + hit.s * dir[1]);
        // Floor and ceiling exist only over the rooms: beyond the house (through a window
        // or an open outer doorway) there is nothing, and the depth sensor has no return.
        let mut room = None;
        if matches!(hit.what, Hit3::Floor | Hit3::Ceiling) {
            room = world.room_index_at(p);
            if room.is_none() && !world.is_indoors(p) {
                self.depth[i] = self.max_depth;
                if self.colour {
                    self.rgb[i * 3..i * 3 + 3].copy_from_slice(&EXTERIOR);
                }
                self.ids[i] = 0;
                return;
            }
        }
        self.depth[i] = (hit.s as f32).clamp(self.min_depth, self.max_depth);
        self.ids[i] = match hit.what {
            Hit3::Object(oi) => world.scene.objects[oi].id,
            _ => 0,
        };
        if self.colour {
            let room_type = room.map(|r| world.scene.rooms[r].room_type);
            let z = self.h + hit.s * dir[2];
            self.rgb[i * 3..i * 3 + 3].copy_from_slice(&shade(world, &hit, p, z, room_type));
        }
    }
}

/// Renders the RGB, depth and semantic images seen from `camera`.
pub fn render(world: &World, camera: &CameraPose, sensors: &SensorConfig) -> Frame {
    render_columns(world, camera, sensors, &|_| true)
}

/// [`render`], but for a level camera only the columns whose floor-plane direction `keep`
/// accepts are drawn (the others stay empty: no depth, no instance): each drawn pixel is the
/// full render's. For the questions that look in a few directions only (is the goal in
/// this frame?). A tilted camera draws every column.
pub fn render_columns(
    world: &World,
    camera: &CameraPose,
    sensors: &SensorConfig,
    keep: &dyn Fn(WorldPoint) -> bool,
) -> Frame {
    let k = sensors.intrinsics();
    let (w, hgt) = (k.width as usize, k.height as usize);
    let o = camera.pose.position;
    let h = camera.height;
    let mut canvas = Canvas {
        world,
        colour: sensors.colour,
        min_depth: sensors.min_depth,
        max_depth: sensors.max_depth,
        o,
        h,
        rgb: vec![0u8; if sensors.colour { w * hgt * 3 } else { 0 }],
        depth: vec![0f32; w * hgt],
        ids: vec![0u32; w * hgt],
        seen: vec![false; world.scene.objects.len()],
    };
    let ceiling = world.scene.wall_height;
    let level = camera.pitch.abs() < 1e-9;
    let basis = Basis::new(camera);
    let focal = k.focal();
    let col_a: Vec<f64> = (0..w).map(|u| (u as f64 + 0.5 - w as f64 / 2.0) / focal).collect();
    let row_b: Vec<f64> = (0..hgt).map(|v| (v as f64 + 0.5 - hgt as f64 / 2.0) / focal).collect();
    if level {
        // Columns are processed in tiles, rows outer within a tile, so the three output
        // images are written a cache line at a time rather than one column (480 lines) at a
        // time. A level camera's rays of one column share their floor-plane direction, so
        // the column's prism crossings are found once and serve all its rows.
        let mut tile_crossings: Vec<Vec<Crossing>> = (0..TILE).map(|_| Vec::with_capacity(64)).collect();
        let mut kept = [true; TILE];
        for tile in (0..w).step_by(TILE) {
            let cols = tile..(tile + TILE).min(w);
            for ((u, crossings), kept) in cols.clone().zip(tile_crossings.iter_mut()).zip(kept.iter_mut()) {
                let d = basis.ray(col_a[u], 0.0);
                let d = WorldPoint::new(d[0], d[1]);
                *kept = keep(d);
                if *kept {
                    column_crossings(world, o, d, ceiling, crossings);
                }
            }
            if !kept[..cols.len()].iter().any(|k| *k) {
                continue;
            }
            for (v, &b) in row_b.iter().enumerate() {
                for ((u, crossings), _) in cols.clone().zip(&tile_crossings).zip(&kept).filter(|(_, k)| **k) {
                    let dir = basis.ray(col_a[u], b);
                    let mut best = floor_or_ceiling(h, dir[2], ceiling);
                    for c in crossings {
                        if c.s_in > best.s {
                            break;
                        }
                        let pr = &world.prisms[c.prism as usize];
                        if let Some((s, normal)) = hit_prism(pr.z0, pr.z1, c.s_in, c.s_out, c.n_in, h, dir[2]) {
                            if s < best.s {
                                best = Hit { s, normal, what: surface_hit(pr.surface) };
                            }
                        }
                    }
                    canvas.write(v * w + u, dir, best);
                }
            }
        }
    } else {
        // A tilted camera, row by row: a row's rays and their floor or ceiling, then the
        // prisms of their direction bins, all rays of the row at once, then the pixels.
        let bins = DirectionBins::new(world, o);
        let mut dirs = vec![[0.0f64; 3]; w];
        let mut hits = vec![NO_HIT; w];
        for (v, &b) in row_b.iter().enumerate() {
            for ((dir, best), &a) in dirs.iter_mut().zip(hits.iter_mut()).zip(&col_a) {
                *dir = basis.ray(a, b);
                *best = floor_or_ceiling(h, dir[2], ceiling);
            }
            bins.trace_all(world, h, &dirs, &mut hits);
            for (u, (&dir, &hit)) in dirs.iter().zip(&hits).enumerate() {
                canvas.write(v * w + u, dir, hit);
            }
        }
    }
    let Canvas { rgb, depth, ids, seen, .. } = canvas;
    let mut categories: Vec<(u32, Category)> =
        world.scene.objects.iter().zip(&seen).filter(|(_, s)| **s).map(|(o, _)| (o.id, o.category)).collect();
    categories.sort_unstable_by_key(|(id, _)| *id);
    Frame {
        rgb: if sensors.colour {
            RgbImage { width: k.width, height: k.height, data: rgb }
        } else {
            RgbImage::new(0, 0)
        },
        depth: DepthImage {
            width: k.width,
            height: k.height,
            data: depth.into(),
            min: sensors.min_depth,
            max: sensors.max_depth,
        },
        semantic: SemanticImage { width: k.width, height: k.height, ids: ids.into(), categories },
    }
}

/// The colour of the world outside the house (a pale sky), where the depth reads
/// "nothing in range".
pub const EXTERIOR: [u8; 3] = [196, 218, 236];

/// Light direction for the simple Lambert shading (from above, slightly north-east).
const LIGHT: [f64; 3] = [0.32, 0.45, 0.83];

/// The colour of a hit at floor-plane point `p`, height `z`; `room` is the room type under
/// a floor hit (its tint).
#[inline(always)]
fn shade(world: &World, hit: &Hit, p: WorldPoint, z: f64, room: Option<RoomType>) -> [u8; 3] {
    let base = match hit.what {
        Hit3::Floor => {
            let tint = room.map(room_colour).unwrap_or([120.0, 120.0, 120.0]);
            // 0.5 m tiles make motion and distance readable.
            let checker = (floor(p.x * 2.0) as i64 + floor(p.y * 2.0) as i64) & 1 == 0;
            let k = if checker { 1.0 } else { 0.9 };
            [tint[0] * k, tint[1] * k, tint[2] * k]
        }
        Hit3::Ceiling => [236.0, 236.0, 230.0],
        Hit3::Wall => {
            // A darker skirting band at the bottom of walls marks where wall meets floor.
            if z < 0.08 {
                [120.0, 105.0, 90.0]
            } else {
                [205.0, 195.0, 178.0]
            }
        }
        Hit3::Object(oi) => {
            let c = category_colour(world.category(oi));
            [f64::from(c[0]), f64::from(c[1]), f64::from(c[2])]
        }
    };
    let n = hit.normal;
    let lambert = (n[0] * LIGHT[0] + n[1] * LIGHT[1] + n[2] * LIGHT[2]).abs() as f32;
    // In f32: a colour channel needs 8 bits, and the single-precision divide is the
    // cheaper one in this per-pixel path.
    let light = (0.55 + 0.45 * lambert) / (1.0 + 0.03 * hit.s as f32);
    [(base[0] as f32 * light) as u8, (base[1] as f32 * light) as u8, (base[2] as f32 * light) as u8]
}

/// Floor colour of a room type (light, so objects stand out).
pub fn room_colour(t: RoomType) -> [f64; 3] {
    match t {
        RoomType::LivingRoom => [196.0, 168.0, 128.0],
        RoomType::Kitchen => [190.0, 190.0, 200.0],
        RoomType::DiningRoom => [180.0, 150.0, 115.0],
        RoomType::Bedroom => [170.0, 180.0, 200.0],
        RoomType::Bathroom => [200.0, 215.0, 215.0],
        RoomType::Hallway => [175.0, 160.0, 145.0],
        RoomType::Office => [160.0, 170.0, 150.0],
        RoomType::Laundry => [205.0, 200.0, 185.0],
        RoomType::Gym => [140.0, 140.0, 150.0],
        RoomType::Closet => [185.0, 175.0, 160.0],
    }
}

/// The colour objects of a category are painted with: saturated hues spread by the
/// golden angle, so neighbouring categories differ.
#[inline]
pub fn category_colour(c: Category) -> [u8; 3] {
    static TABLE: std::sync::OnceLock<Vec<[u8; 3]>> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| (0..Category::ALL.len()).map(hue_colour).collect());
    table[c as usize]
}

fn hue_colour(i: usize) -> [u8; 3] {
    let i = i as f64;
    let hue = (i * 0.618_033_988_75).fract() * 6.0;
    let (s, v) = (0.65, if (i as usize).is_multiple_of(2) { 0.85 } else { 0.65 });
    let x = 1.0 - (hue % 2.0 - 1.0).abs();
    let (r, g, b) = match hue as u32 {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    let m = v * (1.0 - s);
    let to = |c: f64| ((m + c * v * s) * 255.0) as u8;
    [to(r), to(g), to(b)]
}

#[cfg(test)]
mod tests;
