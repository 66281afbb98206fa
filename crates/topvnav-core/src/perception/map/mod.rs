//! The agent's top-view map M_t (paper, "Adaptive Visual Prompt Generation"): depth and pose
//! turned into a grid of unknown / navigable / obstacle cells, plus which cells were seen.
//!
//! One transform relates world metres and cells, [`MapGeometry`]: cell `(row, col)` covers
//! `x ∈ [origin.x + col/res, origin.x + (col+1)/res)` and `y ∈ [origin.y + row/res, …)`,
//! so rows grow north and columns east. The map is centred on the agent's start.

use crate::geometry::WorldPoint;
use crate::perception::observation::Observation;
use serde::{Deserialize, Serialize};

/// A cell of the top-view map: `row` counts north, `col` counts east from the map's
/// lower-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    /// Row, northwards.
    pub row: i32,
    /// Column, eastwards.
    pub col: i32,
}

impl Cell {
    /// A cell from its row and column.
    pub const fn new(row: i32, col: i32) -> Self {
        Self { row, col }
    }
}

/// Settings of the map and of how depth becomes cells; defaults are the paper's map
/// (1000 × 1000 cells at 20 cells per metre) with Habitat's sensor heights.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapConfig {
    /// Cells along each side.
    pub size: u32,
    /// Cells per metre.
    pub cells_per_meter: f64,
    /// Points lower than this above the floor are floor (navigable), metres.
    pub floor_height: f64,
    /// Points from `floor_height` up to this height are obstacles (the agent's body), metres.
    pub obstacle_height: f64,
    /// Use every n-th pixel in each direction of the depth image.
    pub stride: u32,
    /// Cells within this radius of the agent are known free (it stands there), metres.
    pub footprint_radius: f64,
    /// Whether a cell seen only above the agent's body (a door's lintel, a wall's top
    /// behind furniture: explored, but neither floor nor obstacle) counts as unknown for
    /// frontiers. Off, a doorway seen from afar, its floor out of view, closes the room:
    /// no frontier is left at it, and an agent exploring by frontiers gives up early.
    pub unseen_floor_is_frontier: bool,
}

impl Default for MapConfig {
    fn default() -> Self {
        Self {
            size: 1000,
            cells_per_meter: 20.0,
            floor_height: 0.1,
            obstacle_height: 0.95,
            stride: 4,
            footprint_radius: 0.2,
            unseen_floor_is_frontier: false,
        }
    }
}

/// The world ↔ cell transform of a map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MapGeometry {
    /// World position of the lower-left corner of cell (0, 0).
    pub origin: WorldPoint,
    /// Cells per metre.
    pub cells_per_meter: f64,
    /// Cells along each side.
    pub size: u32,
}

impl MapGeometry {
    /// The cell containing `p`, if it is on the map.
    #[inline]
    pub fn cell_of(&self, p: WorldPoint) -> Option<Cell> {
        let col = crate::geometry::floor((p.x - self.origin.x) * self.cells_per_meter);
        let row = crate::geometry::floor((p.y - self.origin.y) * self.cells_per_meter);
        let n = f64::from(self.size);
        (col >= 0.0 && row >= 0.0 && col < n && row < n).then_some(Cell::new(row as i32, col as i32))
    }

    /// The (row, column) of the cell containing `p`, if it is on the map: [`Self::cell_of`]
    /// without the floors (on the map the offsets are non-negative, where truncation is the
    /// floor).
    #[inline]
    pub fn row_col_of(&self, p: WorldPoint) -> Option<(usize, usize)> {
        let col = (p.x - self.origin.x) * self.cells_per_meter;
        let row = (p.y - self.origin.y) * self.cells_per_meter;
        let n = f64::from(self.size);
        (col >= 0.0 && row >= 0.0 && col < n && row < n).then_some((row as usize, col as usize))
    }

