//! `NativeSim`: the built-in simulator as habitat-lab's simulator (`TopvnavSim-v0`, the
//! `topvnav.habitat_backend` package's engine).

use crate::{config_of, depth_encoding, image_array, value_error};
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray3};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::path::Path;
use std::sync::Arc;
use topvnav_core::habitat::{action_of_index, tilt_after, DepthEncoding, HabitatPose};
use topvnav_core::{Action, Observation, Pose, Rng, WorldPoint};
use topvnav_sim::dynamics::apply;
use topvnav_sim::env::observe;
use topvnav_sim::goal::ViewPoints;
use topvnav_sim::habitat_dataset::{habitat_position, habitat_rotation, object_bounds, scene_of_id};
use topvnav_sim::{AgentState, GridCell, House, HouseCache, SimConfig};

/// The built-in simulator as a habitat-lab simulator's engine (`topvnav.habitat_backend`):
/// a house, an agent body moved by the same dynamics as `topvnav eval`, the renderer, and
/// geodesic distances to any view points. Poses cross in Habitat's frame, converted in
/// `topvnav_core::habitat` and `topvnav_sim::habitat_dataset` only.
#[pyclass(unsendable)]
pub struct NativeSim {
    config: SimConfig,
    depth: DepthEncoding,
    houses: HouseCache,
    house: Option<Arc<House>>,
    state: AgentState,
    collided: bool,
    last: Option<Observation<'static>>,
    view_points: Option<(Vec<GridCell>, ViewPoints)>,
    /// The goal of the greedy follower and its distance field.
    follow: Option<(Vec<GridCell>, ViewPoints)>,
    /// The cells of the house's largest connected floor, found on the first draw.
    navigable: Option<Vec<u32>>,
    rng: Rng,
}

#[pymethods]
impl NativeSim {
    /// `config_toml`: a topvnav configuration whose `[sim.sensors]` and `[sim.body]` the
    /// Python side filled in from habitat-lab's simulator config; `colour`: whether an RGB
    /// sensor reads colour (without one the renderer skips shading, as `topvnav eval`
    /// does); `depth`: "metres" or "normalized", the depth sensor's encoding.
    #[new]
    #[pyo3(signature = (config_toml, source, colour=true, depth="metres"))]
    fn new(config_toml: &str, source: &str, colour: bool, depth: &str) -> PyResult<Self> {
        let mut config = config_of(config_toml, source, None)?.sim;
        config.sensors.colour = colour;
        Ok(Self {
            depth: depth_encoding(depth)?,
            config,
            houses: HouseCache::default(),
            house: None,
            state: AgentState { pose: Pose::new(WorldPoint::new(0.0, 0.0), 0.0), pitch: 0.0 },
            collided: false,
            last: None,
            view_points: None,
            follow: None,
            navigable: None,
            rng: Rng::new(0),
        })
    }

    /// Loads the house a Habitat scene id names (`topvnav/seed-N` or a scene file).
    fn load(&mut self, scene_id: &str) -> PyResult<()> {
        let scene = scene_of_id(scene_id).ok_or_else(|| {
            value_error(format!(
                "scene {scene_id:?}: TopvnavSim-v0 plays scenes named seed-N (a generated house, as \
                 `topvnav episodes --habitat-dataset` writes them) or topvnav scene files (docs/scene-format.md); \
                 this is neither"
            ))
        })?;
        let house = self.houses.get(&scene, Path::new(""), &self.config.body).map_err(value_error)?;
        self.house = Some(house);
        self.view_points = None;
        self.follow = None;
        self.navigable = None;
        self.last = None;
        Ok(())
    }

    /// Places the agent at a Habitat pose (camera level); `heading`, when given, is the
    /// exact heading of ours that the quaternion stands for (a dataset's `start_heading`).
    #[pyo3(signature = (position, rotation, heading=None))]
    fn set_pose(&mut self, position: [f64; 3], rotation: [f64; 4], heading: Option<f64>) -> PyResult<()> {
        let mut pose = HabitatPose { position, yaw: HabitatPose::yaw_of_quaternion(rotation) }.to_world();
        if let Some(h) = heading {
            pose.heading = h;
        }
        self.state = AgentState { pose, pitch: 0.0 };
        self.collided = false;
        self.render()
    }

    /// The agent's Habitat pose: position [x, y, z] and rotation [x, y, z, w].
    fn pose(&self) -> ([f64; 3], [f64; 4]) {
        let p = self.state.pose;
        (habitat_position(p.position), habitat_rotation(p.heading))
    }

    /// The agent's exact state in our frame, to put back with [`Self::set_world_state`]:
    /// (x, y, heading, pitch).
    fn world_state(&self) -> (f64, f64, f64, f64) {
        let s = self.state;
        (s.pose.position.x, s.pose.position.y, s.pose.heading, s.pitch)
    }

