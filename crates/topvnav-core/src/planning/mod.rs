//! Paths on the top-view map: the shortest path of the local policy (paper, "Local
//! Policy"; [`crate::acting::policy`] turns it into actions), and the path costs by which a
//! decision weighs its candidates ([`crate::reasoning`]). Both stages use it; it uses only
//! the map.
//!
//! Obstacles are inflated by the body's radius. Unknown cells are traversable at a higher
//! cost (the map grows as the agent moves), obstacles are not, and cells near obstacles cost
//! more so paths keep off walls. The planner marches (fast marching, [`marching`]) over a
//! window around the explored area, so path costs follow straight lines in any direction
//! and a step stays cheap on the paper's 1000 × 1000 map.

use crate::body::BodyConfig;
use crate::geometry::WorldPoint;
use crate::perception::map::{cell_flags, Cell, MapGeometry, TopViewMap};
use serde::{Deserialize, Serialize};

mod marching;

/// Settings of the local policy's planner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerConfig {
    /// Planned paths keep this much farther from obstacles than the body's radius (cells
    /// closer than radius + margin are impassable), metres.
    pub radius_margin: f64,
    /// Cells within this much more are passable at `near_obstacle_cost`, metres.
    pub clearance: f64,
    /// Cost multiplier of cells within the clearance band.
    pub near_obstacle_cost: f64,
    /// Cost multiplier of unknown cells.
    pub unknown_cost: f64,
    /// The policy aims this far along the path, metres.
    pub lookahead: f64,
    /// The window planned over extends this far beyond the explored area, metres.
    pub window_margin: f64,
    /// The narrower radius the agent plans with when nothing is reachable with its own
    /// (the map draws doors and gaps a little narrower than they are), metres.
    pub squeeze_radius: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            radius_margin: 0.0,
            clearance: 0.15,
            near_obstacle_cost: 4.0,
            unknown_cost: 2.0,
            lookahead: 0.45,
            window_margin: 3.0,
            squeeze_radius: 0.13,
        }
    }
}

/// A planned path from the agent to a goal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Cell centres from the agent's cell to the goal, world metres.
    pub path: Vec<WorldPoint>,
    /// The path's cost-weighted length (metres times cell costs).
    pub cost: f64,
    /// Its geometric length, metres: of the taut path through its corners (the cell centres
    /// of `path` zigzag around it).
    pub length: f64,
}

/// The planner of a body of one radius.
#[derive(Debug, Clone, Copy)]
pub struct Planner {
    /// Its settings.
    pub config: PlannerConfig,
    /// Cells closer than this to a seen obstacle are impassable, metres.
    pub radius: f64,
    /// Cells closer than this to a collision mark ([`cell_flags::BLOCKED`]) are impassable,
    /// metres: the body's own radius, whatever `radius` is, since a mark is where the body
    /// itself was stopped (a squeeze may try a gap the map draws too narrow, never one the
    /// body could not pass).
    pub blocked_radius: f64,
}

impl Default for Planner {
    /// The default settings for the default body.
    fn default() -> Self {
        Self::for_body(PlannerConfig::default(), &BodyConfig::default())
    }
}

/// The planning window: the map's cells from (`r0`, `c0`), `rows` × `cols`, indexed row-major
/// (its cells' traversal costs travel beside it; `f32::INFINITY` = impassable).
struct CostWindow {
    r0: i32,
    c0: i32,
    rows: i32,
    cols: i32,
}

impl CostWindow {
    #[inline]
    fn idx(&self, c: Cell) -> Option<usize> {
        let (r, k) = (c.row - self.r0, c.col - self.c0);
        (r >= 0 && k >= 0 && r < self.rows && k < self.cols).then(|| (r * self.cols + k) as usize)
    }

    fn cell(&self, i: usize) -> Cell {
        Cell::new(self.r0 + i as i32 / self.cols, self.c0 + i as i32 % self.cols)
    }
}

impl Planner {
    /// A planner with these settings that keeps `radius` metres from obstacles and from
    /// collision marks.
    pub fn new(config: PlannerConfig, radius: f64) -> Self {
        Self { config, radius, blocked_radius: radius }
    }

