//! One floor of a semantic top-down map, and the two files it is read from.
//!
//! **Frames.** SemExp (`envs/habitat/objectgoal_env.py`) places a Habitat position
//! `(hx, hy, hz)` in map cell `row = (hx − origin[1]/100)·20`, `col = (hz − origin[0]/100)·20`
//! (origin in centimetres, 5 cm cells): rows run along Habitat +x, columns along Habitat +z.
//! Habitat's `(x, z)` is our `(x, −z)` ([`topvnav_core::habitat`]), so rows run east and
//! columns south in our world frame. [`SemanticMap::cell_centre`] is that conversion, in one
//! place.

use crate::npz::{read_npz, NpyError};
use crate::pickle::{self, NdArray, PickleError, Value};
use std::path::Path;
use topvnav_core::habitat::HabitatPose;
use topvnav_core::{Pose, WorldPoint};

/// The object categories of SemExp's channels 1 to 15, in channel order, as SemExp names
/// them (`constants.py`, `hm3d_category` of its successors: the same fifteen).
pub const SEMEXP_CATEGORIES: [&str; 15] = [
    "chair",
    "couch",
    "potted plant",
    "bed",
    "toilet",
    "tv",
    "dining table",
    "oven",
    "sink",
    "refrigerator",
    "book",
    "clock",
    "vase",
    "cup",
    "bottle",
];

/// SemExp's cell size, metres.
pub const SEMEXP_RESOLUTION: f64 = 0.05;

/// One floor of a map.
#[derive(Debug, Clone, PartialEq)]
pub struct SemanticMap {
    /// The scan's name (`Allensville`).
    pub scene: String,
    /// The floor's key in the file (`0`).
    pub floor: String,
    /// Rows (along Habitat +x).
    pub rows: usize,
    /// Columns (along Habitat +z).
    pub cols: usize,
    /// Metres per cell.
    pub resolution: f64,
    /// Habitat x of row 0's edge and Habitat z of column 0's edge, metres.
    pub origin: (f64, f64),
    /// Height of the floor in the scan, metres (Habitat y).
    pub floor_height: f64,
    /// Floor cells, row-major.
    pub floor_cells: Vec<bool>,
    /// Each category channel: its name in the source and its cells, row-major.
    pub channels: Vec<(String, Vec<bool>)>,
}

impl SemanticMap {
    /// The centre of cell `(row, col)` in our world frame (see the module's frames).
    pub fn cell_centre(&self, row: usize, col: usize) -> WorldPoint {
        let hx = self.origin.0 + (row as f64 + 0.5) * self.resolution;
        let hz = self.origin.1 + (col as f64 + 0.5) * self.resolution;
        HabitatPose { position: [hx, self.floor_height, hz], yaw: 0.0 }.to_world().position
    }

    /// The cell holding a point of our world frame, if on the map.
    pub fn cell_of(&self, p: WorldPoint) -> Option<(usize, usize)> {
        let h = HabitatPose::from_world(Pose::new(p, 0.0), self.floor_height).position;
        let row = ((h[0] - self.origin.0) / self.resolution).floor();
        let col = ((h[2] - self.origin.1) / self.resolution).floor();
        (row >= 0.0 && col >= 0.0 && (row as usize) < self.rows && (col as usize) < self.cols)
            .then_some((row as usize, col as usize))
    }
}

/// The most cells a side of a map may have (500 m at 5 cm).
pub const MAX_SIDE: usize = 10_000;

/// The most cells a map's floor plane may have (a 200 m square at 5 cm: larger than any
/// home's scan); checked before a map's cells are read.
pub const MAX_CELLS: usize = 16_000_000;

/// The most channels a map may have (SemExp's have 16).
pub const MAX_CHANNELS: usize = 256;

/// The finest and coarsest cells read, metres (SemExp's are 5 cm).
pub const RESOLUTION_RANGE: (f64, f64) = (0.01, 1.0);

/// The largest origin or floor height read, metres.
pub const MAX_COORDINATE: f64 = 10_000.0;

/// An error of a map file: the file, the field, what is wrong.
#[derive(Debug)]
pub struct MapError {
    /// The file.
    pub file: String,
    /// Where in it (`Allensville[0].sem_map`), or empty.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl std::fmt::Display for MapError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.file.is_empty(), self.field.is_empty()) {
            (true, _) => write!(f, "{}", self.message),
            (false, true) => write!(f, "{}: {}", self.file, self.message),
            (false, false) => write!(f, "{}: {}: {}", self.file, self.field, self.message),
        }
    }
}

impl std::error::Error for MapError {}

impl From<topvnav_files::FileError> for MapError {
    /// A file error names its file itself.
    fn from(e: topvnav_files::FileError) -> Self {
        MapError { file: String::new(), field: String::new(), message: e.to_string() }
    }
}

/// The arrays of the `.npz` form, the only entries of an archive that are inflated.
const NPZ_ARRAYS: [&str; 5] = ["sem_map", "categories", "origin", "resolution", "floor_height"];

