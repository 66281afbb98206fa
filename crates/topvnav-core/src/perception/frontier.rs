//! Frontiers: the boundary between explored free space and the unknown, where
//! exploration can continue (paper, "Key Area Markers Generation").

use crate::geometry::WorldPoint;
use crate::perception::map::{cell_flags, Cell, TopViewMap};
use serde::{Deserialize, Serialize};

/// One frontier: an 8-connected group of frontier cells.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frontier {
    /// Its cells.
    pub cells: Vec<Cell>,
    /// The frontier cell nearest to the group's centroid: a point on the frontier itself,
    /// even when the frontier is curved (the paper's midpoint f_i).
    pub midpoint: Cell,
    /// `midpoint` in world metres.
    pub midpoint_world: WorldPoint,
}

/// Whether `c` is a frontier cell: explored free floor with an unknown 4-neighbour (with
/// [`crate::perception::map::MapConfig::unseen_floor_is_frontier`], one whose floor is unknown).
#[inline]
pub fn is_frontier_cell(map: &TopViewMap, c: Cell) -> bool {
    let known = if map.config.unseen_floor_is_frontier {
        cell_flags::FREE | cell_flags::OBSTACLE | cell_flags::BLOCKED
    } else {
        u8::MAX
    };
    map.is_free(c)
        && [(0, 1), (1, 0), (0, -1), (-1, 0)]
            .iter()
            .any(|(dr, dc)| map.flags(Cell::new(c.row + dr, c.col + dc)) & known == 0)
}

/// All frontiers with at least `min_cells` cells, largest first (ties by midpoint).
pub fn frontiers(map: &TopViewMap, min_cells: usize) -> Vec<Frontier> {
    let Some((r0, c0, r1, c1)) = map.explored_cell_bounds() else { return vec![] };
    let (rows, cols) = ((r1 - r0 + 1) as usize, (c1 - c0 + 1) as usize);
    let local = |c: Cell| (c.row - r0) as usize * cols + (c.col - c0) as usize;
    let mut is_f = vec![false; rows * cols];
    for row in r0..=r1 {
        for col in c0..=c1 {
            let c = Cell::new(row, col);
            is_f[local(c)] = is_frontier_cell(map, c);
        }
    }
    let mut seen = vec![false; rows * cols];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for row in r0..=r1 {
        for col in c0..=c1 {
            let start = Cell::new(row, col);
            if !is_f[local(start)] || seen[local(start)] {
                continue;
            }
            let mut cells = Vec::new();
            seen[local(start)] = true;
            stack.push(start);
            while let Some(c) = stack.pop() {
                cells.push(c);
                for dr in -1..=1 {
                    for dc in -1..=1 {
                        let n = Cell::new(c.row + dr, c.col + dc);
                        if n.row >= r0 && n.row <= r1 && n.col >= c0 && n.col <= c1 && is_f[local(n)] && !seen[local(n)]
                        {
                            seen[local(n)] = true;
                            stack.push(n);
                        }
                    }
                }
            }
            if cells.len() >= min_cells {
                cells.sort();
                let n = cells.len() as f64;
                let (sr, sc) = cells.iter().fold((0.0, 0.0), |(a, b), c| (a + f64::from(c.row), b + f64::from(c.col)));
                let (mr, mc) = (sr / n, sc / n);
                let midpoint = *cells
                    .iter()
                    .min_by(|a, b| {
                        let da = (f64::from(a.row) - mr).powi(2) + (f64::from(a.col) - mc).powi(2);
                        let db = (f64::from(b.row) - mr).powi(2) + (f64::from(b.col) - mc).powi(2);
                        da.total_cmp(&db).then(a.cmp(b))
                    })
                    .unwrap_or(&cells[0]);
                out.push(Frontier { midpoint_world: map.geometry.center(midpoint), midpoint, cells });
            }
        }
    }
    out.sort_by(|a, b| b.cells.len().cmp(&a.cells.len()).then(a.midpoint.cmp(&b.midpoint)));
    out
}

/// The distance from every cell of the explored area to the nearest frontier cell: which
/// places are close enough to a frontier that going there shows something new.
///
/// An 8-neighbour chamfer transform (steps of 1 and √2 cells) over the explored bounds:
/// exact along the grid's axes and diagonals, at most 8% long in between.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontierDistance {
    r0: i32,
    c0: i32,
    rows: i32,
    cols: i32,
    cell_size: f64,
    cells: Vec<f32>,
}

impl FrontierDistance {
    /// The transform of `frontiers` on `map`.
    pub fn new(map: &TopViewMap, frontiers: &[Frontier]) -> Self {
        let cell_size = map.geometry.cell_size();
        let Some((r0, c0, r1, c1)) = map.explored_cell_bounds() else {
            return Self { r0: 0, c0: 0, rows: 0, cols: 0, cell_size, cells: Vec::new() };
        };
        let (rows, cols) = (r1 - r0 + 1, c1 - c0 + 1);
        let mut d = vec![f32::INFINITY; (rows * cols) as usize];
        let at = |row: i32, col: i32| (row * cols + col) as usize;
        for c in frontiers.iter().flat_map(|f| &f.cells) {
            let (row, col) = (c.row - r0, c.col - c0);
            if (0..rows).contains(&row) && (0..cols).contains(&col) {
                d[at(row, col)] = 0.0;
            }
        }
        let diag = std::f32::consts::SQRT_2;
        // Each cell takes the best of its already-visited neighbours: above and to the left
        // on the forward pass, below and to the right on the backward one.
        let mut relax = |row: i32, col: i32, neighbours: [(i32, i32, f32); 4]| {
            let mut v = d[at(row, col)];
            for (dr, dc, w) in neighbours {
                let (r, c) = (row + dr, col + dc);
                if (0..rows).contains(&r) && (0..cols).contains(&c) {
                    v = v.min(d[at(r, c)] + w);
                }
            }
            d[at(row, col)] = v;
        };
        for row in 0..rows {
            for col in 0..cols {
                relax(row, col, [(-1, -1, diag), (-1, 0, 1.0), (-1, 1, diag), (0, -1, 1.0)]);
            }
        }
        for row in (0..rows).rev() {
            for col in (0..cols).rev() {
                relax(row, col, [(1, 1, diag), (1, 0, 1.0), (1, -1, diag), (0, 1, 1.0)]);
            }
        }
        Self { r0, c0, rows, cols, cell_size, cells: d }
    }

