//! Habitat ObjectNav datasets of our splits: what `topvnav episodes --habitat-dataset DIR`
//! writes, so habitat-lab's own `ObjectNavDatasetV1` loads our episodes and its measures
//! score them on the `TopvnavSim-v0` backend (Python package, `topvnav.habitat_backend`).
//!
//! The layout is habitat-lab's (`ObjectNav-v1`, as HM3D's v1 dataset ships it):
//!
//! ```text
//! DIR/{split}/{split}.json.gz            category maps, no episodes
//! DIR/{split}/content/{scene}.json.gz    one house: episodes and goals_by_category
//! ```
//!
//! Every frame conversion goes through [`topvnav_core::habitat::HabitatPose`]: a point of
//! ours `(x, y)` on the floor is Habitat's `[x, 0, −y]`, a heading θ is a yaw θ − 90° about
//! +y, written as the quaternion `[0, sin(yaw/2), 0, cos(yaw/2)]` (`[x, y, z, w]`).
//!
//! A goal is one object instance; its view points are the cells of the episode's goal
//! region ([`GoalRegion`]) that view it, at their centres, so habitat-lab's
//! `distance_to_goal` over them is the geodesic distance to the region that our own
//! metrics measure. A procedurally generated house is named `topvnav/seed-N` (the backend
//! regenerates it from N); a scene file by its absolute path. Each episode's `info` keeps
//! our episode id (habitat-lab renumbers episodes per file) and the start heading exactly
//! as our split has it (the quaternion round trip may lose its last bit).

use crate::env::{House, SimConfig};
use crate::episode::{SceneRef, Split};
use crate::goal::GoalRegion;
use crate::scene::Object;
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use topvnav_core::category::{HM3D_GOALS, MP3D_GOALS};
use topvnav_core::habitat::HabitatPose;
use topvnav_core::{Category, Pose, WorldPoint};

/// The prefix of a procedurally generated house's scene id.
pub const SEED_SCENE_PREFIX: &str = "seed-";