/// Checks a `sem_map`'s shape before its cells are read.
fn check_shape(shape: &[usize]) -> Result<(), String> {
    let &[c, rows, cols] = shape else {
        return Err(format!("has shape {shape:?}, not (channels, rows, columns)"));
    };
    if c == 0 || rows == 0 || cols == 0 {
        return Err(format!("has shape {shape:?}: empty"));
    }
    if c > MAX_CHANNELS || rows > MAX_SIDE || cols > MAX_SIDE || rows * cols > MAX_CELLS {
        return Err(format!(
            "has shape {shape:?}: at most {MAX_CHANNELS} channels, {MAX_SIDE} cells a side and {MAX_CELLS} cells are read"
        ));
    }
    Ok(())
}

/// Reads every floor of a map file: SemExp's `*.pbz2` (or an uncompressed `*.pkl`), or the
/// `.npz` form (one floor). The file goes through `topvnav_files` (a regular file, within
/// the semantic-map caps on disk and inflated).
pub fn read_maps(path: &Path) -> Result<Vec<SemanticMap>, MapError> {
    let file = path.display().to_string();
    let err = |field: &str, message: String| MapError { file: file.clone(), field: field.to_string(), message };
    let kind = topvnav_files::Kind::SemanticMap;
    let f = topvnav_files::open(path, kind)?.into_inner();
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
    if name.ends_with(".npz") {
        let check = |array: &str, shape: &[usize], _: &crate::pickle::Dtype| match array {
            "sem_map" => check_shape(shape),
            _ if shape.iter().product::<usize>() > 1 << 16 => Err(format!("has shape {shape:?}, far too large")),
            _ => Ok(()),
        };
        let arrays = read_npz(std::io::BufReader::new(f), path, &NPZ_ARRAYS, &check).map_err(|e| match e {
            NpyError::Array { array, what } => err(&array, what),
            NpyError::Io(io) => match topvnav_files::into_file_error(io) {
                Ok(fe) => fe.into(),
                Err(io) => err("", format!("not a readable .npz archive: {io}")),
            },
            e => err("", format!("not a readable .npz archive: {e}")),
        })?;
        let stem = name.trim_end_matches(".npz");
        return Ok(vec![from_npz(stem, arrays).map_err(|(field, m)| err(&field, m))?]);
    }
    let reader = std::io::BufReader::new(f);
    let value = if name.ends_with(".pbz2") || name.ends_with(".bz2") {
        pickle::load(topvnav_files::Inflating::new(bzip2::read::MultiBzDecoder::new(reader), path, kind))
    } else {
        pickle::load(reader)
    }
    .map_err(|e| match e {
        PickleError::Io(io) => match topvnav_files::into_file_error(io) {
            Ok(fe) => fe.into(),
            Err(io) => err("", format!("not a readable bz2 stream: {io}")),
        },
        e => err("", format!("not a pickle this reader takes: {e}")),
    })?;
    from_semexp(value).map_err(|(field, m)| err(&field, m))
}

type FieldError = (String, String);

/// A number within ±[`MAX_COORDINATE`], or why not.
fn coordinate(v: f64, what: &str) -> Result<f64, String> {
    if v.is_finite() && v.abs() <= MAX_COORDINATE * 100.0 {
        Ok(v)
    } else {
        Err(format!("{what} {v} is not a finite number of realistic size"))
    }
}

/// The floors of SemExp's `{scene: {floor: {"sem_map", "origin", "floor_height"}}}`.
pub fn from_semexp(v: Value) -> Result<Vec<SemanticMap>, FieldError> {
    let Value::Dict(scenes) = v else {
        return Err((String::new(), format!("the top level is {}, not a dict of scenes", v.kind())));
    };
    let mut out = Vec::new();
    for (k, floors) in scenes {
        let scene = k.key_text().ok_or_else(|| (String::new(), format!("a scene's key is {}, not a str", k.kind())))?;
        let Value::Dict(floors) = floors else {
            return Err((scene, format!("is {}, not a dict of floors", floors.kind())));
        };
        for (fk, info) in floors {
            let floor =
                fk.key_text().ok_or_else(|| (scene.clone(), format!("a floor's key is {}, not an int", fk.kind())))?;
            let at = |f: &str| format!("{scene}[{floor}].{f}");
            let Value::Dict(info) = info else {
                return Err((format!("{scene}[{floor}]"), format!("is {}, not a dict", info.kind())));
            };
            let get = |key: &str| info.iter().find(|(k, _)| *k == Value::Str(key.into())).map(|(_, v)| v);
            let Some(Value::Array(sem)) = get("sem_map") else {
                return Err((at("sem_map"), "missing, or not an array".into()));
            };
            let origin = match get("origin") {
                Some(Value::Array(o)) => o.to_f64().filter(|o| o.len() == 2),
                Some(Value::List(l) | Value::Tuple(l)) => {
                    l.iter().map(Value::as_f64).collect::<Option<Vec<_>>>().filter(|o| o.len() == 2)
                }
                _ => None,
            }
            .ok_or_else(|| (at("origin"), "missing, or not two numbers [x_cm, z_cm]".to_string()))?;
            for o in &origin {
                coordinate(*o, "the origin's").map_err(|e| (at("origin"), format!("{e} (centimetres)")))?;
            }
            let floor_height = match get("floor_height") {
                None => 0.0,
                Some(v) => v
                    .as_f64()
                    .filter(|h| h.is_finite() && h.abs() <= MAX_COORDINATE)
                    .ok_or_else(|| (at("floor_height"), format!("is {}, not a finite number of metres", v.kind())))?,
            };
            let names = SEMEXP_CATEGORIES.iter().map(|s| s.to_string()).collect::<Vec<_>>();
            out.push(channels_of(sem, &names, &at("sem_map"))?.into_map(
                scene.clone(),
                floor,
                SEMEXP_RESOLUTION,
                (origin[1] / 100.0, origin[0] / 100.0),
                floor_height,
            ));
        }
    }
    Ok(out)
}