    /// A planner that keeps `radius` from seen obstacles but `blocked_radius` from
    /// collision marks (the squeeze: a narrower body for the map's gaps, the real one for
    /// the places the body was stopped at).
    pub fn squeezing(config: PlannerConfig, radius: f64, blocked_radius: f64) -> Self {
        Self { config, radius, blocked_radius }
    }

    /// The planner of `body`: its radius plus the margin.
    pub fn for_body(config: PlannerConfig, body: &BodyConfig) -> Self {
        Self::new(config, body.radius + config.radius_margin)
    }

    /// The same planner for a body of `radius` metres (collision marks kept at the body's
    /// own radius when it is larger).
    pub fn with_radius(&self, radius: f64) -> Self {
        Self::squeezing(self.config, radius, self.blocked_radius.max(radius))
    }

    /// The planning window around the explored area and `pts`, with its cells' costs.
    fn window(&self, map: &TopViewMap, pts: &[WorldPoint]) -> (CostWindow, Vec<f32>) {
        let g = map.geometry;
        let m = (self.config.window_margin * g.cells_per_meter) as i32;
        let (mut r0, mut c0, mut r1, mut c1) =
            map.explored_cell_bounds().unwrap_or((i32::MAX, i32::MAX, i32::MIN, i32::MIN));
        for p in pts {
            let col = ((p.x - g.origin.x) * g.cells_per_meter).floor() as i32;
            let row = ((p.y - g.origin.y) * g.cells_per_meter).floor() as i32;
            r0 = r0.min(row);
            c0 = c0.min(col);
            r1 = r1.max(row);
            c1 = c1.max(col);
        }
        let n = g.size as i32;
        let (r0, c0) = ((r0 - m).max(0), (c0 - m).max(0));
        let (r1, c1) = ((r1 + m).min(n - 1), (c1 + m).min(n - 1));
        let (rows, cols) = ((r1 - r0 + 1).max(0), (c1 - c0 + 1).max(0));
        let w = CostWindow { r0, c0, rows, cols };
        if rows == 0 || cols == 0 {
            return (w, Vec::new());
        }
        // The window's rows of map flags (the window lies on the map).
        let flags = map.raw();
        let row_flags = |r: i32| {
            let start = g.index(Cell::new(r0 + r, c0));
            &flags[start..start + cols as usize]
        };
        let mut cost = vec![1f32; (rows * cols) as usize];
        let unknown = self.config.unknown_cost as f32;
        for r in 0..rows {
            let row = &mut cost[(r * cols) as usize..((r + 1) * cols) as usize];
            for (x, &f) in row.iter_mut().zip(row_flags(r)) {
                if f & cell_flags::EXPLORED == 0 {
                    *x = unknown;
                }
            }
        }
        // Inflate obstacles: impassable within the radius, expensive within the clearance;
        // collision marks by the body's own radius.
        let offsets = |radius: f64| -> Vec<(i32, i32, bool)> {
            let hard = radius * g.cells_per_meter;
            let soft = (radius + self.config.clearance) * g.cells_per_meter;
            let reach = soft.ceil() as i32 + 1;
            (-reach..=reach)
                .flat_map(|dr| (-reach..=reach).map(move |dc| (dr, dc)))
                .filter_map(|(dr, dc)| {
                    // From a cell's centre to the nearest point of the obstacle cell: the
                    // body's radius is kept from the obstacle's surface, not its centre.
                    let d = surface_distance(dr, dc);
                    (d < soft).then_some((dr, dc, d < hard))
                })
                .collect()
        };
        let (seen, marked) = (offsets(self.radius), offsets(self.blocked_radius.max(self.radius)));
        let near = self.config.near_obstacle_cost as f32;
        for r in 0..rows {
            for (k, &f) in row_flags(r).iter().enumerate() {
                if f & (cell_flags::OBSTACLE | cell_flags::BLOCKED) == 0 {
                    continue;
                }
                let c = Cell::new(r0 + r, c0 + k as i32);
                let offsets = if f & cell_flags::BLOCKED != 0 { &marked } else { &seen };
                for &(dr, dc, is_hard) in offsets {
                    if let Some(i) = w.idx(Cell::new(c.row + dr, c.col + dc)) {
                        if is_hard {
                            cost[i] = f32::INFINITY;
                        } else if cost[i].is_finite() {
                            cost[i] = cost[i].max(near);
                        }
                    }
                }
            }
        }
        (w, cost)
    }