    /// The world position of a cell's centre.
    #[inline]
    pub fn center(&self, c: Cell) -> WorldPoint {
        self.origin
            + WorldPoint::new(
                (f64::from(c.col) + 0.5) / self.cells_per_meter,
                (f64::from(c.row) + 0.5) / self.cells_per_meter,
            )
    }

    /// Whether a cell is on the map.
    #[inline]
    pub fn contains(&self, c: Cell) -> bool {
        c.row >= 0 && c.col >= 0 && (c.row as u32) < self.size && (c.col as u32) < self.size
    }

    /// Row-major index of an on-map cell.
    #[inline]
    pub fn index(&self, c: Cell) -> usize {
        c.row as usize * self.size as usize + c.col as usize
    }

    /// The cell of a row-major index.
    #[inline]
    pub fn cell_at(&self, i: usize) -> Cell {
        Cell::new((i / self.size as usize) as i32, (i % self.size as usize) as i32)
    }

    /// Side of a cell, metres.
    pub fn cell_size(&self) -> f64 {
        1.0 / self.cells_per_meter
    }

    /// Map coordinates of a world point: metres from the map's lower-left corner, the
    /// numbers the MLLM sees (always positive, the same at every zoom).
    pub fn to_map_coords(&self, p: WorldPoint) -> WorldPoint {
        p - self.origin
    }

    /// The world point of map coordinates.
    pub fn from_map_coords(&self, m: WorldPoint) -> WorldPoint {
        m + self.origin
    }

    /// Side of the whole map, metres.
    pub fn extent(&self) -> f64 {
        f64::from(self.size) / self.cells_per_meter
    }
}

/// Flags of one map cell.
pub mod cell_flags {
    /// The camera has seen this cell (floor, obstacle, or through it).
    pub const EXPLORED: u8 = 1;
    /// Floor was seen here: the agent may stand here.
    pub const FREE: u8 = 2;
    /// Something the agent's body would hit was seen here.
    pub const OBSTACLE: u8 = 4;
    /// The agent has stood here.
    pub const VISITED: u8 = 8;
    /// The agent collided here: treat as obstacle (set by the local policy).
    pub const BLOCKED: u8 = 16;
}

/// A running bounding box of cells, for marks made without [`TopViewMap::mark`].
#[derive(Debug, Clone, Copy)]
struct Bounds {
    r0: usize,
    c0: usize,
    r1: usize,
    c1: usize,
}

impl Default for Bounds {
    fn default() -> Self {
        Self { r0: usize::MAX, c0: usize::MAX, r1: 0, c1: 0 }
    }
}

impl Bounds {
    #[inline]
    fn add(&mut self, row: usize, col: usize) {
        self.r0 = self.r0.min(row);
        self.c0 = self.c0.min(col);
        self.r1 = self.r1.max(row);
        self.c1 = self.c1.max(col);
    }

    /// The box as (min row, min col, max row, max col), if any cell was added.
    fn cells(&self) -> Option<(i32, i32, i32, i32)> {
        (self.r0 <= self.r1).then_some((self.r0 as i32, self.c0 as i32, self.r1 as i32, self.c1 as i32))
    }
}

/// What classes a point of a depth frame: the depth sensor's range and the height bands
/// (below `floor_height` floor, below `obstacle_height` an obstacle, above that neither),
/// and the map's side in cells.
#[derive(Debug, Clone, Copy)]
struct Bands {
    /// Depths are surfaces from above this to below `far` ([`crate::perception::observation::DepthImage::surface_range`]).
    near: f64,
    far: f64,
    floor_height: f64,
    obstacle_height: f64,
    size: u32,
}

/// One image row's points, column by column: depth, height, squared horizontal distance
/// from the camera, and map coordinates in cells.
struct RowPoints<'a> {
    d: &'a [f64],
    z: &'a [f64],
    h2: &'a [f64],
    col: &'a [f64],
    row: &'a [f64],
}

