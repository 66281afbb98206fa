//! The navigability grid and geodesic distances on it.
//!
//! A cell is navigable when it lies on the floor of some room and a disc of the agent's
//! radius centred on it touches no wall or furniture the agent's body would hit; the
//! test is exact against the prisms, not against a rasterised picture of them.
//! Geodesics are shortest paths over 32 neighbour directions (every primitive offset
//! up to 3 cells), which bounds the error against the true Euclidean shortest path by
//! 1.3% in the worst direction, where 8 neighbours would allow 8%.

use crate::world::World;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use topvnav_core::WorldPoint;

/// Extra clearance navigable cells keep beyond the agent's radius, metres.
pub const NAV_MARGIN: f64 = 0.005;

/// A cell of a [`NavGrid`]: column `x` (east), row `y` (north).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GridCell {
    /// Column, counted east from the grid's origin.
    pub x: u32,
    /// Row, counted north from the grid's origin.
    pub y: u32,
}

/// One move of the geodesic graph: an offset, its length in cells, and the cells the
/// straight segment between the two centres passes through (all must be navigable).
#[derive(Debug, Clone)]
struct Step {
    dx: i32,
    dy: i32,
    len: f32,
    through: Vec<(i32, i32)>,
}

fn steps() -> Vec<Step> {
    let mut out = Vec::new();
    for dx in -3i32..=3 {
        for dy in -3i32..=3 {
            if (dx, dy) == (0, 0) || gcd(dx.unsigned_abs(), dy.unsigned_abs()) != 1 {
                continue;
            }
            let mut through = Vec::new();
            // Cells whose square (slightly grown) the centre-to-centre segment touches.
            for cx in dx.min(0)..=dx.max(0) {
                for cy in dy.min(0)..=dy.max(0) {
                    if (cx, cy) == (0, 0) || (cx, cy) == (dx, dy) {
                        continue;
                    }
                    if segment_touches_square(dx as f64, dy as f64, cx as f64, cy as f64) {
                        through.push((cx, cy));
                    }
                }
            }
            out.push(Step { dx, dy, len: f64::from(dx * dx + dy * dy).sqrt() as f32, through });
        }
    }
    out
}

fn gcd(a: u32, b: u32) -> u32 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// Whether the segment (0,0)–(dx,dy) passes within the unit square centred on (cx, cy)
/// grown by 1e-6 (so corner touches count: a diagonal squeeze is not allowed).
fn segment_touches_square(dx: f64, dy: f64, cx: f64, cy: f64) -> bool {
    let h = 0.5 + 1e-6;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (d, c) in [(dx, cx), (dy, cy)] {
        if d.abs() < 1e-12 {
            if c.abs() > h {
                return false;
            }
        } else {
            let (a, b) = ((c - h) / d, (c + h) / d);
            t0 = t0.max(a.min(b));
            t1 = t1.min(a.max(b));
        }
    }
    t0 <= t1
}

/// Which cells the agent can stand on, at a fixed resolution over the house's bounds.
#[derive(Debug, Clone)]
pub struct NavGrid {
    /// World position of the lower-left corner of cell (0, 0).
    pub origin: WorldPoint,
    /// Cell size, metres.
    pub resolution: f64,
    /// Columns.
    pub nx: u32,
    /// Rows.
    pub ny: u32,
    navigable: Vec<bool>,
    steps: Vec<Step>,
    /// Per cell, bit `k` set when move `steps[k]` leads to a navigable cell through navigable
    /// cells: the moves are checked once, when the grid is built, not at every search.
    moves: Vec<u32>,
}

/// Geodesic distance (metres) from a set of source cells to every cell;
/// `f32::INFINITY` where unreachable.
#[derive(Debug, Clone)]
pub struct DistanceField {
    /// Row-major distances, metres.
    pub distances: Vec<f32>,
}

impl NavGrid {
    /// Builds the grid for an agent of `radius` whose body reaches `height` above the floor,
    /// with cells of `resolution` metres.
    ///
    /// Cells need [`NAV_MARGIN`] more clearance than the radius, so that a start pose
    /// rounded to the millimetre in a split file never starts in contact.
    pub fn build(world: &World, radius: f64, height: f64, resolution: f64) -> Self {
        let radius = radius + NAV_MARGIN;
        let b = world.bounds.grown(resolution);
        let nx = (b.size().x / resolution).ceil() as u32;
        let ny = (b.size().y / resolution).ceil() as u32;
        let mut navigable = vec![false; nx as usize * ny as usize];
        for y in 0..ny {
            for x in 0..nx {
                let p = b.min + WorldPoint::new((f64::from(x) + 0.5) * resolution, (f64::from(y) + 0.5) * resolution);
                navigable[(y * nx + x) as usize] =
                    world.room_index_at(p).is_some() && !world.disc_collides(p, radius, height);
            }
        }
        let mut grid = Self { origin: b.min, resolution, nx, ny, navigable, steps: steps(), moves: Vec::new() };
        grid.moves = (0..grid.navigable.len())
            .map(|i| {
                let c = GridCell { x: i as u32 % nx, y: i as u32 / nx };
                if !grid.navigable[i] {
                    return 0;
                }
                grid.steps.iter().enumerate().fold(0u32, |m, (k, st)| {
                    let ok = grid.offset(c, st.dx, st.dy).is_some_and(|n| grid.is_navigable(n))
                        && st
                            .through
                            .iter()
                            .all(|&(tx, ty)| grid.offset(c, tx, ty).is_some_and(|t| grid.is_navigable(t)));
                    if ok {
                        m | (1 << k)
                    } else {
                        m
                    }
                })
            })
            .collect();
        grid
    }

