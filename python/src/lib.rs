//! `topvnav._native`: the Rust side of the Python package. The Python modules
//! (`topvnav`, `topvnav.sim`, `topvnav.habitat`) wrap these classes with habitat-lab's
//! dictionaries; everything of the method stays in Rust.
//!
//! Images come in as numpy arrays borrowed for the call: the agent's observation reads
//! semantic ids and metres of depth where numpy holds them (normalised depth is decoded
//! into metres once, colour is copied); images going out hand their Rust buffer to numpy
//! (no second copy). Structured results (metrics, decisions, statistics) cross as JSON text.

use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use topvnav_core::acting::agent::Agent;
use topvnav_core::habitat::{action_of_index, tilt_after, DepthEncoding, GpsCompass, HabitatPose};
use topvnav_core::{Action, CameraPose, Category, DepthImage, Observation, RgbImage, SemanticImage};
use topvnav_core::{Pose, Rng, WorldPoint};
use topvnav_eval::{assemble, EpisodeRecord, EvalConfig};
use topvnav_sim::dynamics::apply;
use topvnav_sim::env::observe;
use topvnav_sim::goal::ViewPoints;
use topvnav_sim::habitat_dataset::{habitat_position, habitat_rotation, object_bounds, scene_of_id};
use topvnav_sim::{AgentState, Env, Episode, GridCell, House, HouseCache, SimConfig, Split};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn depth_encoding(name: &str) -> PyResult<DepthEncoding> {
    match name {
        "metres" | "meters" => Ok(DepthEncoding::Metres),
        "normalized" | "normalised" => Ok(DepthEncoding::Normalized),
        other => Err(value_error(format!("depth must be \"metres\" or \"normalized\", not {other:?}"))),
    }
}

/// Parses TOML text into a configuration with a preset on top; `source` names it in errors.
fn config_of(toml_text: &str, source: &str, preset: Option<&str>) -> PyResult<EvalConfig> {
    let mut cfg = EvalConfig::from_toml(toml_text, source).map_err(value_error)?;
    if let Some(p) = preset {
        cfg.apply_preset(p).map_err(value_error)?;
    }
    cfg.validate().map_err(value_error)?;
    Ok(cfg)
}

/// The shape of an array as (height, width, channels), accepting (H, W) for one channel.
fn hwc(shape: &[usize], what: &str, channels: &[usize]) -> PyResult<(usize, usize, usize)> {
    let (h, w, c) = match *shape {
        [h, w] => (h, w, 1),
        [h, w, c] => (h, w, c),
        _ => return Err(value_error(format!("{what} must have shape (H, W, C), got {shape:?}"))),
    };
    if !channels.contains(&c) || h == 0 || w == 0 {
        return Err(value_error(format!("{what} has shape {shape:?}; expected {channels:?} channels")));
    }
    Ok((h, w, c))
}

/// The TopV-Nav agent (or the frontier baseline) behind habitat-lab's Agent interface.
#[pyclass(unsendable)]
struct NativeAgent {
    config: EvalConfig,
    categories: Vec<Category>,
    depth: DepthEncoding,
    out: PathBuf,
    agent: Option<Agent>,
    semantic_categories: Vec<(u32, Category)>,
    pitch: f64,
    steps: u32,
}

#[pymethods]
impl NativeAgent {
    /// `config_toml`: the TOML of `topvnav eval --config` (may be empty); `preset`: an
    /// ablation preset; `categories`: the dataset's goal names in `objectgoal` order;
    /// `depth`: "metres" or "normalized"; `out`: where a model's reply cache lives.
    #[new]
    #[pyo3(signature = (config_toml, source, preset, categories, depth, out))]
    fn new(
        config_toml: &str,
        source: &str,
        preset: Option<&str>,
        categories: Vec<String>,
        depth: &str,
        out: &str,
    ) -> PyResult<Self> {
        let config = config_of(config_toml, source, preset)?;
        let categories = categories
            .iter()
            .map(|n| n.parse::<Category>().map_err(|e| value_error(format!("categories: {e}"))))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(Self {
            config,
            categories,
            depth: depth_encoding(depth)?,
            out: PathBuf::from(out),
            agent: None,
            semantic_categories: Vec::new(),
            pitch: 0.0,
            steps: 0,
        })
    }