/// Why a dataset could not be written.
#[derive(Debug, thiserror::Error)]
pub enum HabitatDatasetError {
    /// A scene of the split could not be loaded.
    #[error("episode {episode}: scene {scene}: {message}")]
    Scene {
        /// The first episode on the scene.
        episode: String,
        /// The scene reference.
        scene: String,
        /// What went wrong.
        message: String,
    },
    /// An episode's goal has no goal region (no view points) in its house.
    #[error("episode {episode}: no navigable place views any {goal}")]
    NoViewPoints {
        /// The episode.
        episode: String,
        /// Its goal.
        goal: Category,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A file could not be written whole (the error names it).
    #[error(transparent)]
    File(#[from] topvnav_files::FileError),
}

/// What [`write_habitat_dataset`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct HabitatDatasetSummary {
    /// `DIR/{split}/{split}.json.gz`, habitat-lab's `data_path` with `{split}` filled in.
    pub split_file: PathBuf,
    /// Scenes (content files) written.
    pub scenes: usize,
    /// Episodes written.
    pub episodes: usize,
    /// Goal objects written, over all scenes and categories.
    pub goals: usize,
    /// View points written, over all goals.
    pub view_points: usize,
}

/// The Habitat scene id of a scene of ours: `topvnav/seed-N` for a generated house, the
/// absolute path of a scene file otherwise (`base` is the split file's folder).
pub fn scene_id(scene: &SceneRef, base: &Path) -> String {
    match scene {
        SceneRef::Seed(s) => format!("topvnav/{SEED_SCENE_PREFIX}{s}"),
        SceneRef::File(p) => {
            let p = if p.is_absolute() { p.clone() } else { base.join(p) };
            std::fs::canonicalize(&p).unwrap_or(p).display().to_string()
        }
    }
}

/// The scene of ours a Habitat scene id names: a file when one exists at that path, else
/// a generated house when the file name is `seed-N` (whatever folder habitat-lab's
/// `scenes_dir` put in front of it); `None` when it names neither.
pub fn scene_of_id(id: &str) -> Option<SceneRef> {
    let path = Path::new(id);
    if path.is_file() {
        return Some(SceneRef::File(path.to_path_buf()));
    }
    let name = path.file_name()?.to_str()?;
    let digits = name.strip_prefix(SEED_SCENE_PREFIX)?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok().map(SceneRef::Seed)
}

/// A floor point of ours as Habitat's `[x, y, z]` (y up, the floor at 0).
pub fn habitat_position(p: WorldPoint) -> [f64; 3] {
    HabitatPose::from_world(Pose::new(p, 0.0), 0.0).position
}

/// A heading of ours as Habitat's rotation quaternion `[x, y, z, w]`.
pub fn habitat_rotation(heading: f64) -> [f64; 4] {
    HabitatPose::from_world(Pose::new(WorldPoint::new(0.0, 0.0), heading), 0.0).rotation()
}

/// The goal vocabulary of a dataset holding `goals`, in task-category-id order: HM3D's six
/// when they cover every goal, else MP3D's 21, then any others by name.
pub fn dataset_vocabulary(goals: &[Category]) -> Vec<Category> {
    let mut v = if goals.iter().all(|g| HM3D_GOALS.contains(g)) { HM3D_GOALS.to_vec() } else { MP3D_GOALS.to_vec() };
    let mut extra: Vec<Category> = goals.iter().copied().filter(|g| !v.contains(g)).collect();
    extra.sort_by_key(|c| c.name());
    extra.dedup();
    v.extend(extra);
    v
}

fn category_maps(vocabulary: &[Category]) -> (Value, Value) {
    let ids: Map<String, Value> =
        vocabulary.iter().enumerate().map(|(i, c)| (c.name().to_string(), Value::from(i))).collect();
    (Value::Object(ids.clone()), Value::Object(ids))
}

fn write_gz(path: &Path, value: &Value) -> Result<(), HabitatDatasetError> {
    let io = |source| HabitatDatasetError::Io { path: path.to_path_buf(), source };
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    // Compressed in memory, then written whole (never half a file, never through a link).
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(value.to_string().as_bytes()).map_err(io)?;
    let bytes = gz.finish().map_err(io)?;
    Ok(topvnav_files::write_atomic(path, &bytes)?)
}

/// The bounding box of an object in our frame: lowest and highest (x, y, z), metres.
pub fn object_bounds(object: &Object) -> ([f64; 3], [f64; 3]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for b in &object.boxes {
        let bb = b.footprint().aabb();
        let (z0, z1) = b.z_range();
        for (i, (l, h)) in [(bb.min.x, bb.max.x), (bb.min.y, bb.max.y), (z0, z1)].into_iter().enumerate() {
            lo[i] = lo[i].min(l);
            hi[i] = hi[i].max(h);
        }
    }
    (lo, hi)
}

/// The goals of `region` in `house`: one per instance, with the view points that view it.
fn goals_of(house: &House, region: &GoalRegion) -> Vec<Value> {
    let grid = &house.grid;
    region
        .objects
        .iter()
        .enumerate()
        .map(|(k, &oi)| {
            let object = &house.world.scene.objects[oi];
            let (lo, hi) = object_bounds(object);
            let centre = WorldPoint::new((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0);
            let [x, _, z] = habitat_position(centre);
            let views: Vec<Value> = region
                .cells()
                .iter()
                .zip(&region.cell_objects)
                .filter(|(_, owner)| **owner == k)
                .map(|(c, _)| {
                    json!({
                        "agent_state": {"position": habitat_position(grid.center(*c)), "rotation": [0.0, 0.0, 0.0, 1.0]},
                        "iou": Value::Null,
                    })
                })
                .collect();
            json!({
                "position": [x, (lo[2] + hi[2]) / 2.0, z],
                "radius": Value::Null,
                "object_id": object.id,
                "object_name": format!("{}_{}", object.category.name(), object.id),
                "object_category": object.category.name(),
                "room_id": Value::Null,
                "room_name": Value::Null,
                "view_points": views,
            })
        })
        .collect()
}

/// Writes `split` (scenes relative to `base`) as a habitat-lab ObjectNav dataset under
/// `dir`, with the view points of `cfg`'s success rule and agent; houses are built in
/// parallel. Episodes keep the split's order within each house.
pub fn write_habitat_dataset(
    split: &Split,
    base: &Path,
    cfg: &SimConfig,
    dir: &Path,
) -> Result<HabitatDatasetSummary, HabitatDatasetError> {
    use rayon::prelude::*;
    let goals: Vec<Category> = split.episodes.iter().map(|e| e.goal).collect();
    let vocabulary = dataset_vocabulary(&goals);
    let (task_ids, annotation_ids) = category_maps(&vocabulary);
    let mut by_scene: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    for (i, e) in split.episodes.iter().enumerate() {
        by_scene.entry(scene_id(&e.scene, base)).or_default().push(i);
    }
    let root = dir.join(&split.name);
    let counts = by_scene
        .par_iter()
        .map(|(id, members)| -> Result<(usize, usize), HabitatDatasetError> {
            let first = &split.episodes[members[0]];
            let scene = first.scene.load(base).map_err(|e| HabitatDatasetError::Scene {
                episode: first.id.clone(),
                scene: first.scene.to_string(),
                message: e.to_string(),
            })?;
            let house = Arc::new(House::new(scene, &cfg.body));
            let stem = Path::new(id).file_name().map_or_else(|| id.clone(), |n| n.to_string_lossy().into_owned());
            let mut goals_by_category = Map::new();
            let (mut n_goals, mut n_views) = (0, 0);
            let mut episodes = Vec::new();
            for &i in members {
                let e = &split.episodes[i];
                let key = format!("{stem}_{}", e.goal.name());
                if !goals_by_category.contains_key(&key) {
                    let region =
                        GoalRegion::new(&house.world, &house.grid, e.goal, &cfg.success, cfg.sensors.camera_height);
                    if region.cells().is_empty() {
                        return Err(HabitatDatasetError::NoViewPoints { episode: e.id.clone(), goal: e.goal });
                    }
                    let goals = goals_of(&house, &region);
                    n_goals += goals.len();
                    n_views += region.cells().len();
                    goals_by_category.insert(key, Value::Array(goals));
                }
                episodes.push(json!({
                    "episode_id": e.id,
                    "scene_id": id,
                    "start_position": habitat_position(e.start.position),
                    "start_rotation": habitat_rotation(e.start.heading),
                    "info": {"geodesic_distance": e.geodesic_distance, "episode_id": e.id, "start_heading": e.start.heading},
                    "goals": [],
                    "object_category": e.goal.name(),
                    "start_room": Value::Null,
                    "shortest_paths": Value::Null,
                }));
            }
            let content = json!({
                "episodes": episodes,
                "goals_by_category": goals_by_category,
                "category_to_task_category_id": task_ids,
                "category_to_scene_annotation_category_id": annotation_ids,
            });
            write_gz(&root.join("content").join(format!("{stem}.json.gz")), &content)?;
            Ok((n_goals, n_views))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let split_file = root.join(format!("{}.json.gz", split.name));
    let top = json!({
        "episodes": [],
        "category_to_task_category_id": task_ids,
        "category_to_scene_annotation_category_id": annotation_ids,
    });
    write_gz(&split_file, &top)?;
    Ok(HabitatDatasetSummary {
        split_file,
        scenes: by_scene.len(),
        episodes: split.episodes.len(),
        goals: counts.iter().map(|c| c.0).sum(),
        view_points: counts.iter().map(|c| c.1).sum(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_ids_name_the_scene_back() {
        assert_eq!(scene_id(&SceneRef::Seed(42), Path::new("")), "topvnav/seed-42");
        assert_eq!(scene_of_id("data/scene_datasets/topvnav/seed-42"), Some(SceneRef::Seed(42)));
        assert_eq!(scene_of_id("seed-7"), Some(SceneRef::Seed(7)));
        assert_eq!(scene_of_id("data/scene_datasets/hm3d/val/00800-TEEsavR23oF.basis.glb"), None);
        assert_eq!(scene_of_id("seed-"), None);
        assert_eq!(scene_of_id("seed-12x"), None);
    }

    #[test]
    fn poses_are_habitats_frame() {
        // Our (2, 3) is Habitat's x = 2, z = −3.
        assert_eq!(habitat_position(WorldPoint::new(2.0, 3.0)), [2.0, 0.0, -3.0]);
        // Facing our +y (north, heading 90°) is Habitat's yaw 0: facing −z, the identity.
        let q = habitat_rotation(std::f64::consts::FRAC_PI_2);
        assert!(q[1].abs() < 1e-12 && (q[3] - 1.0).abs() < 1e-12);
        // Facing our +x (east, heading 0) is yaw −90°: [0, −sin 45°, 0, cos 45°].
        let q = habitat_rotation(0.0);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!((q[1] + h).abs() < 1e-12 && (q[3] - h).abs() < 1e-12, "{q:?}");
        // And back through the one place that reads Habitat rotations.
        assert!((HabitatPose::yaw_of_quaternion(q) + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn the_vocabulary_is_hm3d_when_it_covers_the_goals() {
        assert_eq!(dataset_vocabulary(&[Category::Chair, Category::Bed]), HM3D_GOALS.to_vec());
        let v = dataset_vocabulary(&[Category::Chair, Category::Sink]);
        assert_eq!(&v[..21], &MP3D_GOALS[..]);
    }
}
