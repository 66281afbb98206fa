//! One floor of a semantic map as a `topvnav-scene/1` scene.
//!
//! The maps draw no walls: a cell is floor, or part of a named object, or something else in
//! the way. The scene is built as a person reading the map would build it:
//!
//! 1. **Floor.** The floor channel grown by [`ImportConfig::growth`] (0.10 m: SemExp's own
//!    planner grows it by a disk of 2 cells before planning), plus the named objects' cells
//!    (furniture stands on the floor), plus every pocket they enclose. Each connected part of
//!    at least [`ImportConfig::min_floor_area`] becomes one room, its outline traced along the
//!    cells' edges (parts touching only at a corner are joined by filling one cell of the
//!    corner); parts with less floor are dropped and counted (with the objects on them).
//! 2. **Walls.** The cells just outside the floor (touching it, diagonals included) are
//!    covered by rectangles, each a wall piece along its long side, one cell (5 cm) thick
//!    where the boundary is one cell wide.
//! 3. **Obstacles.** Enclosed pockets that are neither floor nor a named object (a table
//!    the map has no channel for, a cabinet, the cells of a cup or book on it) are covered by
//!    rectangles too, each an unnamed obstacle [`FURNITURE_HEIGHT`] tall; a pocket long and
//!    thin ([`THIN_WALL`], [`LONG_WALL`]: a wall inside the floor) or larger than
//!    [`UNSEEN_AREA`] (space the scan never saw into) becomes wall pieces of the full height.
//! 4. **Objects.** Every 8-connected part of a category channel with a name of ours
//!    ([`category_of`]) is one object: a box over the part's bounding cells, with the height
//!    and elevation of its category. Parts of categories with no name of ours are counted in
//!    [`ImportReport::unmapped`], never silently dropped.

use crate::map::SemanticMap;
use std::collections::BTreeMap;
use std::collections::HashMap;
use topvnav_core::{Category, WorldPoint};
use topvnav_sim::scene::{Object, ObjectBox, Room, RoomType, Scene, Wall, SCENE_FORMAT};

/// How a map becomes a scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImportConfig {
    /// The floor channel is grown by this, metres (SemExp's planner: a disk of 2 cells).
    pub growth: f64,
    /// Floor parts with less grown floor than this are dropped, square metres.
    pub min_floor_area: f64,
    /// Height of the walls, metres.
    pub wall_height: f64,
}

impl Default for ImportConfig {
    fn default() -> Self {
        Self { growth: 0.10, min_floor_area: 0.5, wall_height: 2.6 }
    }
}

/// The height and elevation (the bottom's height above the floor) of each category the
/// SemExp maps name, metres: typical of the furniture (a dining table's top at 0.75 m, a fridge
/// 1.8 m); the maps give none. Other categories of ours stand 0.8 m tall on the floor.
pub const HEIGHTS: &[(Category, f64, f64)] = &[
    (Category::Chair, 0.9, 0.0),
    (Category::Sofa, 0.85, 0.0),
    (Category::Plant, 0.8, 0.0),
    (Category::Bed, 0.55, 0.0),
    (Category::Toilet, 0.75, 0.0),
    (Category::TvMonitor, 0.6, 0.5),
    (Category::Table, 0.75, 0.0),
    (Category::Stove, 0.9, 0.0),
    (Category::Sink, 0.9, 0.0),
    (Category::Refrigerator, 1.8, 0.0),
];

/// The category of ours ([`Category::from_dataset_name`]: `couch` is `sofa`), height and
/// elevation ([`HEIGHTS`]) of a source category; None when it has no name of ours.
pub fn category_of(name: &str) -> Option<(Category, f64, f64)> {
    let c = Category::from_dataset_name(name)?;
    let (h, e) = HEIGHTS.iter().find(|(k, ..)| *k == c).map_or((0.8, 0.0), |&(_, h, e)| (h, e));
    Some((c, h, e))
}

/// What an import did, for its report.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImportReport {
    /// Objects made, by category of ours.
    pub objects: BTreeMap<String, usize>,
    /// Parts of source categories with no name of ours, by source name.
    pub unmapped: BTreeMap<String, usize>,
    /// Parts of named categories outside every kept room (on a dropped floor part).
    pub objects_off_floor: usize,
    /// Rooms (connected floor parts kept).
    pub rooms: usize,
    /// Floor parts dropped as smaller than the minimum.
    pub dropped_parts: usize,
    /// Wall pieces along the floor's boundary and inside it.
    pub walls: usize,
    /// Unnamed low obstacles inside the floor (furniture without a category).
    pub obstacles: usize,
    /// Floor area of the kept rooms, square metres (the grown floor and what stands on it).
    pub floor_area: f64,
}