    /// Row-major index of a cell.
    #[inline]
    pub fn index(&self, c: GridCell) -> usize {
        (c.y * self.nx + c.x) as usize
    }

    /// The cell containing `p`, if it is on the grid.
    pub fn cell_of(&self, p: WorldPoint) -> Option<GridCell> {
        let x = ((p.x - self.origin.x) / self.resolution).floor();
        let y = ((p.y - self.origin.y) / self.resolution).floor();
        (x >= 0.0 && y >= 0.0 && x < f64::from(self.nx) && y < f64::from(self.ny))
            .then_some(GridCell { x: x as u32, y: y as u32 })
    }

    /// The centre of a cell.
    pub fn center(&self, c: GridCell) -> WorldPoint {
        self.origin
            + WorldPoint::new((f64::from(c.x) + 0.5) * self.resolution, (f64::from(c.y) + 0.5) * self.resolution)
    }

    /// Whether a cell is navigable.
    #[inline]
    pub fn is_navigable(&self, c: GridCell) -> bool {
        self.navigable[self.index(c)]
    }

    /// Whether the point lies in a navigable cell.
    pub fn is_navigable_at(&self, p: WorldPoint) -> bool {
        self.cell_of(p).is_some_and(|c| self.is_navigable(c))
    }

    /// Every navigable cell, row-major.
    pub fn navigable_cells(&self) -> impl Iterator<Item = GridCell> + '_ {
        (0..self.ny).flat_map(move |y| (0..self.nx).map(move |x| GridCell { x, y })).filter(|c| self.is_navigable(*c))
    }

    /// The navigable cell nearest to `p` within `max_dist` metres.
    pub fn nearest_navigable(&self, p: WorldPoint, max_dist: f64) -> Option<GridCell> {
        let r = (max_dist / self.resolution).ceil() as i64;
        let c = self.cell_of(p)?;
        let mut best: Option<(f64, GridCell)> = None;
        for dy in -r..=r {
            for dx in -r..=r {
                if let Some(n) = self.offset(c, dx as i32, dy as i32) {
                    if self.is_navigable(n) {
                        let d = self.center(n).distance(p);
                        if d <= max_dist && best.is_none_or(|(bd, _)| d < bd) {
                            best = Some((d, n));
                        }
                    }
                }
            }
        }
        best.map(|(_, c)| c)
    }

    #[inline]
    fn offset(&self, c: GridCell, dx: i32, dy: i32) -> Option<GridCell> {
        let x = c.x as i64 + dx as i64;
        let y = c.y as i64 + dy as i64;
        (x >= 0 && y >= 0 && x < i64::from(self.nx) && y < i64::from(self.ny))
            .then_some(GridCell { x: x as u32, y: y as u32 })
    }

    /// The neighbours of a navigable cell with the length of each move, metres.
    #[inline]
    fn for_each_move(&self, c: GridCell, mut f: impl FnMut(GridCell, f32)) {
        let mut m = self.moves[self.index(c)];
        while m != 0 {
            let k = m.trailing_zeros() as usize;
            m &= m - 1;
            let s = &self.steps[k];
            // In bounds: the bit is set only for moves onto the grid.
            let n = GridCell { x: (c.x as i32 + s.dx) as u32, y: (c.y as i32 + s.dy) as u32 };
            f(n, s.len * self.resolution as f32);
        }
    }

    /// Dijkstra from all `sources` at once, over a bucket queue half a cell wide: every move
    /// is at least a cell long, so each bucket's cells are final when it is taken, and the
    /// distances are those of a binary-heap Dijkstra, bit for bit.
    pub fn distance_field(&self, sources: &[GridCell]) -> DistanceField {
        let mut dist = vec![f32::INFINITY; self.navigable.len()];
        let mut settled = vec![false; self.navigable.len()];
        let res = self.resolution as f32;
        let longest = self.steps.iter().map(|s| s.len).fold(1.0, f32::max);
        let mut queue = topvnav_core::queue::BucketQueue::new(0.5 * res, longest * res);
        for &s in sources {
            if self.is_navigable(s) {
                dist[self.index(s)] = 0.0;
                queue.push(0.0, self.index(s) as u32);
            }
        }
        while let Some(i) = queue.pop() {
            let i = i as usize;
            if settled[i] {
                continue;
            }
            settled[i] = true;
            let d = dist[i];
            let c = GridCell { x: i as u32 % self.nx, y: i as u32 / self.nx };
            self.for_each_move(c, |n, len| {
                let ni = self.index(n);
                let nd = d + len;
                if nd < dist[ni] {
                    dist[ni] = nd;
                    queue.push(nd, ni as u32);
                }
            });
        }
        DistanceField { distances: dist }
    }

    /// A* from `start` to the nearest cell with `goal[index] == true`; `heuristic` must never
    /// overestimate the remaining distance (metres). Returns the geodesic distance, metres.
    pub fn geodesic(&self, start: GridCell, goal: &[bool], heuristic: impl Fn(WorldPoint) -> f64) -> Option<f64> {
        if !self.is_navigable(start) {
            return None;
        }
        let mut g = vec![f32::INFINITY; self.navigable.len()];
        let mut heap = BinaryHeap::new();
        let si = self.index(start);
        g[si] = 0.0;
        let h0 = heuristic(self.center(start)) as f32;
        heap.push(Reverse((h0.max(0.0).to_bits(), si as u32)));
        while let Some(Reverse((f_bits, i))) = heap.pop() {
            let i = i as usize;
            if goal[i] {
                return Some(f64::from(g[i]));
            }
            let c = GridCell { x: i as u32 % self.nx, y: i as u32 / self.nx };
            let gi = g[i];
            let fi = f32::from_bits(f_bits);
            if fi > gi + heuristic(self.center(c)).max(0.0) as f32 + 1e-4 {
                continue;
            }
            self.for_each_move(c, |n, len| {
                let ni = self.index(n);
                let nd = gi + len;
                if nd < g[ni] {
                    g[ni] = nd;
                    let f = nd + heuristic(self.center(n)).max(0.0) as f32;
                    heap.push(Reverse((f.to_bits(), ni as u32)));
                }
            });
        }
        None
    }

    /// The shortest path from `from` down `field` to one of its sources: at every cell the
    /// move whose end plus its length is least (the move Dijkstra settled the cell by), so
    /// the path's length is the field's distance at `from`. `None` when `from` is not
    /// reached by the field.
    pub fn descend(&self, field: &DistanceField, from: GridCell) -> Option<Vec<GridCell>> {
        let mut here = from;
        if !field.at(self, here).is_finite() {
            return None;
        }
        let mut path = vec![here];
        while field.at(self, here) > 0.0 {
            let mut best: Option<(f32, GridCell)> = None;
            self.for_each_move(here, |n, len| {
                let v = field.at(self, n) + len;
                if v.is_finite() && best.is_none_or(|(b, _)| v < b) {
                    best = Some((v, n));
                }
            });
            let (_, next) = best?;
            // Every move is at least a cell long: the distance falls at every step, so the
            // walk ends (the bound only guards against a field that is not this grid's).
            if field.at(self, next) >= field.at(self, here) || path.len() > self.navigable.len() {
                return None;
            }
            path.push(next);
            here = next;
        }
        Some(path)
    }

    /// Labels of 8-connected navigable components (0 = not navigable), and their sizes
    /// (index 0 unused).
    pub fn components(&self) -> (Vec<u32>, Vec<usize>) {
        let mut label = vec![0u32; self.navigable.len()];
        let mut sizes = vec![0usize];
        let mut stack = Vec::new();
        for start in 0..self.navigable.len() {
            if !self.navigable[start] || label[start] != 0 {
                continue;
            }
            let l = sizes.len() as u32;
            sizes.push(0);
            label[start] = l;
            stack.push(start);
            while let Some(i) = stack.pop() {
                sizes[l as usize] += 1;
                let c = GridCell { x: i as u32 % self.nx, y: i as u32 / self.nx };
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(n) = self.offset(c, dx, dy) {
                            let ni = self.index(n);
                            if self.navigable[ni] && label[ni] == 0 {
                                label[ni] = l;
                                stack.push(ni);
                            }
                        }
                    }
                }
            }
        }
        (label, sizes)
    }
}

