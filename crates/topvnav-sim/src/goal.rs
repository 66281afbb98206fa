//! The goal of an ObjectNav episode: where the agent must stop, and the rule that says
//! whether it stopped well.
//!
//! The *goal region* is the set of navigable cells within `view_distance` of the nearest
//! surface (footprint) of some instance of the goal category, with a line of sight to it
//! that no wall blocks: Habitat's "view points", computed on our grid. Two rules are
//! configuration, not code:
//! * the paper's (default): stopped inside the region (within 1.0 m of the object) with
//!   the object visible in the last frame;
//! * Habitat's: stopped within 0.1 m (geodesic) of a view point, visibility not checked.

use crate::navgrid::{DistanceField, GridCell, NavGrid};
use crate::world::World;
use serde::{Deserialize, Serialize};
use topvnav_core::{Category, SemanticImage, WorldPoint};

/// How many pixels of a semantic frame (`ids`, instance ids) show one of the goal's
/// instances `goal` (the privileged check of "goal in view", for every simulator).
pub fn goal_pixels(ids: &[u32], goal: &[u32]) -> usize {
    let mut distinct = goal.to_vec();
    distinct.sort_unstable();
    distinct.dedup();
    match distinct.last() {
        None => 0,
        // A few instances: one equality pass each, which vectorises (a frame of 307,200
        // ids in tens of microseconds); a search of `goal` per pixel does not.
        Some(_) if distinct.len() <= 4 => distinct.iter().map(|g| ids.iter().filter(|&&i| i == *g).count()).sum(),
        // Many: one pass through a table of the ids that are goal instances.
        Some(&max) if max < 1 << 20 => {
            let mut table = vec![false; max as usize + 1];
            for &g in &distinct {
                table[g as usize] = true;
            }
            ids.iter().filter(|&&i| table.get(i as usize).copied().unwrap_or(false)).count()
        }
        Some(_) => ids.iter().filter(|i| distinct.binary_search(i).is_ok()).count(),
    }
}

/// How many pixels show one of the goal's instances nearer than `max` metres (`depth` in
/// metres, pixel for pixel with `ids`): what tells a stop at a false detection from one at
/// a real goal too far away.
pub fn near_goal_pixels(ids: &[u32], depth: &[f32], goal: &[u32], max: f32) -> usize {
    ids.iter().zip(depth).filter(|(id, d)| **d <= max && goal.contains(id)).count()
}

#[cfg(test)]
mod pixel_tests {
    use super::*;

    #[test]
    fn goal_pixels_count_each_pixel_of_any_goal_instance_once() {
        let ids = [0, 3, 3, 7, 9, 3, 7, 1, 0];
        assert_eq!(goal_pixels(&ids, &[]), 0);
        assert_eq!(goal_pixels(&ids, &[3]), 3);
        assert_eq!(goal_pixels(&ids, &[7, 3]), 5);
        // An instance named twice is still counted once a pixel.
        assert_eq!(goal_pixels(&ids, &[3, 7, 3]), 5);
        assert_eq!(goal_pixels(&ids, &[4, 5]), 0);
        // Many instances (a table), and ids beyond any table (a search): the same counts.
        assert_eq!(goal_pixels(&ids, &[1, 3, 7, 9, 11, 13]), 7);
        assert_eq!(goal_pixels(&[5_000_000, 3, 5_000_000], &[1, 2, 3, 4, 5, 5_000_000]), 3);
        // Near pixels: only those at most 2 m away.
        let depth = [1.0, 1.0, 3.0, 2.0, 1.0, 2.5, 0.5, 1.0, 1.0];
        assert_eq!(near_goal_pixels(&ids, &depth, &[3, 7], 2.0), 3);
    }
}

/// When a stop counts as a success.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SuccessRule {
    /// Radius around the goal object's surface that forms the goal region, metres.
    pub view_distance: f64,
    /// How far (geodesic) outside the goal region a stop still counts, metres.
    pub tolerance: f64,
    /// Whether the goal object must be visible in the last frame.
    pub require_visible: bool,
    /// Pixels of the goal in the last frame that count as "visible".
    pub min_visible_pixels: usize,
    /// Whether the forced stop at the step limit is judged like a stop the agent called
    /// (habitat-lab: no).
    pub forced_stop_counts: bool,
    /// Whether a place of the goal region must see the goal (no wall in between), as
    /// habitat's view points and the paper's "visible" do; SemExp's maps count every place
    /// within `view_distance`, through walls (its goal mask dilated by `success_dist`).
    pub line_of_sight: bool,
}

impl Default for SuccessRule {
    fn default() -> Self {
        Self::paper()
    }
}

impl SuccessRule {
    /// The paper's rule: within 1.0 m of the goal's surface, goal visible.
    pub fn paper() -> Self {
        Self {
            view_distance: 1.0,
            tolerance: 0.0,
            require_visible: true,
            min_visible_pixels: 10,
            forced_stop_counts: false,
            line_of_sight: true,
        }
    }

