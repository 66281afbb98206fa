//! How one depth frame becomes cells of the top-view map ([`TopViewMap::integrate`]):
//! points classed by height into floor and obstacles, row by row as the image lies in
//! memory, and each column's line of sight up to its nearest obstacle explored as free.

use super::{cell_flags, TopViewMap};
use crate::geometry::WorldPoint;
use crate::perception::observation::Observation;

/// A running bounding box of cells, for marks made without [`TopViewMap::mark`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Bounds {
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
    pub(crate) fn cells(&self) -> Option<(i32, i32, i32, i32)> {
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

impl TopViewMap {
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
}