    /// Starts an episode looking for `goal` (a category name); `semantic` maps the scene's
    /// semantic instance ids to category names (for the detectors that read semantics);
    /// `episode` is the episode's id, which keys the simulated detector's draws.
    #[pyo3(signature = (goal, semantic=None, episode=None))]
    fn reset(&mut self, goal: &str, semantic: Option<Vec<(u32, String)>>, episode: Option<String>) -> PyResult<()> {
        let goal: Category = goal.parse().map_err(value_error)?;
        let mut sem: Vec<(u32, Category)> =
            semantic.unwrap_or_default().into_iter().filter_map(|(id, n)| Some((id, n.parse().ok()?))).collect();
        sem.sort_unstable_by_key(|(id, _)| *id);
        sem.dedup_by_key(|(id, _)| *id);
        self.semantic_categories = sem;
        let episode = episode.unwrap_or_default();
        self.agent = Some(assemble::agent(&self.config, goal, &episode, &self.out).map_err(value_error)?);
        self.pitch = 0.0;
        self.steps = 0;
        Ok(())
    }

    /// The goal category name of a dataset `objectgoal` index.
    fn category_of_index(&self, index: i64) -> PyResult<&'static str> {
        usize::try_from(index).ok().and_then(|i| self.categories.get(i)).map(|c| c.name()).ok_or_else(|| {
            value_error(format!("objectgoal {index} is not an index into {} categories", self.categories.len()))
        })
    }

    /// One step: `rgb` (H, W, 3) uint8 (None where nothing reads colour: the built-in
    /// detectors read depth and semantics), `depth` (H, W[, 1]) float32, `gps` [forward,
    /// right], `compass` radians, optional `semantic` (H, W[, 1]) uint32 instance ids.
    /// Returns the action index (0 stop … 5 look_down).
    #[pyo3(signature = (rgb, depth, gps, compass, semantic=None))]
    fn act(
        &mut self,
        rgb: Option<PyReadonlyArrayDyn<'_, u8>>,
        depth: PyReadonlyArrayDyn<'_, f32>,
        gps: [f32; 2],
        compass: f32,
        semantic: Option<PyReadonlyArrayDyn<'_, u32>>,
    ) -> PyResult<usize> {
        if !(gps.iter().all(|v| v.is_finite()) && compass.is_finite()) {
            return Err(value_error(format!(
                "gps and compass must be finite numbers, got gps {gps:?}, compass {compass}"
            )));
        }
        let (h, w, _) = hwc(depth.shape(), "depth", &[1])?;
        if h > 4096 || w > 4096 || h < 16 || w < 16 {
            return Err(value_error(format!("depth is {h}×{w}; images from 16 to 4096 pixels a side are accepted")));
        }
        let rgb_data = match &rgb {
            Some(rgb) => {
                let (rh, rw, _) = hwc(rgb.shape(), "rgb", &[3])?;
                if (rh, rw) != (h, w) {
                    return Err(value_error(format!("depth is {h}×{w} but rgb is {rh}×{rw}")));
                }
                rgb.as_slice().map_err(|_| value_error("rgb must be C-contiguous"))?.to_vec()
            }
            None if self.config.detector.kind == topvnav_eval::DetectorKind::Http => {
                return Err(value_error("the HTTP detector reads colour: observations need 'rgb'"));
            }
            None => Vec::new(),
        };
        let (cw, ch) = if rgb.is_some() { (w as u32, h as u32) } else { (0, 0) };
        let s = self.config.sim.sensors;
        let depth = depth.as_slice().map_err(|_| value_error("depth must be C-contiguous"))?;
        let semantic = match &semantic {
            None => None,
            Some(a) => {
                let (sh, sw, _) = hwc(a.shape(), "semantic", &[1])?;
                if (sh, sw) != (h, w) {
                    return Err(value_error(format!("semantic is {sh}×{sw} but depth is {h}×{w}")));
                }
                if self.semantic_categories.is_empty()
                    && matches!(
                        self.config.detector.kind,
                        topvnav_eval::DetectorKind::GroundTruth | topvnav_eval::DetectorKind::Simulated
                    )
                {
                    return Err(value_error(
                        "semantic ids were given but no semantic_categories: the ground-truth and simulated detectors \
                         cannot tell what they are; call reset(goal, semantic_categories={id: name}) (topvnav.sim.Env's \
                         semantic_categories(), or the scene's semantic annotations)",
                    ));
                }
                let ids = a.as_slice().map_err(|_| value_error("semantic must be C-contiguous"))?;
                Some(SemanticImage {
                    width: w as u32,
                    height: h as u32,
                    ids: ids.into(),
                    categories: self.semantic_categories.clone(),
                })
            }
        };
        let reading = GpsCompass { gps, compass };
        let mut intrinsics = s.intrinsics();
        intrinsics.width = w as u32;
        intrinsics.height = h as u32;
        let obs = Observation {
            rgb: RgbImage { width: cw, height: ch, data: rgb_data },
            depth: DepthImage::from_sensor(w as u32, h as u32, depth, s.min_depth, s.max_depth, self.depth),
            semantic,
            camera: CameraPose { pose: reading.episode_pose(), height: s.camera_height, pitch: self.pitch },
            intrinsics,
        };
        let agent = self.agent.as_mut().ok_or_else(|| PyRuntimeError::new_err("call reset(goal) before act()"))?;
        let action = agent.act(&obs);
        let a = &self.config.sim.body;
        self.pitch = tilt_after(self.pitch, action, a.tilt_deg, a.max_tilt_deg);
        self.steps += 1;
        Ok(action.index())
    }

    /// The latest decision's answers, layout and markers as JSON (None before the first).
    fn last_decision_json(&self) -> Option<String> {
        let log = self.agent.as_ref()?.selector().last_log()?;
        Some(assemble::decision_json(log).to_string())
    }

    /// The latest decision's pictures: (AVPG, DMS view or None, value map or None), each
    /// (H, W, 3) uint8, and the value map's candidates as (N, 3) [x, y, P] in map metres.
    #[allow(clippy::type_complexity)]
    fn last_decision_images<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<
        Option<(
            Bound<'py, PyArray3<u8>>,
            Option<Bound<'py, PyArray3<u8>>>,
            Option<Bound<'py, PyArray3<u8>>>,
            Bound<'py, PyArray2<f64>>,
        )>,
    > {
        let Some(log) = self.agent.as_ref().and_then(|a| a.selector().last_log()) else { return Ok(None) };
        let avpg = image_array(py, log.full.0.clone())?;
        let dms = log.zoom.as_ref().map(|(_, img, _)| image_array(py, img.clone())).transpose()?;
        let value = log.value_map_picture().map(|img| image_array(py, img)).transpose()?;
        let rows: Vec<f64> = log
            .value_map
            .as_ref()
            .map(|vm| vm.values.iter().flat_map(|(_, w, p)| [w.x, w.y, *p]).collect())
            .unwrap_or_default();
        let n = rows.len() / 3;
        let values = Array2::from_shape_vec((n, 3), rows).map_err(value_error)?.into_pyarray(py);
        Ok(Some((avpg, dms, value, values)))
    }

    /// Decisions, reasoner calls, fallbacks and detector failures of this episode, as JSON.
    fn stats_json(&self) -> String {
        let Some(a) = self.agent.as_ref() else { return "{}".into() };
        let s = a.selector().stats();
        serde_json::json!({
            "decisions": a.decisions,
            "reasoner_calls": s.calls,
            "fallbacks": s.fallbacks,
            "detector_failures": a.detector_failures,
            "collisions_seen": a.collisions,
            "steps": self.steps,
            "stopped_at_goal": a.stopped_at_goal,
            "goals_forgotten": a.forgotten,
            "legibility": s.legibility,
            "seconds_model": s.seconds_model,
        })
        .to_string()
    }

    /// The resolved configuration as TOML.
    fn config_toml(&self) -> String {
        toml::to_string(&self.config).unwrap_or_default()
    }

    /// A short name of the agent (`prior`, `frontier`, `openai:MODEL`).
    fn label(&self) -> String {
        assemble::label(&self.config, None)
    }
}