    /// Metres from `c` to the nearest frontier cell (infinite outside the explored bounds
    /// or when there is no frontier).
    pub fn at(&self, c: Cell) -> f64 {
        let (row, col) = (c.row - self.r0, c.col - self.c0);
        if (0..self.rows).contains(&row) && (0..self.cols).contains(&col) {
            f64::from(self.cells[(row * self.cols + col) as usize]) * self.cell_size
        } else {
            f64::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::map::{cell_flags, MapConfig};

    /// A 3 m × 3 m room of free cells walled by obstacles, with a gap of `door` cells in
    /// its east wall; everything outside is unknown.
    fn room_with_door(door: i32) -> TopViewMap {
        room_with(door, cell_flags::EXPLORED | cell_flags::FREE)
    }

    /// [`room_with_door`] with the door's cells flagged `door_flags`.
    fn room_with(door: i32, door_flags: u8) -> TopViewMap {
        let mut map = TopViewMap::new(MapConfig { size: 200, ..MapConfig::default() }, WorldPoint::new(0.0, 0.0));
        let (lo, hi) = (80, 140);
        for row in lo..=hi {
            for col in lo..=hi {
                let c = Cell::new(row, col);
                let wall = row == lo || row == hi || col == lo || col == hi;
                let gap = col == hi && (110..110 + door).contains(&row);
                if gap {
                    map.mark(c, door_flags);
                } else if wall {
                    map.mark(c, cell_flags::EXPLORED | cell_flags::OBSTACLE);
                } else {
                    map.mark(c, cell_flags::EXPLORED | cell_flags::FREE);
                }
            }
        }
        map
    }

    #[test]
    fn a_closed_room_with_one_door_has_one_frontier_at_the_door() {
        let map = room_with_door(18);
        let f = frontiers(&map, 3);
        assert_eq!(f.len(), 1, "{f:?}");
        assert_eq!(f[0].cells.len(), 18);
        assert!(f[0].cells.iter().all(|c| c.col == 140 && (110..128).contains(&c.row)));
        // The midpoint lies on the frontier, in the middle of the door.
        assert!(f[0].cells.contains(&f[0].midpoint));
        assert!((f[0].midpoint.row - 119).abs() <= 1);
        // A closed room has none.
        assert!(frontiers(&room_with_door(0), 1).is_empty());
        // Tiny frontiers are dropped.
        assert!(frontiers(&room_with_door(2), 3).is_empty());
    }

    #[test]
    fn a_door_seen_only_at_its_lintel_is_a_frontier_when_unseen_floor_counts_as_unknown() {
        // The door's 18 cells were seen only above the body (explored, neither floor nor
        // obstacle), and the unknown lies beyond them.
        let mut map = room_with(18, cell_flags::EXPLORED);
        // The paper's rule: explored is known, so the room is closed.
        assert!(frontiers(&map, 3).is_empty());
        // Unseen floor counts as unknown: the free cells inside the door are the frontier.
        map.config.unseen_floor_is_frontier = true;
        let f = frontiers(&map, 3);
        assert_eq!(f.len(), 1, "{f:?}");
        assert_eq!(f[0].cells.len(), 18);
        assert!(f[0].cells.iter().all(|c| c.col == 139 && (110..128).contains(&c.row)));
        // Walls and floor stay known: a closed room is closed, an open door unchanged.
        let mut closed = room_with_door(0);
        closed.config.unseen_floor_is_frontier = true;
        assert!(frontiers(&closed, 1).is_empty());
        let mut open = room_with_door(18);
        open.config.unseen_floor_is_frontier = true;
        assert_eq!(frontiers(&open, 3), frontiers(&room_with_door(18), 3));
    }

    #[test]
    fn the_frontier_distance_of_a_cell_two_metres_inside_the_door_is_two_metres() {
        let map = room_with_door(18);
        let f = frontiers(&map, 3);
        let d = FrontierDistance::new(&map, &f);
        // The door is column 140, rows 110..128; 20 cells are 1 m.
        assert_eq!(d.at(Cell::new(115, 140)), 0.0);
        assert!((d.at(Cell::new(115, 100)) - 2.0).abs() < 1e-6, "{}", d.at(Cell::new(115, 100)));
        // Diagonally off the door's end (row 127): 10 cells down, 10 across, 10·√2 cells.
        let diag = d.at(Cell::new(137, 130));
        assert!((diag - 0.5 * std::f64::consts::SQRT_2).abs() < 1e-5, "{diag}");
        // Between axis and diagonal the chamfer is long by at most 8%: 3 down, 4 across
        // from the door's end is 5 cells (0.25 m).
        let knight = d.at(Cell::new(130, 136));
        assert!((0.25 - 1e-9..=0.25 * 1.08).contains(&knight), "{knight}");
        // Outside the explored bounds, and with no frontier at all: infinitely far.
        assert!(d.at(Cell::new(10, 10)).is_infinite());
        let closed = room_with_door(0);
        assert!(FrontierDistance::new(&closed, &[]).at(Cell::new(115, 100)).is_infinite());
    }
}