impl DistanceField {
    /// The distance at a cell.
    pub fn at(&self, grid: &NavGrid, c: GridCell) -> f32 {
        self.distances[grid.index(c)]
    }

    /// The distance at the cell containing `p` (infinite off the grid).
    pub fn at_point(&self, grid: &NavGrid, p: WorldPoint) -> f32 {
        grid.cell_of(p).map_or(f32::INFINITY, |c| self.at(grid, c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The binary-heap Dijkstra `distance_field` replaced.
    fn heap_field(grid: &NavGrid, sources: &[GridCell]) -> Vec<f32> {
        let mut dist = vec![f32::INFINITY; grid.navigable.len()];
        let mut heap = BinaryHeap::new();
        for &s in sources {
            if grid.is_navigable(s) {
                dist[grid.index(s)] = 0.0;
                heap.push(Reverse((0u32, grid.index(s) as u32)));
            }
        }
        while let Some(Reverse((d_bits, i))) = heap.pop() {
            let d = f32::from_bits(d_bits);
            if d > dist[i as usize] {
                continue;
            }
            let c = GridCell { x: i % grid.nx, y: i / grid.nx };
            grid.for_each_move(c, |n, len| {
                let ni = grid.index(n);
                let nd = d + len;
                if nd < dist[ni] {
                    dist[ni] = nd;
                    heap.push(Reverse((nd.to_bits(), ni as u32)));
                }
            });
        }
        dist
    }

    #[test]
    fn the_bucket_dijkstra_gives_the_heap_dijkstras_distances_bit_for_bit() {
        for seed in 0..4u64 {
            let world = World::new(crate::procgen::generate_house(40_000 + seed));
            let grid = NavGrid::build(&world, 0.18, 0.88, 0.05);
            let cells: Vec<GridCell> = grid.navigable_cells().collect();
            // The moves checked at build time are the moves checked on the fly, in order.
            for &c in cells.iter().step_by(7) {
                let mut mask = Vec::new();
                grid.for_each_move(c, |n, len| mask.push((n, len.to_bits())));
                let mut live = Vec::new();
                'steps: for st in &grid.steps {
                    let Some(n) = grid.offset(c, st.dx, st.dy) else { continue };
                    if !grid.is_navigable(n) {
                        continue;
                    }
                    for &(tx, ty) in &st.through {
                        if !grid.offset(c, tx, ty).is_some_and(|t| grid.is_navigable(t)) {
                            continue 'steps;
                        }
                    }
                    live.push((n, (st.len * grid.resolution as f32).to_bits()));
                }
                assert_eq!(mask, live, "seed {seed} cell {c:?}");
            }
            // One source, and a scattered goal region of many.
            for sources in [vec![cells[cells.len() / 2]], cells.iter().step_by(97).copied().collect()] {
                let fast = grid.distance_field(&sources).distances;
                let slow = heap_field(&grid, &sources);
                let reached = fast.iter().filter(|d| d.is_finite()).count();
                assert!(reached > 1000, "seed {seed}: {reached} cells reached");
                assert!(fast.iter().zip(&slow).all(|(a, b)| a.to_bits() == b.to_bits()), "seed {seed}");
            }
        }
    }

    #[test]
    fn a_descent_walks_the_fields_shortest_path_and_measures_its_distance() {
        let world = World::new(crate::procgen::generate_house(40_004));
        let grid = NavGrid::build(&world, 0.18, 0.88, 0.05);
        let cells: Vec<GridCell> = grid.navigable_cells().collect();
        let (goal, start) = (cells[cells.len() / 3], cells[2 * cells.len() / 3]);
        let field = grid.distance_field(&[goal]);
        let path = grid.descend(&field, start).expect("a path");
        assert_eq!((path[0], *path.last().unwrap()), (start, goal));
        // Each hop is one of the grid's moves, and their lengths add up to the distance.
        let mut length = 0.0f64;
        for w in path.windows(2) {
            let (dx, dy) = (w[1].x as i32 - w[0].x as i32, w[1].y as i32 - w[0].y as i32);
            assert!(dx.abs() <= 3 && dy.abs() <= 3 && (dx, dy) != (0, 0));
            assert!(grid.is_navigable(w[1]));
            length += grid.center(w[0]).distance(grid.center(w[1]));
        }
        let d = f64::from(field.at(&grid, start));
        assert!((length - d).abs() < 1e-3 * d.max(1.0), "{length} vs {d}");
        // A cell the field never reached has no path.
        let walled = grid.distance_field(&[]);
        assert!(grid.descend(&walled, start).is_none());
    }

    #[test]
    fn move_set_is_32_directions_with_conservative_corners() {
        let s = steps();
        assert_eq!(s.len(), 32);
        let diag = s.iter().find(|s| (s.dx, s.dy) == (1, 1)).unwrap();
        let mut t = diag.through.clone();
        t.sort();
        assert_eq!(t, vec![(0, 1), (1, 0)]);
        let knight = s.iter().find(|s| (s.dx, s.dy) == (2, 1)).unwrap();
        let mut t = knight.through.clone();
        t.sort();
        assert_eq!(t, vec![(1, 0), (1, 1)]);
    }
}