fn image_array(py: Python<'_>, img: RgbImage) -> PyResult<Bound<'_, PyArray3<u8>>> {
    let (w, h) = (img.width as usize, img.height as usize);
    Ok(Array3::from_shape_vec((h, w, 3), img.data).map_err(value_error)?.into_pyarray(py))
}

/// The built-in simulator with habitat-lab's ObjectNav observations.
#[pyclass(unsendable)]
struct NativeEnv {
    config: EvalConfig,
    episodes: Vec<Episode>,
    base: PathBuf,
    houses: HouseCache,
    depth: DepthEncoding,
    next: usize,
    env: Option<Env>,
}

type ObsTuple<'py> = (Bound<'py, PyArray3<u8>>, Bound<'py, PyArray3<f32>>, Bound<'py, PyArray3<u32>>, [f32; 2], f32);

#[pymethods]
impl NativeEnv {
    /// `split`: a built-in split name or a split file; `episode_ids`: only these, in this
    /// order (None: all); `config_toml`: `[sim]` settings are used; `depth`: the encoding.
    #[new]
    #[pyo3(signature = (split, episode_ids, config_toml, source, depth))]
    fn new(
        split: &str,
        episode_ids: Option<Vec<String>>,
        config_toml: &str,
        source: &str,
        depth: &str,
    ) -> PyResult<Self> {
        let config = EvalConfig::from_toml(config_toml, source).map_err(value_error)?;
        let s = Split::named_or_file(split).map_err(value_error)?;
        let episodes = match episode_ids {
            None => s.episodes.clone(),
            Some(ids) => ids
                .iter()
                .map(|id| {
                    s.episodes
                        .iter()
                        .find(|e| &e.id == id)
                        .cloned()
                        .ok_or_else(|| value_error(format!("split {} has no episode {id}", s.name)))
                })
                .collect::<PyResult<Vec<_>>>()?,
        };
        let base = Path::new(split).parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(Self {
            config,
            episodes,
            base,
            houses: HouseCache::default(),
            depth: depth_encoding(depth)?,
            next: 0,
            env: None,
        })
    }