/// Why a map gave no scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImportError {
    /// No floor part is large enough.
    #[error("no floor part of at least {0} m² (the floor channel is empty or in crumbs)")]
    NoFloor(f64),
    /// The scene built does not load (a limit of the format).
    #[error("the scene built does not load: {0}")]
    Invalid(String),
}

/// A scene and what making it did.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The scene.
    pub scene: Scene,
    /// The report.
    pub report: ImportReport,
}

/// A category's part: the category of ours, height, elevation and its cells.
type ObjectPart = (Category, f64, f64, Vec<(usize, usize)>);

/// A row-major grid of flags.
#[derive(Clone)]
struct Grid {
    rows: usize,
    cols: usize,
    v: Vec<bool>,
}

impl Grid {
    fn new(rows: usize, cols: usize) -> Self {
        Self { rows, cols, v: vec![false; rows * cols] }
    }
    fn at(&self, r: isize, c: isize) -> bool {
        r >= 0
            && c >= 0
            && (r as usize) < self.rows
            && (c as usize) < self.cols
            && self.v[r as usize * self.cols + c as usize]
    }
    fn set(&mut self, r: usize, c: usize, b: bool) {
        self.v[r * self.cols + c] = b;
    }
}

/// The cells within `radius` cells (Euclidean, as skimage's `disk`) of a set cell.
fn dilate(g: &Grid, radius: isize) -> Grid {
    let mut out = g.clone();
    let offsets: Vec<(isize, isize)> = (-radius..=radius)
        .flat_map(|dr| (-radius..=radius).map(move |dc| (dr, dc)))
        .filter(|(dr, dc)| dr * dr + dc * dc <= radius * radius)
        .collect();
    for r in 0..g.rows {
        for c in 0..g.cols {
            if g.v[r * g.cols + c] {
                for (dr, dc) in &offsets {
                    let (nr, nc) = (r as isize + dr, c as isize + dc);
                    if nr >= 0 && nc >= 0 && (nr as usize) < g.rows && (nc as usize) < g.cols {
                        out.set(nr as usize, nc as usize, true);
                    }
                }
            }
        }
    }
    out
}