/// What a frame's rows gather for [`TopViewMap::integrate_from`]: each column's nearest
/// obstacle and farthest floor point (squared horizontal distances), the obstacle cells as
/// (first column, cell index) to be marked column by column, and the box of cells marked.
struct Gathered {
    nearest_obstacle: Vec<f64>,
    farthest_floor: Vec<f64>,
    obstacles: Vec<(u32, u32)>,
    seen: Bounds,
}

impl Gathered {
    /// Classes each point of a row, keeps the columns' extremes and marks the map's `flags`:
    /// neighbouring pixels mostly fall in one cell, marked once; an obstacle is listed under
    /// the first column of its run, the earliest line of sight it stops. A function of its
    /// own (never inlined) so that its loop keeps its values in registers.
    #[inline(never)]
    fn add_row(&mut self, p: &RowPoints, b: Bands, flags: &mut [u8]) {
        const NO_CELL: u32 = u32::MAX;
        let (floor_class, obstacle_class, above_class) = (1u8, 2u8, 3u8);
        let n = p.d.len();
        let (zs, h2s, cols, rows) = (&p.z[..n], &p.h2[..n], &p.col[..n], &p.row[..n]);
        let (farthest_floor, nearest_obstacle) = (&mut self.farthest_floor[..n], &mut self.nearest_obstacle[..n]);
        let size = f64::from(b.size);
        // The cell and height class of the row's last point marked.
        let mut last = (NO_CELL, 0u8);
        for j in 0..n {
            let (d, z, horizontal2, col, rw) = (p.d[j], zs[j], h2s[j], cols[j], rows[j]);
            let hit = d > b.near && d < b.far;
            // On the map the offsets are non-negative, where truncation is the floor.
            if !(hit && col >= 0.0 && rw >= 0.0 && col < size && rw < size) {
                continue;
            }
            let floor = z < b.floor_height;
            let obstacle = !floor && z < b.obstacle_height;
            if floor && horizontal2 > farthest_floor[j] {
                farthest_floor[j] = horizontal2;
            }
            if obstacle && horizontal2 < nearest_obstacle[j] {
                nearest_obstacle[j] = horizontal2;
            }
            let (r, c) = (rw as u32, col as u32);
            let i = r * b.size + c;
            let class = if floor {
                floor_class
            } else if obstacle {
                obstacle_class
            } else {
                above_class
            };
            if (i, class) == last {
                continue;
            }
            last = (i, class);
            self.seen.add(r as usize, c as usize);
            flags[i as usize] |= if floor { cell_flags::EXPLORED | cell_flags::FREE } else { cell_flags::EXPLORED };
            if obstacle {
                self.obstacles.push((j as u32, i));
            }
        }
    }
}

/// The top-view occupancy map.
#[derive(Debug, Clone, PartialEq)]
pub struct TopViewMap {
    /// The cell transform.
    pub geometry: MapGeometry,
    /// The configuration it was built with.
    pub config: MapConfig,
    flags: Vec<u8>,
    /// Bounding box of explored cells as (min row, min col, max row, max col), if any.
    bounds: Option<(i32, i32, i32, i32)>,
}

impl TopViewMap {
    /// An empty (all unknown) map centred on `center`.
    pub fn new(config: MapConfig, center: WorldPoint) -> Self {
        let half = f64::from(config.size) / config.cells_per_meter / 2.0;
        let geometry = MapGeometry {
            origin: center - WorldPoint::new(half, half),
            cells_per_meter: config.cells_per_meter,
            size: config.size,
        };
        Self { geometry, config, flags: vec![0; config.size as usize * config.size as usize], bounds: None }
    }

    /// The flags of a cell (0 = unknown; off-map cells are unknown).
    #[inline]
    pub fn flags(&self, c: Cell) -> u8 {
        if self.geometry.contains(c) {
            self.flags[self.geometry.index(c)]
        } else {
            0
        }
    }

    /// All flags, row-major.
    pub fn raw(&self) -> &[u8] {
        &self.flags
    }