    /// The episodes as JSON: `[{"episode_id", "scene_id", "object_category", ...}]`.
    fn episodes_json(&self) -> String {
        let list: Vec<serde_json::Value> = self
            .episodes
            .iter()
            .map(|e| {
                serde_json::json!({
                    "episode_id": e.id,
                    "scene_id": e.scene.to_string(),
                    "object_category": e.goal.name(),
                    "start_position": [e.start.position.x, e.start.position.y],
                    "start_heading": e.start.heading,
                    "geodesic_distance": e.geodesic_distance,
                })
            })
            .collect();
        serde_json::Value::Array(list).to_string()
    }

    /// Starts the next episode (cycling, as habitat-lab's iterator does); returns its index.
    fn reset(&mut self) -> PyResult<usize> {
        if self.episodes.is_empty() {
            return Err(value_error("this environment has no episodes"));
        }
        let i = self.next % self.episodes.len();
        self.next += 1;
        let ep = self.episodes[i].clone();
        let house = self.houses.get(&ep.scene, &self.base, &self.config.sim.body).map_err(value_error)?;
        self.env = Some(Env::new(house, self.config.sim, ep).map_err(value_error)?);
        Ok(i)
    }

    /// Applies an action index.
    fn step(&mut self, action: i64) -> PyResult<()> {
        let a: Action = action_of_index(action).ok_or_else(|| value_error(format!("no action has index {action}")))?;
        self.current()?.step(a);
        Ok(())
    }

    /// Whether the episode has ended.
    fn episode_over(&self) -> PyResult<bool> {
        Ok(self.current_ref()?.end().is_some())
    }

