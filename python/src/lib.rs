//! `topvnav._native`: the Rust side of the Python package, one class a module: the agent
//! ([`agent`], `topvnav.Agent`), the built-in simulator with habitat-lab's observations
//! ([`env`], `topvnav.sim.Env`), the built-in simulator as habitat-lab's simulator
//! ([`sim`], `TopvnavSim-v0`), and the evaluation loop that every runner shares
//! ([`evaluation`], `python -m topvnav.habitat`), and the `topvnav` command line itself
//! ([`cli`], the `topvnav` console script). The Python modules wrap them with
//! habitat-lab's dictionaries; everything of the method stays in Rust.
//!
//! Images come in as numpy arrays borrowed for the call ([`frame`]); images going out hand
//! their Rust buffer to numpy (no second copy). Structured results (metrics, decisions,
//! statistics, summaries) cross as JSON text.

mod agent;
mod env;
mod evaluation;
mod frame;
mod pathfinder;
mod sim;

use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use topvnav_core::category::Category;
use topvnav_core::habitat::{DepthEncoding, HabitatPose};
use topvnav_core::RgbImage;
use topvnav_eval::EvalConfig;

pub(crate) fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

pub(crate) fn depth_encoding(name: &str) -> PyResult<DepthEncoding> {
    match name {
        "metres" | "meters" => Ok(DepthEncoding::Metres),
        "normalized" | "normalised" => Ok(DepthEncoding::Normalized),
        other => Err(value_error(format!("depth must be \"metres\" or \"normalized\", not {other:?}"))),
    }
}

/// Parses TOML text into a configuration with a preset on top; `source` names it in errors.
pub(crate) fn config_of(toml_text: &str, source: &str, preset: Option<&str>) -> PyResult<EvalConfig> {
    let mut cfg = EvalConfig::from_toml(toml_text, source).map_err(value_error)?;
    if let Some(p) = preset {
        cfg.apply_preset(p).map_err(value_error)?;
    }
    cfg.validate().map_err(value_error)?;
    Ok(cfg)
}

/// The shape of an array as (height, width, channels), accepting (H, W) for one channel.
pub(crate) fn hwc(shape: &[usize], what: &str, channels: &[usize]) -> PyResult<(usize, usize, usize)> {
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

/// An image as a (H, W, 3) uint8 array that takes over its buffer.
pub(crate) fn image_array(py: Python<'_>, img: RgbImage) -> PyResult<Bound<'_, PyArray3<u8>>> {
    let (w, h) = (img.width as usize, img.height as usize);
    Ok(Array3::from_shape_vec((h, w, 3), img.data).map_err(value_error)?.into_pyarray(py))
}

/// The `topvnav` command line, for the `topvnav` console script: runs `args` (the program's
/// name first) as the `topvnav` binary does, the interpreter's lock released, and returns
/// the exit status (an error printed as the binary prints it; `--help`, `--version` and a
/// usage error print and end the process, as the binary does).
#[pyfunction]
fn cli(py: Python<'_>, args: Vec<String>) -> i32 {
    topvnav_cli::quiet_on_closed_stdout();
    py.detach(|| match topvnav_cli::run(args) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("Error: {e:?}");
            1
        }
    })
}

/// A Habitat pose (position [x, y, z], rotation quaternion [x, y, z, w]) in topvnav's world
/// frame: (east, north, heading radians counter-clockwise from east).
#[pyfunction]
fn habitat_to_world(position: [f64; 3], rotation: [f64; 4]) -> (f64, f64, f64) {
    let p = HabitatPose { position, yaw: HabitatPose::yaw_of_quaternion(rotation) }.to_world();
    (p.position.x, p.position.y, p.heading)
}

/// The goal names of the HM3D (6) or MP3D (21) ObjectNav datasets, in their index order, or
/// (`"all"`) every category topvnav knows.
#[pyfunction]
fn dataset_categories(name: &str) -> PyResult<Vec<&'static str>> {
    match name {
        "all" => Ok(Category::ALL.iter().map(|c| c.name()).collect()),
        "hm3d" => Ok(topvnav_core::category::HM3D_GOALS.iter().map(|c| c.name()).collect()),
        "mp3d" => Ok(topvnav_core::category::MP3D_GOALS.iter().map(|c| c.name()).collect()),
        other => Err(value_error(format!(
            "categories must be \"hm3d\", \"mp3d\", \"all\" or a list of names, not {other:?}"
        ))),
    }
}

/// The ablation presets as (name, description).
#[pyfunction]
fn presets() -> Vec<(&'static str, &'static str)> {
    topvnav_eval::PRESETS.iter().map(|p| (p.name, p.description)).collect()
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<agent::NativeAgent>()?;
    m.add_class::<env::NativeEnv>()?;
    m.add_class::<sim::NativeSim>()?;
    m.add_class::<evaluation::Evaluation>()?;
    m.add_class::<pathfinder::NativePathFinder>()?;
    m.add_function(wrap_pyfunction!(evaluation::run_builtin, m)?)?;
    m.add_function(wrap_pyfunction!(scene_name, m)?)?;
    m.add_function(wrap_pyfunction!(cli, m)?)?;
    m.add_function(wrap_pyfunction!(habitat_to_world, m)?)?;
    m.add_function(wrap_pyfunction!(dataset_categories, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    Ok(())
}

/// How records name the scene of a habitat scene id: the built-in simulator's own scenes
/// (`…/topvnav/seed-N`, scene files) as `topvnav eval` names them (`seed:N`), any other
/// (HM3D's, MP3D's) as it is.
#[pyfunction]
fn scene_name(scene_id: &str) -> String {
    topvnav_sim::habitat_dataset::scene_of_id(scene_id).map_or_else(|| scene_id.to_string(), |s| s.to_string())
}