    /// Puts back a state of [`Self::world_state`] and renders.
    fn set_world_state(&mut self, x: f64, y: f64, heading: f64, pitch: f64) -> PyResult<()> {
        self.state = AgentState { pose: Pose::new(WorldPoint::new(x, y), heading), pitch };
        self.render()
    }

    /// Applies an action index (0 stop, 1 move_forward, 2 turn_left, 3 turn_right, 4
    /// look_up, 5 look_down) with `topvnav eval`'s dynamics and renders; whether a move
    /// collided.
    fn step(&mut self, action: i64) -> PyResult<bool> {
        let a: Action = action_of_index(action).ok_or_else(|| value_error(format!("no action has index {action}")))?;
        let house = self.house()?;
        self.collided = apply(&house.world, &self.config.body, &mut self.state, a).collided;
        self.render()?;
        Ok(self.collided)
    }

    /// Tilts the camera by `degrees` (positive up) as one look action of that size,
    /// clamped at `max_tilt_deg` as `topvnav eval` clamps it, and renders.
    fn tilt(&mut self, degrees: f64) -> PyResult<()> {
        let action = if degrees >= 0.0 { Action::LookUp } else { Action::LookDown };
        let a = &self.config.body;
        self.state.pitch = tilt_after(self.state.pitch, action, degrees.abs(), a.max_tilt_deg);
        self.render()
    }

    /// Whether the latest move collided.
    fn collided(&self) -> bool {
        self.collided
    }

