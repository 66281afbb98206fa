//! The agent's top-view map M_t (paper, "Adaptive Visual Prompt Generation"): depth and pose
//! turned into a grid of unknown / navigable / obstacle cells, plus which cells were seen.
//!
//! One transform relates world metres and cells, [`MapGeometry`]: cell `(row, col)` covers
//! `x ∈ [origin.x + col/res, origin.x + (col+1)/res)` and `y ∈ [origin.y + row/res, …)`,
//! so rows grow north and columns east. The map is centred on the agent's start.

use crate::geometry::WorldPoint;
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

/// The top-view occupancy map.
#[derive(Debug, Clone, PartialEq)]
pub struct TopViewMap {
    /// The cell transform.
    pub geometry: MapGeometry,
    /// The configuration it was built with.
    pub config: MapConfig,
    pub(super) flags: Vec<u8>,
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

    /// Grows the explored bounding box by `b`.
    pub(crate) fn extend_bounds(&mut self, b: Bounds) {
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

mod update;

pub(crate) use update::Bounds;

#[cfg(test)]
mod tests;