/// The documented `.npz` form: `sem_map` (C, H, W), `categories` (C − 1 names), optional
/// `resolution` (m, default 0.05), `origin` ([x, z] metres) and `floor_height` (m).
fn from_npz(stem: &str, arrays: Vec<(String, NdArray)>) -> Result<SemanticMap, FieldError> {
    let get = |k: &str| arrays.iter().find(|(n, _)| n == k).map(|(_, a)| a);
    let sem = get("sem_map").ok_or_else(|| ("sem_map".to_string(), "missing".to_string()))?;
    let names = get("categories")
        .and_then(NdArray::to_strings)
        .ok_or_else(|| ("categories".to_string(), "missing, or not an array of strings".to_string()))?;
    let scalar = |k: &str, default: Option<f64>| -> Result<f64, FieldError> {
        match get(k) {
            Some(a) => a
                .to_f64()
                .filter(|v| v.len() == 1 && v[0].is_finite())
                .map(|v| v[0])
                .ok_or_else(|| (k.to_string(), "not one finite number".to_string())),
            None => default.ok_or_else(|| (k.to_string(), "missing".to_string())),
        }
    };
    let resolution = scalar("resolution", Some(SEMEXP_RESOLUTION))?;
    let (lo, hi) = RESOLUTION_RANGE;
    if !(lo..=hi).contains(&resolution) {
        return Err(("resolution".into(), format!("{resolution} m per cell ({lo} to {hi} m are read)")));
    }
    let origin = get("origin")
        .and_then(NdArray::to_f64)
        .filter(|o| o.len() == 2 && o.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORDINATE))
        .ok_or_else(|| {
            ("origin".to_string(), format!("missing, or not two numbers [x, z] in metres within ±{MAX_COORDINATE}"))
        })?;
    let floor_height = scalar("floor_height", Some(0.0))?;
    if floor_height.abs() > MAX_COORDINATE {
        return Err(("floor_height".into(), format!("{floor_height} m is beyond ±{MAX_COORDINATE} m")));
    }
    Ok(channels_of(sem, &names, "sem_map")?.into_map(
        stem.to_string(),
        "0".into(),
        resolution,
        (origin[0], origin[1]),
        floor_height,
    ))
}

struct Channels {
    rows: usize,
    cols: usize,
    floor: Vec<bool>,
    channels: Vec<(String, Vec<bool>)>,
}

impl Channels {
    fn into_map(
        self,
        scene: String,
        floor: String,
        resolution: f64,
        origin: (f64, f64),
        floor_height: f64,
    ) -> SemanticMap {
        SemanticMap {
            scene,
            floor,
            rows: self.rows,
            cols: self.cols,
            resolution,
            origin,
            floor_height,
            floor_cells: self.floor,
            channels: self.channels,
        }
    }
}

/// Splits a (C, H, W) array into the floor and the named channels (a cell is set where the
/// value is above 0).
fn channels_of(sem: &NdArray, names: &[String], field: &str) -> Result<Channels, FieldError> {
    check_shape(&sem.shape).map_err(|e| (field.to_string(), e))?;
    let (c, rows, cols) = (sem.shape[0], sem.shape[1], sem.shape[2]);
    if c - 1 > names.len() {
        return Err((field.into(), format!("has {} category channels and {} names for them", c - 1, names.len())));
    }
    let set = sem.positive().ok_or_else(|| (field.to_string(), "holds strings, not numbers".to_string()))?;
    let plane = rows * cols;
    let mask = |k: usize| set[k * plane..(k + 1) * plane].to_vec();
    Ok(Channels { rows, cols, floor: mask(0), channels: (1..c).map(|k| (names[k - 1].clone(), mask(k))).collect() })
}