    /// The latest frame, handed over (each frame can be taken once): rgb (H, W, 3) uint8
    /// (None without colour), depth (H, W, 1) float32 in the sensor's encoding (metres
    /// within the range, or habitat-lab's normalisation `(d − min) / (max − min)`, the same
    /// float32 operations as its `HabitatSimDepthSensor`), semantic (H, W, 1) uint32
    /// instance ids (as habitat-sim's sensor gives them; the Python sensor views them as
    /// habitat-lab's int32 without a copy).
    #[allow(clippy::type_complexity)]
    fn take_frame<'py>(
        &mut self,
        py: Python<'py>,
    ) -> PyResult<(Option<Bound<'py, PyArray3<u8>>>, Bound<'py, PyArray3<f32>>, Bound<'py, PyArray3<u32>>)> {
        let obs =
            self.last.take().ok_or_else(|| PyRuntimeError::new_err("no new frame: set_pose() or step() first"))?;
        let (w, h) = (obs.depth.width as usize, obs.depth.height as usize);
        let rgb = if obs.rgb.data.is_empty() { None } else { Some(image_array(py, obs.rgb)?) };
        let (lo, hi) = (obs.depth.min, obs.depth.max);
        let mut d = obs.depth.data.into_owned();
        // The renderer's depth already lies in the sensor's range, so metres are handed
        // over as they are (a clipping pass would cost 0.07 ms a frame for nothing).
        if self.depth == DepthEncoding::Normalized {
            self.depth.encode_clipped(&mut d, lo, hi);
        }
        let depth = Array3::from_shape_vec((h, w, 1), d).map_err(value_error)?.into_pyarray(py);
        let ids = obs.semantic.map_or_else(|| vec![0; w * h], |s| s.ids.into_owned());
        let semantic = Array3::from_shape_vec((h, w, 1), ids).map_err(value_error)?.into_pyarray(py);
        Ok((rgb, depth, semantic))
    }

    /// Sets the points [`Self::geodesic_distance`] measures to (Habitat points; each is
    /// taken at its grid cell, those off navigable floor dropped) and builds their
    /// geodesic distance field, unless they are the cells already set. Returns how many
    /// cells they fall on.
    fn set_targets(&mut self, targets: Vec<[f64; 3]>) -> PyResult<usize> {
        let house = self.house()?;
        let grid = &house.grid;
        let mut cells: Vec<GridCell> =
            targets.iter().filter_map(|t| grid.cell_of(world_of(*t))).filter(|c| grid.is_navigable(*c)).collect();
        cells.sort_by_key(|c| (c.y, c.x));
        cells.dedup();
        if self.view_points.as_ref().is_none_or(|(k, _)| *k != cells) {
            let v = ViewPoints::new(grid, cells.clone());
            self.view_points = Some((cells, v));
        }
        Ok(self.view_points.as_ref().map_or(0, |(k, _)| k.len()))
    }

    /// Geodesic distance, metres, from the Habitat point `a` to the nearest target of
    /// [`Self::set_targets`], measured as our goal regions measure it
    /// (`ViewPoints::distance`): with a dataset's view points, exactly the distance to the
    /// goal region in `topvnav eval`'s records. Infinite when no target is on navigable floor.
    fn geodesic_distance(&self, a: [f64; 3]) -> PyResult<f64> {
        let house = self.house()?;
        match &self.view_points {
            Some((cells, v)) if !cells.is_empty() => Ok(v.distance(&house.grid, world_of(a))),
            Some(_) => Ok(f64::INFINITY),
            None => Err(PyRuntimeError::new_err("no targets: set_targets() first")),
        }
    }

    /// Whether the agent's body can stand at a Habitat point
    /// ([`crate::pathfinder::navigable_at`]): true wherever the dynamics have put it.
    fn is_navigable(&self, p: [f64; 3]) -> PyResult<bool> {
        Ok(crate::pathfinder::navigable_at(&*self.house()?, &self.config.body, world_of(p)))
    }

    /// The path finder of the house loaded now (habitat-sim's `sim.pathfinder`).
    fn pathfinder(&self) -> PyResult<crate::pathfinder::NativePathFinder> {
        Ok(crate::pathfinder::NativePathFinder::new(self.house()?, self.config.body))
    }

    /// The next action of a greedy walker from the agent's pose to the Habitat point
    /// `goal` (habitat-sim's `GreedyGeodesicFollower.next_action_along`): 0 stop once
    /// within `radius` metres (geodesic) of it, else 1 move_forward, 2 turn_left or 3
    /// turn_right, chosen on the true dynamics as the built-in oracle chooses
    /// ([`topvnav_sim::oracle::greedy_step`]); None where no action gets closer.
    fn greedy_action(&mut self, goal: [f64; 3], radius: f64) -> PyResult<Option<usize>> {
        let house = self.house()?;
        let grid = &house.grid;
        let cells: Vec<GridCell> = grid
            .cell_of(world_of(goal))
            .filter(|c| grid.is_navigable(*c))
            .or_else(|| grid.nearest_navigable(world_of(goal), 1.0))
            .into_iter()
            .collect();
        if self.follow.as_ref().is_none_or(|(k, _)| *k != cells) {
            self.follow = Some((cells.clone(), ViewPoints::new(grid, cells)));
        }
        let Some((_, view)) = &self.follow else { return Ok(None) };
        let distance = |p: WorldPoint| view.distance_near(grid, p);
        if distance(self.state.pose.position) <= radius {
            return Ok(Some(Action::Stop.index()));
        }
        let level = AgentState { pitch: 0.0, ..self.state };
        let step = topvnav_sim::oracle::greedy_step(&house.world, &self.config.body, &level, &distance, radius);
        Ok(step.map(Action::index))
    }

    /// A navigable Habitat point, uniformly over the navigable cells of the largest
    /// connected floor (the seeded draws of `seed`).
    fn sample_navigable_point(&mut self) -> PyResult<[f64; 3]> {
        let house = self.house()?;
        let grid = &house.grid;
        if self.navigable.is_none() {
            let (labels, sizes) = grid.components();
            let main = (1..sizes.len())
                .max_by_key(|&l| sizes[l])
                .ok_or_else(|| value_error("the house has no navigable floor"))?;
            let cells = labels.iter().enumerate().filter(|(_, l)| **l as usize == main).map(|(i, _)| i as u32);
            self.navigable = Some(cells.collect());
        }
        let cells = self.navigable.as_deref().unwrap_or_default();
        if cells.is_empty() {
            return Err(value_error("the house has no navigable floor"));
        }
        let i = cells[self.rng.below(cells.len())] as usize;
        let c = GridCell { x: (i % grid.nx as usize) as u32, y: (i / grid.nx as usize) as u32 };
        Ok(habitat_position(grid.center(c)))
    }

    /// Seeds `sample_navigable_point`.
    fn seed(&mut self, seed: u64) {
        self.rng = Rng::new(seed);
    }

    /// The house's objects: (instance id, category name, centre [x, y, z] and size
    /// [x, y, z] of their bounding box in Habitat's frame).
    fn objects(&self) -> PyResult<Vec<SemanticObject>> {
        let house = self.house()?;
        Ok(house
            .world
            .scene
            .objects
            .iter()
            .map(|o| {
                let (lo, hi) = object_bounds(o);
                let c = habitat_position(WorldPoint::new((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0));
                (
                    o.id,
                    o.category.name(),
                    [c[0], (lo[2] + hi[2]) / 2.0, c[2]],
                    [hi[0] - lo[0], hi[2] - lo[2], hi[1] - lo[1]],
                )
            })
            .collect())
    }
}

impl NativeSim {
    fn house(&self) -> PyResult<Arc<House>> {
        self.house.clone().ok_or_else(|| PyRuntimeError::new_err("no scene loaded: reconfigure() first"))
    }

    fn render(&mut self) -> PyResult<()> {
        let house = self.house()?;
        self.last = Some(observe(&house.world, &self.config.sensors, &self.state));
        Ok(())
    }
}

/// One object of `NativeSim::objects`: instance id, category, box centre and size.
type SemanticObject = (u32, &'static str, [f64; 3], [f64; 3]);

/// A Habitat point on our floor plane.
pub fn world_of(p: [f64; 3]) -> WorldPoint {
    HabitatPose { position: p, yaw: 0.0 }.to_world().position
}