    /// habitat-lab's ObjectNav rule: within 0.1 m of a view point (view points within 1.0 m).
    pub fn habitat() -> Self {
        Self {
            view_distance: 1.0,
            tolerance: 0.1,
            require_visible: false,
            min_visible_pixels: 1,
            forced_stop_counts: false,
            line_of_sight: true,
        }
    }

    /// SemExp's rule for its Gibson episodes (`objectgoal_env.py`, `success_dist = 1.0`): the
    /// stop's map cell lies in the goal's cells dilated by 1 m, walls or not, nothing visible.
    pub fn semexp() -> Self {
        Self {
            view_distance: 1.0,
            tolerance: 0.0,
            require_visible: false,
            min_visible_pixels: 1,
            forced_stop_counts: false,
            line_of_sight: false,
        }
    }
}

/// The goal region of a category in one house, with its geodesic distance field.
#[derive(Debug, Clone)]
pub struct GoalRegion {
    /// The goal category.
    pub category: Category,
    /// Indices (into `Scene::objects`) of its instances.
    pub objects: Vec<usize>,
    /// Instance ids of those objects.
    pub instance_ids: Vec<u32>,
    /// `mask[grid.index(c)]` is true for the region's cells.
    pub mask: Vec<bool>,
    /// The region's cells and the geodesic distance to them.
    pub view_points: ViewPoints,
    /// `cell_objects[k]` is the index (into `objects`) of the instance that
    /// `view_points.cells[k]` views (the first, where it views several).
    pub cell_objects: Vec<usize>,
    /// Height of the sight lines walls may block, metres.
    pub sight_height: f64,
}

impl GoalRegion {
    /// The region of `category` in `world` under `rule`'s view distance; `camera_height` is
    /// the height of the sight lines that walls may block.
    pub fn new(world: &World, grid: &NavGrid, category: Category, rule: &SuccessRule, camera_height: f64) -> Self {
        let objects: Vec<usize> =
            world.scene.objects.iter().enumerate().filter(|(_, o)| o.category == category).map(|(i, _)| i).collect();
        let mut mask = vec![false; grid.nx as usize * grid.ny as usize];
        let mut cells = Vec::new();
        let mut cell_objects = Vec::new();
        let reach = rule.view_distance;
        for (k, &oi) in objects.iter().enumerate() {
            let bb = world.scene.objects[oi]
                .boxes
                .iter()
                .fold(crate::geom2d::Aabb::EMPTY, |b, x| b.union(x.footprint().aabb()))
                .grown(reach);
            let (Some(lo), Some(hi)) = (grid.cell_of(bb.min.clamp_to(grid)), grid.cell_of(bb.max.clamp_to(grid)))
            else {
                continue;
            };
            for y in lo.y..=hi.y {
                for x in lo.x..=hi.x {
                    let c = GridCell { x, y };
                    let i = grid.index(c);
                    if mask[i] || !grid.is_navigable(c) {
                        continue;
                    }
                    let p = grid.center(c);
                    let near = if rule.line_of_sight {
                        world.object_in_view(oi, p, reach, camera_height.min(world.scene.wall_height))
                    } else {
                        world.object_distance(oi, p) <= reach
                    };
                    if near {
                        mask[i] = true;
                        cells.push(c);
                        cell_objects.push(k);
                    }
                }
            }
        }
        let view_points = ViewPoints::new(grid, cells);
        let instance_ids = objects.iter().map(|&oi| world.scene.objects[oi].id).collect();
        let sight_height = camera_height.min(world.scene.wall_height);
        Self { category, objects, instance_ids, mask, view_points, cell_objects, sight_height }
    }

    /// The region's cells.
    pub fn cells(&self) -> &[GridCell] {
        &self.view_points.cells
    }

    /// Geodesic distance from `p` to the region, metres, for metrics ([`ViewPoints::distance`]).
    pub fn distance(&self, grid: &NavGrid, p: WorldPoint) -> f64 {
        self.view_points.distance(grid, p)
    }

    /// Geodesic distance from `p` to the region through `p`'s cell or a navigable cell
    /// within 15 cm of it ([`ViewPoints::distance_near`]).
    pub fn distance_near(&self, grid: &NavGrid, p: WorldPoint) -> f64 {
        self.view_points.distance_near(grid, p)
    }

    /// An admissible A* heuristic towards the region: straight-line distance to the nearest
    /// instance, less the view distance.
    pub fn heuristic<'a>(&'a self, world: &'a World, reach: f64) -> impl Fn(WorldPoint) -> f64 + 'a {
        move |p| {
            self.objects.iter().map(|&oi| world.object_distance(oi, p)).fold(f64::INFINITY, f64::min) - reach - 0.05
        }
    }

    /// How many pixels of the last frame show an instance of the goal.
    pub fn visible_pixels(&self, semantic: &SemanticImage) -> usize {
        goal_pixels(&semantic.ids, &self.instance_ids)
    }