    /// The cost window around `pts` with the escape hatch opened around `from`: the
    /// agent's own cell and a small disc around it stay passable (it may stand inside the
    /// inflated band after a collision). Returns the window, its costs and the start index.
    fn prepared(
        &self,
        map: &TopViewMap,
        from: WorldPoint,
        pts: &[WorldPoint],
    ) -> Option<(CostWindow, Vec<f32>, usize)> {
        let g = map.geometry;
        let (w, mut cost) = self.window(map, pts);
        let start = g.cell_of(from)?;
        let si = w.idx(start)?;
        // The escape hatch: cells near the start that the inflation closed, opened where
        // they lie no nearer an obstacle than the start does, so a path out of the band
        // leads away from what the body touches, never along it.
        let esc = (self.radius * g.cells_per_meter * 0.6).ceil() as i32;
        let reach = (self.radius.max(self.blocked_radius) * g.cells_per_meter).ceil() as i32 + esc + 1;
        let clearance = |c: Cell| -> f64 {
            let mut best = f64::INFINITY;
            for dr in -reach..=reach {
                for dc in -reach..=reach {
                    if map.is_obstacle(Cell::new(c.row + dr, c.col + dc)) {
                        best = best.min(surface_distance(dr, dc));
                    }
                }
            }
            best
        };
        let here = clearance(start);
        for dr in -esc..=esc {
            for dc in -esc..=esc {
                let c = Cell::new(start.row + dr, start.col + dc);
                if let Some(i) = w.idx(c) {
                    if !map.is_obstacle(c) && cost[i].is_infinite() && clearance(c) >= here {
                        cost[i] = self.config.near_obstacle_cost as f32 * 2.0;
                    }
                }
            }
        }
        cost[si] = cost[si].min(1.0);
        Some((w, cost, si))
    }

    /// The explored free cells the agent can reach from `from` (through any passable
    /// cell), with their centres: the candidates of PTD's argmax.
    pub fn reachable_free_cells(&self, map: &TopViewMap, from: WorldPoint) -> Vec<(Cell, WorldPoint)> {
        let Some((w, cost, si)) = self.prepared(map, from, &[from]) else { return Vec::new() };
        let mut seen = vec![false; cost.len()];
        let mut stack = vec![si];
        seen[si] = true;
        let mut out = Vec::new();
        while let Some(i) = stack.pop() {
            let c = w.cell(i);
            if map.is_free(c) {
                out.push((c, map.geometry.center(c)));
            }
            for (dr, dc, _) in NEIGHBOURS {
                if let Some(ni) = w.idx(Cell::new(c.row + dr, c.col + dc)) {
                    if !seen[ni] && cost[ni].is_finite() {
                        seen[ni] = true;
                        stack.push(ni);
                    }
                }
            }
        }
        out.sort_by_key(|(c, _)| *c);
        out
    }

    /// The cheapest path from `from` to any cell within `tolerance` metres of `goal`, or
    /// `None` when no such cell is reachable.
    pub fn plan(&self, map: &TopViewMap, from: WorldPoint, goal: WorldPoint, tolerance: f64) -> Option<Plan> {
        let g = map.geometry;
        let (w, cost, si) = self.prepared(map, from, &[from, goal])?;
        let disc = GoalDisc::new(g, goal, tolerance);
        let goals = disc.cells_in(&w, &cost);
        let (t, found) = marching::march(&w, &cost, si, g.cell_size() as f32, &goals);
        let end = found?;
        let corners = marching::pull_string(&w, &cost, &marching::descend(&w, &cost, &t, end));
        let at = |i: usize| g.center(w.cell(i));
        let length = corners.windows(2).map(|s| at(s[0]).distance(at(s[1]))).sum();
        let path = marching::along(&w, &corners).into_iter().map(at).collect();
        Some(Plan { path, cost: f64::from(t[end]), length })
    }

    /// The cost of the cheapest path from `from` to every cell of the planning window (one
    /// fast march, [`marching`]), so that many goals can be weighed by path cost at the price
    /// of one march; `None` when `from` is off the map.
    pub fn costs_from(&self, map: &TopViewMap, from: WorldPoint) -> Option<CostField> {
        let (w, cost, si) = self.prepared(map, from, &[from])?;
        let (dist, _) = marching::march(&w, &cost, si, map.geometry.cell_size() as f32, &[]);
        Some(CostField { geometry: map.geometry, r0: w.r0, c0: w.c0, rows: w.rows, cols: w.cols, dist })
    }
}