    /// Whether a cell is an obstacle (seen, or blocked by a collision).
    #[inline]
    pub fn is_obstacle(&self, c: Cell) -> bool {
        self.flags(c) & (cell_flags::OBSTACLE | cell_flags::BLOCKED) != 0
    }

    /// Whether a cell is known navigable floor.
    #[inline]
    pub fn is_free(&self, c: Cell) -> bool {
        let f = self.flags(c);
        f & cell_flags::FREE != 0 && f & (cell_flags::OBSTACLE | cell_flags::BLOCKED) == 0
    }

    /// Whether the camera has seen a cell.
    #[inline]
    pub fn is_explored(&self, c: Cell) -> bool {
        self.flags(c) & cell_flags::EXPLORED != 0
    }

    /// Sets `flag` on an on-map cell.
    #[inline]
    pub fn mark(&mut self, c: Cell, flag: u8) {
        if self.geometry.contains(c) {
            let i = self.geometry.index(c);
            self.flags[i] |= flag;
            if flag & cell_flags::EXPLORED != 0 {
                self.bounds = Some(match self.bounds {
                    None => (c.row, c.col, c.row, c.col),
                    Some((r0, c0, r1, c1)) => (r0.min(c.row), c0.min(c.col), r1.max(c.row), c1.max(c.col)),
                });
            }
        }
    }

    /// Marks every cell with the flags `flags_at` gives for its centre (0: leaves it): a map
    /// drawn from a description of the floor, for tests, benchmarks and demos.
    pub fn mark_where(&mut self, flags_at: impl Fn(WorldPoint) -> u8) {
        let g = self.geometry;
        for i in 0..g.size as usize * g.size as usize {
            let c = g.cell_at(i);
            let f = flags_at(g.center(c));
            if f != 0 {
                self.mark(c, f);
            }
        }
    }

    /// Clears `flag` from every cell (e.g. [`cell_flags::BLOCKED`], when collision marks
    /// may have closed the only way on).
    pub fn forget(&mut self, flag: u8) {
        self.flags.iter_mut().for_each(|f| *f &= !flag);
    }

    /// The explored cells' bounding box `(min, max)` as world points, if anything was seen.
    pub fn explored_bounds(&self) -> Option<(WorldPoint, WorldPoint)> {
        self.bounds.map(|(r0, c0, r1, c1)| {
            let g = &self.geometry;
            let lo = g.center(Cell::new(r0, c0)) - WorldPoint::new(0.5, 0.5) * g.cell_size();
            let hi = g.center(Cell::new(r1, c1)) + WorldPoint::new(0.5, 0.5) * g.cell_size();
            (lo, hi)
        })
    }

    /// The explored cells' bounding box in cells `(min row, min col, max row, max col)`.
    pub fn explored_cell_bounds(&self) -> Option<(i32, i32, i32, i32)> {
        self.bounds
    }

    /// Adds one RGB-D frame: every `stride`-th pixel's depth is unprojected with the
    /// camera pose; floor points mark navigable cells, points in the body's height band
    /// mark obstacles, and the floor-plane line of sight up to the nearest obstacle of each
    /// image column is explored free space. The agent's own footprint is free.
    pub fn integrate(&mut self, obs: &Observation) {
        self.integrate_from(obs, &obs.camera);
    }