    /// The current observation: rgb (H, W, 3), depth (H, W, 1) in the chosen encoding,
    /// semantic (H, W, 1) instance ids, gps, compass.
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<ObsTuple<'py>> {
        let env = self.current_ref()?;
        let obs = env.observation();
        let (w, h) = (obs.rgb.width as usize, obs.rgb.height as usize);
        let rgb = Array3::from_shape_vec((h, w, 3), obs.rgb.data.clone()).map_err(value_error)?.into_pyarray(py);
        let (lo, hi) = (obs.depth.min, obs.depth.max);
        let mut d = obs.depth.data.to_vec();
        self.depth.encode_clipped(&mut d, lo, hi);
        let depth = Array3::from_shape_vec((h, w, 1), d).map_err(value_error)?.into_pyarray(py);
        let ids = obs.semantic.as_ref().map(|s| s.ids.to_vec()).unwrap_or_else(|| vec![0; w * h]);
        let semantic = Array3::from_shape_vec((h, w, 1), ids).map_err(value_error)?.into_pyarray(py);
        let r = env.gps_compass();
        Ok((rgb, depth, semantic, r.gps, r.compass))
    }

    /// The scene's semantic instance ids with their category names.
    fn semantic_categories(&self) -> PyResult<Vec<(u32, &'static str)>> {
        let env = self.current_ref()?;
        Ok(env.house().world.scene.objects.iter().map(|o| (o.id, o.category.name())).collect())
    }

    /// The metrics so far as JSON (habitat-lab's names plus topvnav's record fields).
    fn metrics_json(&self) -> PyResult<String> {
        let env = self.current_ref()?;
        let ep = env.episode();
        let mut m = serde_json::to_value(env.metrics()).map_err(value_error)?;
        if let Some(o) = m.as_object_mut() {
            o.extend([
                ("episode_id".into(), ep.id.clone().into()),
                ("scene".into(), ep.scene.to_string().into()),
                ("goal_category".into(), ep.goal.name().into()),
                ("collisions".into(), env.collisions().into()),
                ("end_reason".into(), serde_json::to_value(env.end()).unwrap_or_default()),
                ("goal_seen_step".into(), env.goal_seen_at().into()),
            ]);
        }
        Ok(m.to_string())
    }

    /// Whether the episode ended in a failed stop at a false detection, the agent having
    /// claimed a goal instance (`claimed`); the rule is `Env::stopped_at_false_detection`.
    fn stopped_at_false_detection(&self, claimed: bool) -> PyResult<bool> {
        Ok(self.current_ref()?.stopped_at_false_detection(claimed))
    }
}

impl NativeEnv {
    fn current(&mut self) -> PyResult<&mut Env> {
        self.env.as_mut().ok_or_else(|| PyRuntimeError::new_err("call reset() first"))
    }

    fn current_ref(&self) -> PyResult<&Env> {
        self.env.as_ref().ok_or_else(|| PyRuntimeError::new_err("call reset() first"))
    }
}

/// The built-in simulator as a habitat-lab simulator's engine (`topvnav.habitat_backend`):
/// a house, an agent body moved by the same dynamics as `topvnav eval`, the renderer, and
/// geodesic distances to any view points. Poses cross in Habitat's frame, converted in
/// `topvnav_core::habitat` and `topvnav_sim::habitat_dataset` only.
#[pyclass(unsendable)]
struct NativeSim {
    config: SimConfig,
    depth: DepthEncoding,
    houses: HouseCache,
    house: Option<Arc<House>>,
    state: AgentState,
    collided: bool,
    last: Option<Observation<'static>>,
    view_points: Option<(Vec<GridCell>, ViewPoints)>,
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

