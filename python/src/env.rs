//! `NativeEnv`: the built-in simulator with habitat-lab's ObjectNav observations, as
//! `topvnav.sim.Env` wraps it.

use crate::depth_encoding;
use crate::value_error;
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray3};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::path::{Path, PathBuf};
use topvnav_core::habitat::{action_of_index, DepthEncoding};
use topvnav_core::Action;
use topvnav_eval::EvalConfig;
use topvnav_sim::{Env, Episode, HouseCache, Split};

/// The built-in simulator with habitat-lab's ObjectNav observations.
#[pyclass(unsendable)]
pub struct NativeEnv {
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
