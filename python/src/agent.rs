//! `NativeAgent`: the TopV-Nav agent (or the frontier baseline) behind habitat-lab's `Agent`
//! interface, as `topvnav.Agent` wraps it.

use crate::frame::Frame;
use crate::{config_of, depth_encoding, image_array, value_error};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArrayDyn};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use std::path::PathBuf;
use topvnav_core::acting::agent::Agent;
use topvnav_core::habitat::{tilt_after, DepthEncoding};
use topvnav_core::Category;
use topvnav_eval::{assemble, EvalConfig};

/// The TopV-Nav agent (or the frontier baseline) behind habitat-lab's Agent interface.
#[pyclass(unsendable)]
pub struct NativeAgent {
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
        let frame = Frame { rgb, depth, gps, compass, semantic };
        let c = &self.config;
        let obs =
            frame.observation(&c.sim.sensors, self.depth, self.pitch, &self.semantic_categories, c.detector.kind)?;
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

    /// The top-view map's cells so far as (explored, free, obstacle) counts (None before the
    /// first step): what a frame's depth marked, for tests and diagnostics.
    fn map_cells(&self) -> Option<(usize, usize, usize)> {
        use topvnav_core::perception::map::cell_flags;
        let raw = self.agent.as_ref()?.map()?.raw();
        let count = |flag: u8| raw.iter().filter(|f| **f & flag != 0).count();
        Some((count(cell_flags::EXPLORED), count(cell_flags::FREE), count(cell_flags::OBSTACLE)))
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
