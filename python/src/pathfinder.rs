//! `NativePathFinder`: the part of habitat-sim's `habitat_sim.nav.PathFinder` that habitat-lab
//! and its users call, over the built-in simulator's house: what is navigable (the body's
//! own test, as the dynamics move it), the nearest navigable point, seeded random points,
//! shortest paths to one or many ends with their geodesic length, islands, area, bounds.
//! Points cross in Habitat's frame (y up, −z north), on the floor plane.

use crate::sim::world_of;
use crate::value_error;
use pyo3::prelude::*;
use std::sync::Arc;
use topvnav_core::{BodyConfig, Rng, WorldPoint};
use topvnav_sim::goal::ViewPoints;
use topvnav_sim::habitat_dataset::habitat_position;
use topvnav_sim::{GridCell, House};

/// A point of the house is navigable for `body` when the body's disc stands on a room's
/// floor there touching nothing it would hit (the test the dynamics keep), or it lies in a
/// navigable cell of the grid (which keeps a few millimetres of margin more).
pub fn navigable_at(house: &House, body: &BodyConfig, p: WorldPoint) -> bool {
    house.grid.is_navigable_at(p)
        || (house.world.room_index_at(p).is_some() && !house.world.disc_collides(p, body.radius, body.height))
}

/// Farther than this from any navigable cell, a point snaps to nothing, metres.
const SNAP_RADIUS: f64 = 1.0;

/// The path finder of one house.
#[pyclass(unsendable)]
pub struct NativePathFinder {
    house: Arc<House>,
    body: BodyConfig,
    rng: Rng,
    /// Each navigable cell's 8-connected island (0: not navigable) and the islands' sizes.
    islands: Option<(Vec<u32>, Vec<usize>)>,
    /// The ends of the latest path asked for, with their distance field.
    ends: Option<(Vec<GridCell>, ViewPoints)>,
}

impl NativePathFinder {
    /// The path finder of `house` for `body`.
    pub fn new(house: Arc<House>, body: BodyConfig) -> Self {
        Self { house, body, rng: Rng::new(0), islands: None, ends: None }
    }

    /// The navigable cell a point stands in, or the nearest within [`SNAP_RADIUS`].
    fn cell_near(&self, p: WorldPoint) -> Option<GridCell> {
        let grid = &self.house.grid;
        grid.cell_of(p).filter(|c| grid.is_navigable(*c)).or_else(|| grid.nearest_navigable(p, SNAP_RADIUS))
    }
}

#[pymethods]
impl NativePathFinder {
    /// Whether the body can stand at the Habitat point `p`.
    fn is_navigable(&self, p: [f64; 3]) -> bool {
        navigable_at(&self.house, &self.body, world_of(p))
    }

    /// `p` itself where it is navigable, else the centre of the nearest navigable cell
    /// within a metre; None where there is none (habitat-sim answers NaNs).
    fn snap_point(&self, p: [f64; 3]) -> Option<[f64; 3]> {
        let q = world_of(p);
        if navigable_at(&self.house, &self.body, q) {
            return Some(habitat_position(q));
        }
        self.house.grid.nearest_navigable(q, SNAP_RADIUS).map(|c| habitat_position(self.house.grid.center(c)))
    }

    /// A navigable point drawn uniformly over the navigable cells (the draws of `seed`).
    fn random_navigable_point(&mut self) -> PyResult<[f64; 3]> {
        let grid = &self.house.grid;
        let cells: Vec<GridCell> = grid.navigable_cells().collect();
        if cells.is_empty() {
            return Err(value_error("the house has no navigable floor"));
        }
        let c = cells[self.rng.below(cells.len())];
        Ok(habitat_position(grid.center(c)))
    }

    /// Seeds [`Self::random_navigable_point`].
    fn seed(&mut self, seed: u64) {
        self.rng = Rng::new(seed);
    }

    /// The shortest path from `start` to the nearest of `ends`: its points (the start, the
    /// cells it passes, the end reached) and its geodesic length (the simulator's, as
    /// `geodesic_distance` measures it); no points and an infinite length where none leads
    /// there.
    fn find_path(&mut self, start: [f64; 3], ends: Vec<[f64; 3]>) -> (Vec<[f64; 3]>, f64) {
        let grid = &self.house.grid;
        let mut cells: Vec<GridCell> = ends.iter().filter_map(|e| self.cell_near(world_of(*e))).collect();
        cells.sort_by_key(|c| (c.y, c.x));
        cells.dedup();
        if self.ends.as_ref().is_none_or(|(k, _)| *k != cells) {
            self.ends = Some((cells.clone(), ViewPoints::new(grid, cells)));
        }
        let Some((_, view)) = &self.ends else { return (Vec::new(), f64::INFINITY) };
        let from = world_of(start);
        let distance = view.distance_near(grid, from);
        let Some(walk) =
            self.cell_near(from).filter(|_| distance.is_finite()).and_then(|c| grid.descend(&view.field, c))
        else {
            return (Vec::new(), f64::INFINITY);
        };
        let last = grid.center(*walk.last().unwrap_or(&walk[0]));
        // The requested end the path reached: the one nearest its last cell.
        let end = ends.iter().map(|e| world_of(*e)).min_by(|a, b| a.distance(last).total_cmp(&b.distance(last)));
        let mut points = vec![habitat_position(from)];
        points.extend(walk.iter().map(|c| habitat_position(grid.center(*c))));
        points.extend(end.map(habitat_position));
        (points, distance)
    }

    /// The radius of the island (8-connected navigable floor) `p` stands on: the farthest
    /// of its cells from their centroid, metres (0 off the floor).
    fn island_radius(&mut self, p: [f64; 3]) -> f64 {
        let Some(c) = self.cell_near(world_of(p)) else { return 0.0 };
        let grid = &self.house.grid;
        let (labels, _) = self.islands.get_or_insert_with(|| grid.components());
        let island = labels[grid.index(c)];
        let members: Vec<WorldPoint> = labels
            .iter()
            .enumerate()
            .filter(|(_, l)| **l == island)
            .map(|(i, _)| grid.center(GridCell { x: (i % grid.nx as usize) as u32, y: (i / grid.nx as usize) as u32 }))
            .collect();
        let n = members.len().max(1) as f64;
        let centre = members.iter().fold(WorldPoint::new(0.0, 0.0), |s, m| s + *m) * (1.0 / n);
        members.iter().map(|m| m.distance(centre)).fold(0.0, f64::max)
    }

    /// The navigable floor's area, square metres.
    fn navigable_area(&self) -> f64 {
        let grid = &self.house.grid;
        grid.navigable_cells().count() as f64 * grid.resolution * grid.resolution
    }

    /// The navigable floor's bounding box in Habitat's frame: (lower corner, upper corner).
    fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let grid = &self.house.grid;
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for c in grid.navigable_cells() {
            let h = habitat_position(grid.center(c));
            for k in 0..3 {
                lo[k] = lo[k].min(h[k]);
                hi[k] = hi[k].max(h[k]);
            }
        }
        (lo, hi)
    }
}