/// The cells within `radius` cells of a goal given in world metres, in cell units (the
/// goal test and the heuristic of [`Planner::plan`], and [`CostField::within`]).
struct GoalDisc {
    row: f64,
    col: f64,
    radius: f64,
}

impl GoalDisc {
    fn new(g: MapGeometry, goal: WorldPoint, tolerance: f64) -> Self {
        Self {
            row: (goal.y - g.origin.y) * g.cells_per_meter - 0.5,
            col: (goal.x - g.origin.x) * g.cells_per_meter - 0.5,
            radius: tolerance * g.cells_per_meter,
        }
    }

    /// The squared distance of `c` from the goal, cells².
    fn distance2(&self, c: Cell) -> f64 {
        (f64::from(c.row) - self.row).powi(2) + (f64::from(c.col) - self.col).powi(2)
    }

    fn contains(&self, c: Cell) -> bool {
        self.distance2(c) <= self.radius * self.radius
    }

    /// The cells of window `w` inside the disc that `cost` lets one pass, as window indices.
    fn cells_in(&self, w: &CostWindow, cost: &[f32]) -> Vec<usize> {
        let r = self.radius.ceil() as i32 + 1;
        let (row, col) = (self.row.round() as i32, self.col.round() as i32);
        (-r..=r)
            .flat_map(|dr| (-r..=r).map(move |dc| Cell::new(row + dr, col + dc)))
            .filter(|&c| self.contains(c))
            .filter_map(|c| w.idx(c))
            .filter(|&i| cost[i].is_finite())
            .collect()
    }
}

/// The cheapest path cost from one place to every cell of a planning window
/// ([`Planner::costs_from`]), metres times cell costs; infinite where no path leads.
#[derive(Debug, Clone)]
pub struct CostField {
    geometry: MapGeometry,
    r0: i32,
    c0: i32,
    rows: i32,
    cols: i32,
    dist: Vec<f32>,
}

impl CostField {
    /// The path cost to cell `c` (infinite outside the window or out of reach).
    pub fn at(&self, c: Cell) -> f64 {
        let (r, k) = (c.row - self.r0, c.col - self.c0);
        if r < 0 || k < 0 || r >= self.rows || k >= self.cols {
            return f64::INFINITY;
        }
        f64::from(self.dist[(r * self.cols + k) as usize])
    }

    /// The cost of the cheapest path to any cell within `tolerance` metres of `goal`: what
    /// [`Planner::plan`] would find, as [`Plan::cost`].
    pub fn within(&self, goal: WorldPoint, tolerance: f64) -> f64 {
        let disc = GoalDisc::new(self.geometry, goal, tolerance);
        let r = disc.radius.ceil() as i32 + 1;
        let Some(centre) = self.geometry.cell_of(goal) else { return f64::INFINITY };
        (-r..=r)
            .flat_map(|dr| (-r..=r).map(move |dc| Cell::new(centre.row + dr, centre.col + dc)))
            .filter(|c| disc.contains(*c))
            .map(|c| self.at(c))
            .fold(f64::INFINITY, f64::min)
    }
}

/// The distance from a cell's centre to the nearest point of the cell `(dr, dc)` cells
/// away, in cells: what the body's radius is kept from (an obstacle cell's surface is up to
/// half a cell nearer than its centre).
fn surface_distance(dr: i32, dc: i32) -> f64 {
    let gap = |d: i32| (f64::from(d.abs()) - 0.5).max(0.0);
    gap(dr).hypot(gap(dc))
}

const NEIGHBOURS: [(i32, i32, f32); 8] = [
    (0, 1, 1.0),
    (1, 0, 1.0),
    (0, -1, 1.0),
    (-1, 0, 1.0),
    (1, 1, std::f32::consts::SQRT_2),
    (1, -1, std::f32::consts::SQRT_2),
    (-1, 1, std::f32::consts::SQRT_2),
    (-1, -1, std::f32::consts::SQRT_2),
];

#[cfg(test)]
mod tests;