    /// [`Self::integrate`] with the camera pose given in the map's own frame (the agent's
    /// aligned frame), in place of the one the observation carries.
    ///
    /// The depth image is read row by row, as it lies in memory; each column keeps its
    /// nearest obstacle and farthest floor point. Column `u`'s line of sight stops at the
    /// obstacles seen before this frame and at those of columns up to `u` in this one, so
    /// the obstacle marks wait in per-column lists and land just before their column's
    /// line of sight: the map is the one a column-by-column pass makes, cell for cell.
    pub fn integrate_from(&mut self, obs: &Observation, cam: &crate::perception::observation::CameraPose) {
        let cfg = self.config;
        let g = self.geometry;
        let k = &obs.intrinsics;
        let depth = &obs.depth;
        let o = cam.pose.position;
        let stride = cfg.stride.max(1) as usize;
        let (fl, (sp, cp)) = (k.focal(), cam.pitch.sin_cos());
        let f = cam.pose.forward();
        let right = WorldPoint::new(f.y, -f.x);
        let (w, h) = (depth.width as usize, depth.height as usize);
        let first = stride / 2;
        // Per column: the ray's sideways slope `a`.
        let slopes: Vec<(usize, f64)> =
            (first..w).step_by(stride).map(|u| (u, (u as f64 + 0.5 - w as f64 / 2.0) / fl)).collect();
        let n = slopes.len();
        // Horizontal extent of clear sight per column: up to the nearest obstacle, else the
        // farthest floor point, else (no floor on the map within range) none: the farthest
        // floor stays 0 (compared squared: the root of the extreme is the extreme of the
        // roots).
        let mut gathered = Gathered {
            nearest_obstacle: vec![f64::INFINITY; n],
            farthest_floor: vec![0f64; n],
            obstacles: Vec::new(),
            seen: Bounds::default(),
        };
        let (near, far) = depth.surface_range();
        let bands =
            Bands { near, far, floor_height: cfg.floor_height, obstacle_height: cfg.obstacle_height, size: g.size };
        let sideways: Vec<f64> = slopes.iter().map(|&(_, a)| a).collect();
        let (mut ds, mut xs, mut ys, mut zs, mut h2s) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for v in (first..h).step_by(stride) {
            // Per row: the ray's slope b, how much of a unit depth goes forward (`along`),
            // and how much up (`rise`).
            let b = (v as f64 + 0.5 - h as f64 / 2.0) / fl;
            let (along, rise) = (cp + b * sp, sp - b * cp);
            let row = &depth.data[v * w..(v + 1) * w];
            // The points' arithmetic over the whole row, without branches (so that it
            // vectorises): map coordinates, height and squared horizontal distance.
            if stride == 1 {
                // Every pixel: the row as it lies, a conversion that vectorises.
                for (x, &d) in ds.iter_mut().zip(row) {
                    *x = f64::from(d);
                }
            } else {
                for (x, &(u, _)) in ds.iter_mut().zip(&slopes) {
                    *x = f64::from(row[u]);
                }
            }
            let (xs, ys, zs, h2s) = (&mut xs[..n], &mut ys[..n], &mut zs[..n], &mut h2s[..n]);
            let (ds, sideways) = (&ds[..n], &sideways[..n]);
            for j in 0..n {
                let (d, a) = (ds[j], sideways[j]);
                // `o + f * (d * along) + right * (d * a)`, coordinate by coordinate.
                let px = o.x + f.x * (d * along) + right.x * (d * a);
                let py = o.y + f.y * (d * along) + right.y * (d * a);
                let (qx, qy) = (px - o.x, py - o.y);
                h2s[j] = qx * qx + qy * qy;
                zs[j] = cam.height + d * rise;
                xs[j] = (px - g.origin.x) * g.cells_per_meter;
                ys[j] = (py - g.origin.y) * g.cells_per_meter;
            }
            // Then each point's class, each column's extremes, and the marks.
            let points = RowPoints { d: ds, z: zs, h2: h2s, col: xs, row: ys };
            gathered.add_row(&points, bands, &mut self.flags);
        }
        let Gathered { nearest_obstacle, farthest_floor, obstacles, seen } = gathered;
        self.extend_bounds(seen);
        // The obstacle lists, column by column (a counting sort).
        let mut starts = vec![0u32; n + 1];
        for &(j, _) in &obstacles {
            starts[j as usize + 1] += 1;
        }
        for j in 0..n {
            starts[j + 1] += starts[j];
        }
        let mut by_column = vec![0u32; obstacles.len()];
        let mut next = starts.clone();
        for &(j, i) in &obstacles {
            by_column[next[j as usize] as usize] = i;
            next[j as usize] += 1;
        }
        for (j, &(_, a)) in slopes.iter().enumerate() {
            for &i in &by_column[starts[j] as usize..starts[j + 1] as usize] {
                self.flags[i as usize] |= cell_flags::OBSTACLE;
            }
            let reach = if nearest_obstacle[j].is_finite() {
                nearest_obstacle[j].sqrt() - 1.5 * g.cell_size()
            } else {
                farthest_floor[j].sqrt()
            };
            if reach > 0.0 {
                let dir = f * 1.0 + right * a;
                let dir = dir * (1.0 / dir.norm());
                self.mark_free_ray(o, dir, reach);
            }
        }
        self.mark_footprint(o, cfg.footprint_radius);
    }