/// Connected parts of the set cells (4 or 8 neighbours), each as its cells.
fn parts(g: &Grid, eight: bool) -> Vec<Vec<(usize, usize)>> {
    let mut seen = vec![false; g.v.len()];
    let mut out = Vec::new();
    let n4: &[(isize, isize)] = &[(-1, 0), (1, 0), (0, -1), (0, 1)];
    let n8: &[(isize, isize)] = &[(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)];
    let ns = if eight { n8 } else { n4 };
    for start in 0..g.v.len() {
        if !g.v[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let mut part = Vec::new();
        while let Some(i) = stack.pop() {
            let (r, c) = (i / g.cols, i % g.cols);
            part.push((r, c));
            for (dr, dc) in ns {
                let (nr, nc) = (r as isize + dr, c as isize + dc);
                if g.at(nr, nc) {
                    let j = nr as usize * g.cols + nc as usize;
                    if !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        out.push(part);
    }
    out
}

/// The set cells covered by rectangles `(r0, c0, r1, c1)` (exclusive ends): maximal runs of
/// a row, each stacked onto identical runs of the rows below.
fn rectangles(g: &Grid) -> Vec<(usize, usize, usize, usize)> {
    let mut used = vec![false; g.v.len()];
    let mut out = Vec::new();
    for r in 0..g.rows {
        let mut c = 0;
        while c < g.cols {
            if !g.v[r * g.cols + c] || used[r * g.cols + c] {
                c += 1;
                continue;
            }
            let c0 = c;
            while c < g.cols && g.v[r * g.cols + c] && !used[r * g.cols + c] {
                c += 1;
            }
            let c1 = c;
            let mut r1 = r + 1;
            let row_free =
                |rr: usize, used: &[bool]| (c0..c1).all(|cc| g.v[rr * g.cols + cc] && !used[rr * g.cols + cc]);
            // Stack only identical runs (the run must end where this one does).
            while r1 < g.rows
                && row_free(r1, &used)
                && (c0 == 0 || !g.v[r1 * g.cols + c0 - 1] || used[r1 * g.cols + c0 - 1])
                && (c1 == g.cols || !g.v[r1 * g.cols + c1] || used[r1 * g.cols + c1])
            {
                r1 += 1;
            }
            for rr in r..r1 {
                for cc in c0..c1 {
                    used[rr * g.cols + cc] = true;
                }
            }
            out.push((r, c0, r1, c1));
        }
    }
    out
}

/// Fills one cell of every 2 × 2 block whose set cells touch only at the corner, so that
/// every part's outline is a simple polygon. Returns the cells filled.
fn fill_pinches(g: &mut Grid) -> Vec<(usize, usize)> {
    let mut filled = Vec::new();
    loop {
        let mut changed = false;
        for r in 0..g.rows.saturating_sub(1) {
            for c in 0..g.cols.saturating_sub(1) {
                let (ri, ci) = (r as isize, c as isize);
                let (a, b, d, e) = (g.at(ri, ci), g.at(ri, ci + 1), g.at(ri + 1, ci), g.at(ri + 1, ci + 1));
                if (a && e && !b && !d) || (b && d && !a && !e) {
                    let (fr, fc) = if a { (r, c + 1) } else { (r, c) };
                    g.set(fr, fc, true);
                    filled.push((fr, fc));
                    changed = true;
                }
            }
        }
        if !changed {
            return filled;
        }
    }
}

/// The outline of one 4-connected part without holes, as grid corners `(row, col)`, along
/// the cells' edges, without collinear corners.
fn outline(g: &Grid, part: &[(usize, usize)]) -> Vec<(usize, usize)> {
    // Directed boundary edges, the part on their left in (row, col) space.
    let mut next: HashMap<(usize, usize), (usize, usize)> = HashMap::new();
    for &(r, c) in part {
        let (ri, ci) = (r as isize, c as isize);
        if !g.at(ri - 1, ci) {
            next.insert((r, c + 1), (r, c));
        }
        if !g.at(ri + 1, ci) {
            next.insert((r + 1, c), (r + 1, c + 1));
        }
        if !g.at(ri, ci - 1) {
            next.insert((r, c), (r + 1, c));
        }
        if !g.at(ri, ci + 1) {
            next.insert((r + 1, c + 1), (r, c + 1));
        }
    }
    let Some(&start) = next.keys().min() else { return Vec::new() };
    let mut loop_pts = vec![start];
    let mut at = next[&start];
    while at != start && loop_pts.len() <= next.len() {
        loop_pts.push(at);
        at = next[&at];
    }
    let n = loop_pts.len();
    (0..n)
        .filter(|&k| {
            let (a, b, c) = (loop_pts[(k + n - 1) % n], loop_pts[k], loop_pts[(k + 1) % n]);
            let (d1, d2) = (
                (b.0 as i64 - a.0 as i64, b.1 as i64 - a.1 as i64),
                (c.0 as i64 - b.0 as i64, c.1 as i64 - b.1 as i64),
            );
            d1.0 * d2.1 - d1.1 * d2.0 != 0
        })
        .map(|k| loop_pts[k])
        .collect()
}

/// Ramer–Douglas–Peucker on a closed polygon: corners farther than `eps` from the line
/// between their kept neighbours stay, so a staircase of cells along a diagonal wall becomes
/// one edge while the corners of rooms remain.
fn simplify(points: &[(f64, f64)], eps: f64) -> Vec<(f64, f64)> {
    fn rdp(p: &[(f64, f64)], eps: f64, out: &mut Vec<(f64, f64)>) {
        let (a, b) = (p[0], p[p.len() - 1]);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len = dx.hypot(dy);
        let dist = |q: &(f64, f64)| {
            if len < 1e-12 {
                (q.0 - a.0).hypot(q.1 - a.1)
            } else {
                ((q.0 - a.0) * dy - (q.1 - a.1) * dx).abs() / len
            }
        };
        let far = (1..p.len().saturating_sub(1)).max_by(|&i, &j| dist(&p[i]).total_cmp(&dist(&p[j])));
        match far {
            Some(k) if dist(&p[k]) > eps => {
                rdp(&p[..=k], eps, out);
                out.pop();
                rdp(&p[k..], eps, out);
            }
            _ => out.extend([a, b]),
        }
    }
    if points.len() < 4 {
        return points.to_vec();
    }
    // Split the loop at its first corner and the corner farthest from it.
    let far = (1..points.len())
        .max_by(|&i, &j| {
            let d = |k: usize| (points[k].0 - points[0].0).hypot(points[k].1 - points[0].1);
            d(i).total_cmp(&d(j))
        })
        .unwrap_or(1);
    let mut closed: Vec<(f64, f64)> = points.to_vec();
    closed.push(points[0]);
    let mut out = Vec::new();
    rdp(&closed[..=far], eps, &mut out);
    out.pop();
    rdp(&closed[far..], eps, &mut out);
    out.pop();
    if out.len() >= 3 {
        out
    } else {
        points.to_vec()
    }
}

/// The height of furniture the map has no name for, metres: a table's, a counter's, a low
/// cabinet's (the maps give no heights).
pub const FURNITURE_HEIGHT: f64 = 0.8;

/// A pocket at most this wide (metres) and at least [`LONG_WALL`] long is a wall.
pub const THIN_WALL: f64 = 0.3;

/// See [`THIN_WALL`], metres.
pub const LONG_WALL: f64 = 1.0;

/// A pocket larger than this (square metres) is space the scan never saw into: full height.
pub const UNSEEN_AREA: f64 = 4.0;

/// How far a simplified outline may stray from the cells' edges, cells.
const OUTLINE_TOLERANCE: f64 = 0.75;

/// Builds the scene of one floor of `map` (the module's four steps). Room outlines are
/// simplified ([`OUTLINE_TOLERANCE`]); where that makes a polygon the format rejects, the
/// exact outlines are kept.
pub fn import(map: &SemanticMap, cfg: &ImportConfig) -> Result<Imported, ImportError> {
    match import_with(map, cfg, OUTLINE_TOLERANCE) {
        Err(ImportError::Invalid(_)) => import_with(map, cfg, 0.0),
        done => done,
    }
}

fn import_with(map: &SemanticMap, cfg: &ImportConfig, tolerance: f64) -> Result<Imported, ImportError> {
    let (rows, cols, res) = (map.rows, map.cols, map.resolution);
    let mut report = ImportReport::default();
    let floor = Grid { rows, cols, v: map.floor_cells.clone() };
    // Named objects' cells, and the parts of each channel.
    let mut named = Grid::new(rows, cols);
    let mut object_parts: Vec<ObjectPart> = Vec::new();
    for (name, cells) in &map.channels {
        let g = Grid { rows, cols, v: cells.clone() };
        let ps = parts(&g, true);
        match category_of(name) {
            Some((c, h, e)) => {
                for (i, &v) in cells.iter().enumerate() {
                    named.v[i] |= v;
                }
                object_parts.extend(ps.into_iter().map(|p| (c, h, e, p)));
            }
            None if !ps.is_empty() => *report.unmapped.entry(name.clone()).or_default() += ps.len(),
            None => {}
        }
    }
    // 1. The floor: grown, with what stands on it, pockets filled.
    let grown = dilate(&floor, (cfg.growth / res).round() as isize);
    let mut solid = grown.clone();
    for (i, &v) in named.v.iter().enumerate() {
        solid.v[i] |= v;
    }
    let mut outside = Grid { rows, cols, v: solid.v.iter().map(|&s| !s).collect() };
    let border_parts = parts(&outside, false);
    let mut reached = Grid::new(rows, cols);
    for p in border_parts.iter().filter(|p| p.iter().any(|&(r, c)| r == 0 || c == 0 || r + 1 == rows || c + 1 == cols))
    {
        for &(r, c) in p {
            reached.set(r, c, true);
        }
    }
    outside = reached;
    let mut inside = Grid { rows, cols, v: outside.v.iter().map(|&o| !o).collect() };
    let pinched = fill_pinches(&mut inside);
    let cell_area = res * res;
    let mut kept = Grid::new(rows, cols);
    let mut rooms = Vec::new();
    for part in parts(&inside, false) {
        // Floor to stand on, not only the cells of what stands there (a fridge the floor
        // channel never reached).
        let floor_cells = part.iter().filter(|&&(r, c)| grown.v[r * cols + c]).count();
        if (floor_cells as f64) * cell_area < cfg.min_floor_area {
            report.dropped_parts += 1;
            continue;
        }
        for &(r, c) in &part {
            kept.set(r, c, true);
        }
        report.floor_area += part.len() as f64 * cell_area;
        rooms.push(part);
    }
    if rooms.is_empty() {
        return Err(ImportError::NoFloor(cfg.min_floor_area));
    }
    let corner = |(r, c): (usize, usize)| {
        let centre = map.cell_centre(r, c);
        WorldPoint::new(centre.x - res / 2.0, centre.y + res / 2.0)
    };
    let scene_rooms: Vec<Room> = rooms
        .iter()
        .map(|part| {
            let exact: Vec<(f64, f64)> = outline(&kept, part).into_iter().map(|(r, c)| (r as f64, c as f64)).collect();
            let kept_corners = if tolerance > 0.0 { simplify(&exact, tolerance) } else { exact };
            let polygon = kept_corners
                .into_iter()
                .map(|(r, c)| {
                    let at = corner((r.floor() as usize, c.floor() as usize));
                    // Corners on whole cell edges: the fractional part is 0 (outline corners).
                    WorldPoint::new(at.x + (r - r.floor()) * res, at.y - (c - c.floor()) * res)
                })
                .collect();
            Room { room_type: RoomType::LivingRoom, polygon }
        })
        .collect();
    report.rooms = scene_rooms.len();
    // 2. Walls along the boundary; 3. obstacles inside.
    let mut ring = Grid::new(rows, cols);
    for r in 0..rows {
        for c in 0..cols {
            if kept.v[r * cols + c] {
                continue;
            }
            let (ri, ci) = (r as isize, c as isize);
            if (-1..=1).any(|dr| (-1..=1).any(|dc| kept.at(ri + dr, ci + dc))) {
                ring.set(r, c, true);
            }
        }
    }
    let mut pockets = Grid::new(rows, cols);
    for i in 0..rows * cols {
        pockets.v[i] = kept.v[i] && !grown.v[i] && !named.v[i];
    }
    for &(r, c) in &pinched {
        if kept.v[r * cols + c] {
            pockets.set(r, c, true);
        }
    }
    let piece = |(r0, c0, r1, c1): (usize, usize, usize, usize)| {
        // Cell corners of the rectangle in our frame: rows east, columns south.
        let (a, b) = (corner((r0, c0)), corner((r1, c1)));
        let (w, h) = ((b.x - a.x).abs(), (b.y - a.y).abs());
        let mid = WorldPoint::new((a.x + b.x) / 2.0, (a.y + b.y) / 2.0);
        let (t, half) = (w.min(h), (w.max(h) - w.min(h)).max(0.01) / 2.0);
        let (from, to) = if w >= h {
            (WorldPoint::new(mid.x - half, mid.y), WorldPoint::new(mid.x + half, mid.y))
        } else {
            (WorldPoint::new(mid.x, mid.y - half), WorldPoint::new(mid.x, mid.y + half))
        };
        Wall { from, to, thickness: Some(t) }
    };
    let mut walls: Vec<Wall> = rectangles(&ring).into_iter().map(piece).collect();
    report.walls = walls.len();
    // A pocket long and thin is a wall standing inside the floor, a large one space the scan
    // never saw into: both full height. The rest is furniture the map has no name for.
    let (mut tall, mut low) = (Grid::new(rows, cols), Grid::new(rows, cols));
    for part in parts(&pockets, true) {
        let (r0, r1) = (part.iter().map(|p| p.0).min().unwrap_or(0), part.iter().map(|p| p.0).max().unwrap_or(0) + 1);
        let (c0, c1) = (part.iter().map(|p| p.1).min().unwrap_or(0), part.iter().map(|p| p.1).max().unwrap_or(0) + 1);
        let (a, b) = (((r1 - r0) as f64) * res, ((c1 - c0) as f64) * res);
        let wall_like = a.min(b) <= THIN_WALL && a.max(b) >= LONG_WALL;
        let unseen = part.len() as f64 * cell_area > UNSEEN_AREA;
        let into = if wall_like || unseen { &mut tall } else { &mut low };
        for (r, c) in part {
            into.set(r, c, true);
        }
    }
    let inner_walls: Vec<Wall> = rectangles(&tall).into_iter().map(piece).collect();
    report.walls += inner_walls.len();
    walls.extend(inner_walls);
    let obstacles: Vec<ObjectBox> = rectangles(&low)
        .into_iter()
        .map(|(r0, c0, r1, c1)| {
            let (a, b) = (corner((r0, c0)), corner((r1, c1)));
            ObjectBox {
                center: WorldPoint::new((a.x + b.x) / 2.0, (a.y + b.y) / 2.0),
                size: [(b.x - a.x).abs(), (b.y - a.y).abs(), FURNITURE_HEIGHT],
                yaw: 0.0,
                elevation: 0.0,
            }
        })
        .collect();
    report.obstacles = obstacles.len();
    // 4. Objects.
    let mut objects = Vec::new();
    for (category, height, elevation, part) in object_parts {
        let on_floor: Vec<(usize, usize)> = part.into_iter().filter(|&(r, c)| kept.v[r * cols + c]).collect();
        if on_floor.is_empty() {
            report.objects_off_floor += 1;
            continue;
        }
        let (r0, r1) =
            (on_floor.iter().map(|p| p.0).min().unwrap_or(0), on_floor.iter().map(|p| p.0).max().unwrap_or(0) + 1);
        let (c0, c1) =
            (on_floor.iter().map(|p| p.1).min().unwrap_or(0), on_floor.iter().map(|p| p.1).max().unwrap_or(0) + 1);
        let (a, b) = (corner((r0, c0)), corner((r1, c1)));
        let mut center = WorldPoint::new((a.x + b.x) / 2.0, (a.y + b.y) / 2.0);
        // The box's centre must be on the floor: for a part shaped like an L around a
        // pocket, its own cell nearest the centre.
        if !map.cell_of(center).is_some_and(|(r, c)| kept.v[r * cols + c]) {
            if let Some(&(r, c)) = on_floor.iter().min_by(|p, q| {
                map.cell_centre(p.0, p.1).distance(center).total_cmp(&map.cell_centre(q.0, q.1).distance(center))
            }) {
                center = map.cell_centre(r, c);
            }
        }
        objects.push(Object {
            id: objects.len() as u32 + 1,
            category,
            boxes: vec![ObjectBox {
                center,
                size: [(b.x - a.x).abs(), (b.y - a.y).abs(), height],
                yaw: 0.0,
                elevation,
            }],
        });
        *report.objects.entry(category.name().to_string()).or_default() += 1;
    }
    let scene = Scene {
        format: SCENE_FORMAT.to_string(),
        name: format!("{} floor {}", map.scene, map.floor),
        wall_height: cfg.wall_height,
        wall_thickness: res,
        rooms: scene_rooms,
        walls,
        doors: Vec::new(),
        windows: Vec::new(),
        objects,
        obstacles,
    };
    // What is written must load.
    Scene::from_json(&scene.to_json(), &scene.name).map_err(|e| ImportError::Invalid(e.to_string()))?;
    Ok(Imported { scene, report })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(rows: &[&str]) -> Grid {
        let cols = rows[0].len();
        Grid { rows: rows.len(), cols, v: rows.iter().flat_map(|r| r.bytes().map(|b| b == b'#')).collect() }
    }

    #[test]
    fn an_l_shaped_part_traces_to_its_six_corners() {
        let g = grid(&["##..", "##..", "####"]);
        let part = &parts(&g, false)[0];
        let mut o = outline(&g, part);
        o.sort();
        assert_eq!(o, vec![(0, 0), (0, 2), (2, 2), (2, 4), (3, 0), (3, 4)]);
    }

    #[test]
    fn rectangles_cover_exactly_the_set_cells() {
        let g = grid(&["###.", "###.", "#..#", "####"]);
        let rects = rectangles(&g);
        let mut covered = Grid::new(4, 4);
        for (r0, c0, r1, c1) in &rects {
            for r in *r0..*r1 {
                for c in *c0..*c1 {
                    assert!(!covered.v[r * 4 + c], "cell ({r}, {c}) covered twice");
                    covered.set(r, c, true);
                }
            }
        }
        assert!(covered.v == g.v);
        // Two identical runs stack into one rectangle.
        assert!(rects.contains(&(0, 0, 2, 3)), "{rects:?}");
    }

    #[test]
    fn a_diagonal_pinch_gets_one_cell_and_a_disk_of_two_has_thirteen() {
        let mut g = grid(&["#.", ".#"]);
        assert_eq!(fill_pinches(&mut g), vec![(0, 1)]);
        assert_eq!(parts(&g, false).len(), 1);
        let mut one = Grid::new(7, 7);
        one.set(3, 3, true);
        assert_eq!(dilate(&one, 2).v.iter().filter(|&&b| b).count(), 13);
    }
}