    /// Whether a frame shows the goal: an instance of it in at least `min_pixels` pixels.
    pub fn in_frame(&self, semantic: &SemanticImage, min_pixels: usize) -> bool {
        semantic.categories.iter().any(|(id, _)| self.instance_ids.contains(id))
            && self.visible_pixels(semantic) >= min_pixels
    }

    /// Whether some point of a goal instance's footprint within `view_distance` (straight
    /// line) of `p` has no wall in between ([`World::object_in_view`]): the paper's "within
    /// 1 m of the goal", measured where the agent really stands rather than on the grid.
    pub fn within_view(&self, world: &World, rule: &SuccessRule, p: WorldPoint) -> bool {
        self.objects.iter().any(|&oi| world.object_in_view(oi, p, rule.view_distance, self.sight_height))
    }

    /// The distance half of the success rule: with no tolerance (the paper's rule) within
    /// view distance of the goal; with a tolerance (Habitat's), within that geodesic
    /// distance of a view point.
    pub fn is_near(&self, world: &World, grid: &NavGrid, rule: &SuccessRule, p: WorldPoint) -> bool {
        if rule.tolerance <= 0.0 {
            self.within_view(world, rule, p)
        } else {
            self.distance(grid, p) <= rule.tolerance + 1e-9
        }
    }

    /// Whether a stop at `p` with this last frame succeeds under `rule`: with no tolerance
    /// (the paper's rule) the agent must be within view distance of the goal; with a
    /// tolerance (Habitat's), within that geodesic distance of a view point.
    pub fn is_success(
        &self,
        world: &World,
        grid: &NavGrid,
        rule: &SuccessRule,
        p: WorldPoint,
        semantic: Option<&SemanticImage>,
    ) -> bool {
        let near = self.is_near(world, grid, rule, p);
        let seen = !rule.require_visible || semantic.is_some_and(|s| self.visible_pixels(s) >= rule.min_visible_pixels);
        near && seen
    }
}

/// Navigable cells from which a goal counts as reached (Habitat's "view points", on our
/// grid) with the geodesic distance field to them: what a goal region measures distances
/// with, and what the habitat-lab backend's `geodesic_distance` computes for any list of
/// view points, so both give the same number.
#[derive(Debug, Clone)]
pub struct ViewPoints {
    /// The cells.
    pub cells: Vec<GridCell>,
    /// Geodesic distance from every cell to the nearest of `cells`.
    pub field: DistanceField,
}

impl ViewPoints {
    /// The view points `cells` of `grid`, with their distance field.
    pub fn new(grid: &NavGrid, cells: Vec<GridCell>) -> Self {
        let field = grid.distance_field(&cells);
        Self { cells, field }
    }

    /// Geodesic distance from `p` to the view points, metres, for metrics.
    ///
    /// The agent's body may touch obstacles where the grid (which keeps a few millimetres
    /// of margin) has no navigable cell; there the distance is taken through the nearest
    /// navigable cell within 15 cm ([`ViewPoints::distance_near`]). Where there is none
    /// (the agent is shut in a pocket the grid does not reach), the straight-line distance
    /// to the nearest view point stands in, so the result is finite whenever there is one.
    pub fn distance(&self, grid: &NavGrid, p: WorldPoint) -> f64 {
        let d = self.distance_near(grid, p);
        if d.is_finite() {
            return d;
        }
        self.cells.iter().map(|c| grid.center(*c).distance(p)).fold(f64::INFINITY, f64::min)
    }

    /// Geodesic distance from `p` to the view points through `p`'s cell or a navigable cell
    /// within 15 cm of it; infinite when there is none. 15 cm never reaches across a wall:
    /// navigable cells on the two sides of a 10 cm wall are at least 0.47 m apart.
    pub fn distance_near(&self, grid: &NavGrid, p: WorldPoint) -> f64 {
        let d = f64::from(self.field.at_point(grid, p));
        if d.is_finite() {
            return d;
        }
        let Some(c) = grid.cell_of(p) else { return f64::INFINITY };
        let r = (0.15 / grid.resolution).ceil() as i64;
        let mut best = f64::INFINITY;
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (i64::from(c.x) + dx, i64::from(c.y) + dy);
                if x < 0 || y < 0 || x >= i64::from(grid.nx) || y >= i64::from(grid.ny) {
                    continue;
                }
                let n = GridCell { x: x as u32, y: y as u32 };
                let v = f64::from(self.field.at(grid, n));
                let off = grid.center(n).distance(p);
                if v.is_finite() && off <= 0.15 {
                    best = best.min(v + off);
                }
            }
        }
        best
    }
}

trait ClampTo {
    fn clamp_to(self, grid: &NavGrid) -> Self;
}

impl ClampTo for WorldPoint {
    fn clamp_to(self, grid: &NavGrid) -> Self {
        let max = grid.origin
            + WorldPoint::new(f64::from(grid.nx) * grid.resolution - 1e-9, f64::from(grid.ny) * grid.resolution - 1e-9);
        WorldPoint::new(self.x.clamp(grid.origin.x, max.x), self.y.clamp(grid.origin.y, max.y))
    }
}