    /// Whether a Habitat point is navigable floor for the agent's body (on our grid).
    fn is_navigable(&self, p: [f64; 3]) -> PyResult<bool> {
        Ok(self.house()?.grid.is_navigable_at(world_of(p)))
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
fn world_of(p: [f64; 3]) -> WorldPoint {
    HabitatPose { position: p, yaw: 0.0 }.to_world().position
}

/// Checks one episode record (JSON) against `episodes.jsonl`'s schema and returns it as
/// the line `topvnav eval` would write.
#[pyfunction]
fn record_line(record_json: &str) -> PyResult<String> {
    let r: EpisodeRecord =
        serde_json::from_str(record_json).map_err(|e| value_error(format!("episode record: {e}")))?;
    Ok(r.to_line())
}

/// The record line of the episode `agent` just finished in `env` (the built-in simulator),
/// built by the same `record_of` as `topvnav eval`'s.
#[pyfunction]
fn sim_record(
    env: PyRef<'_, NativeEnv>,
    agent: PyRef<'_, NativeAgent>,
    seconds_sim: f64,
    seconds_agent: f64,
    seconds: f64,
) -> PyResult<String> {
    let env = env.current_ref()?;
    let agent = agent.agent.as_ref().ok_or_else(|| PyRuntimeError::new_err("the agent has not started an episode"))?;
    let timing = topvnav_eval::Timing { sim: seconds_sim, agent: seconds_agent, total: seconds };
    Ok(topvnav_eval::record_of(env, agent, timing).to_line())
}

/// The finished episode ids of `episodes.jsonl` (a torn last line is repaired).
#[pyfunction]
fn finished_ids(path: &str) -> PyResult<Vec<String>> {
    let recs = topvnav_eval::load_finished(Path::new(path)).map_err(value_error)?;
    Ok(recs.into_iter().map(|r| r.episode_id).collect())
}

/// Writes `summary.json` for the records in `episodes.jsonl` beside it; returns its JSON.
#[pyfunction]
fn write_summary(jsonl: &str, split: &str, label: &str) -> PyResult<String> {
    let path = Path::new(jsonl);
    let recs = topvnav_eval::load_finished(path).map_err(value_error)?;
    let summary = topvnav_eval::summarise(split, label, &recs);
    let text = serde_json::to_string_pretty(&summary).map_err(value_error)?;
    let out = path.with_file_name("summary.json");
    topvnav_files::write_atomic(&out, text.as_bytes()).map_err(value_error)?;
    Ok(text)
}

/// A Habitat pose (position [x, y, z], rotation quaternion [x, y, z, w]) in topvnav's world
/// frame: (east, north, heading radians counter-clockwise from east).
#[pyfunction]
fn habitat_to_world(position: [f64; 3], rotation: [f64; 4]) -> (f64, f64, f64) {
    let p = HabitatPose { position, yaw: HabitatPose::yaw_of_quaternion(rotation) }.to_world();
    (p.position.x, p.position.y, p.heading)
}

/// The goal names of the HM3D (6) or MP3D (21) ObjectNav datasets, in their index order.
#[pyfunction]
fn dataset_categories(name: &str) -> PyResult<Vec<&'static str>> {
    match name {
        "hm3d" => Ok(topvnav_core::category::HM3D_GOALS.iter().map(|c| c.name()).collect()),
        "mp3d" => Ok(topvnav_core::category::MP3D_GOALS.iter().map(|c| c.name()).collect()),
        other => Err(value_error(format!("categories must be \"hm3d\", \"mp3d\" or a list of names, not {other:?}"))),
    }
}

/// The ablation presets as (name, description).
#[pyfunction]
fn presets() -> Vec<(&'static str, &'static str)> {
    topvnav_eval::PRESETS.iter().map(|p| (p.name, p.description)).collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<NativeAgent>()?;
    m.add_class::<NativeEnv>()?;
    m.add_class::<NativeSim>()?;
    m.add_function(wrap_pyfunction!(record_line, m)?)?;
    m.add_function(wrap_pyfunction!(sim_record, m)?)?;
    m.add_function(wrap_pyfunction!(finished_ids, m)?)?;
    m.add_function(wrap_pyfunction!(write_summary, m)?)?;
    m.add_function(wrap_pyfunction!(habitat_to_world, m)?)?;
    m.add_function(wrap_pyfunction!(dataset_categories, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    Ok(())
}