    /// Marks cells along a floor-plane ray as explored free space (never over an obstacle).
    fn mark_free_ray(&mut self, o: WorldPoint, dir: WorldPoint, reach: f64) {
        let g = self.geometry;
        let step = g.cell_size() * 0.5;
        let n = (reach / step) as usize;
        let mut last = usize::MAX;
        let mut seen = Bounds::default();
        for i in 0..=n {
            let p = o + dir * (i as f64 * step);
            if let Some((row, col)) = g.row_col_of(p) {
                let k = row * g.size as usize + col;
                // Half-cell steps visit most cells twice; the second visit changes nothing.
                if k == last {
                    continue;
                }
                last = k;
                if self.flags[k] & (cell_flags::OBSTACLE | cell_flags::BLOCKED) != 0 {
                    break;
                }
                self.flags[k] |= cell_flags::EXPLORED | cell_flags::FREE;
                seen.add(row, col);
            }
        }
        self.extend_bounds(seen);
    }

    /// Grows the explored bounding box by `b`.
    fn extend_bounds(&mut self, b: Bounds) {
        if let Some((r0, c0, r1, c1)) = b.cells() {
            self.bounds = Some(match self.bounds {
                None => (r0, c0, r1, c1),
                Some((a0, b0, a1, b1)) => (a0.min(r0), b0.min(c0), a1.max(r1), b1.max(c1)),
            });
        }
    }

    /// Marks the disc the agent stands on as free and visited.
    pub fn mark_footprint(&mut self, p: WorldPoint, radius: f64) {
        let g = self.geometry;
        let r = (radius * g.cells_per_meter).ceil() as i32;
        if let Some(c) = g.cell_of(p) {
            for dr in -r..=r {
                for dc in -r..=r {
                    let n = Cell::new(c.row + dr, c.col + dc);
                    if g.contains(n) && g.center(n).distance(p) <= radius {
                        let i = g.index(n);
                        self.flags[i] &= !cell_flags::OBSTACLE;
                        self.mark(n, cell_flags::EXPLORED | cell_flags::FREE);
                    }
                }
            }
            self.mark(c, cell_flags::VISITED);
        }
    }
}

/// A 200-cell map around (3, 2) for tests: the 6 m × 4 m area x ∈ [0, 6), y ∈ [0, 4)
/// explored, free except where `wall` holds, and obstacles all round (else a planner could
/// go around through unknown space).
#[cfg(test)]
pub(crate) fn walled_area(wall: impl Fn(WorldPoint) -> bool) -> TopViewMap {
    let mut map = TopViewMap::new(MapConfig { size: 200, ..MapConfig::default() }, WorldPoint::new(3.0, 2.0));
    map.mark_where(|p| {
        let inside = (0.0..6.0).contains(&p.x) && (0.0..4.0).contains(&p.y);
        cell_flags::EXPLORED | if inside && !wall(p) { cell_flags::FREE } else { cell_flags::OBSTACLE }
    });
    map
}

#[cfg(test)]
mod tests;
