//! A split from habitat ObjectNav episode files (`*.json.gz`: habitat-lab's datasets,
//! SemExp's Gibson episodes) on scenes of ours (imported semantic maps).
//!
//! Each episode's `scene_id` names its scan (`gibson_semantic/Allensville.glb`) and
//! `floor_id` its floor (0 when absent): the scene file `DIR/Allensville_0.json` as `topvnav
//! scenes import-semantic-maps` writes it, or `DIR/Allensville.json`. `start_position` is
//! Habitat's `[x, y, z]`; `start_rotation` a quaternion about the vertical axis, stored as
//! `[x, y, z, w]` by habitat-lab's datasets and as `[w, x, y, z]` by some of SemExp's files:
//! a rotation about +y has its x and z parts 0, so the order shows in the numbers (both
//! patterns at once would be the zero quaternion), and a rotation that fits neither is
//! refused. Geodesic distances are the simulator's, not the file's.

use crate::episode::{Episode, SceneRef, Split};
use crate::goal::{GoalRegion, SuccessRule};
use crate::navgrid::NavGrid;
use crate::scene::Scene;
use crate::world::World;
use crate::BodyConfig;
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};
use topvnav_core::habitat::HabitatPose;
use topvnav_core::{Category, Pose};

/// How a file stores its quaternions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QuaternionOrder {
    /// `[x, y, z, w]` (habitat-lab, numpy-quaternion's `as_float_array` reversed).
    Xyzw,
    /// `[w, x, y, z]`.
    Wxyz,
}

/// The heading of ours of a Habitat rotation about the vertical axis in `order`, or why not.
pub fn heading_of(q: [f64; 4], order: QuaternionOrder) -> Result<f64, String> {
    let [x, y, z, w] = match order {
        QuaternionOrder::Xyzw => q,
        QuaternionOrder::Wxyz => [q[1], q[2], q[3], q[0]],
    };
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    if !(norm > 0.5 && norm < 1.5) {
        return Err(format!("start_rotation {q:?} is not a unit quaternion"));
    }
    if x.abs() > 1e-4 * norm || z.abs() > 1e-4 * norm {
        return Err(format!("start_rotation {q:?} ({order:?}) is not a rotation about the vertical axis"));
    }
    Ok(HabitatPose { position: [0.0; 3], yaw: HabitatPose::yaw_of_quaternion([0.0, y / norm, 0.0, w / norm]) }
        .to_world()
        .heading)
}

/// The order a set of quaternions is stored in: the one under which every one of them is a
/// rotation about the vertical axis; None when neither is.
pub fn detect_order(qs: &[[f64; 4]]) -> Option<QuaternionOrder> {
    let fits = |o| qs.iter().all(|q| heading_of(*q, o).is_ok());
    [QuaternionOrder::Xyzw, QuaternionOrder::Wxyz].into_iter().find(|&o| fits(o))
}

/// One episode as the file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct HabitatEpisode {
    /// `episode_id`.
    pub id: String,
    /// The scan's name from `scene_id` (`Allensville`).
    pub scan: String,
    /// `floor_id`, as text (`0` when absent).
    pub floor: String,
    /// `start_position`, Habitat `[x, y, z]`.
    pub position: [f64; 3],
    /// `start_rotation` as stored.
    pub rotation: [f64; 4],
    /// `object_category`.
    pub category: String,
}

/// The scan's name of a `scene_id`: its file name without `.glb`/`.basis.glb`/`.navmesh`.
pub fn scan_of(scene_id: &str) -> String {
    let name = scene_id.rsplit(['/', '\\']).next().unwrap_or(scene_id);
    let name = name.split('.').next().unwrap_or(name);
    name.to_string()
}

/// An episode of a file, or its id and why it cannot be read.
pub type Parsed = Result<HabitatEpisode, (String, String)>;

/// The episodes of one file's JSON (`{"episodes": [...]}`), each with its problem.
pub fn parse_episodes(text: &str) -> Result<Vec<Parsed>, String> {
    let v: Value = serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let eps = v.get("episodes").and_then(Value::as_array).ok_or("no \"episodes\" array")?;
    Ok(eps
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let id = e.get("episode_id").map_or(i.to_string(), |v| v.as_str().map_or(v.to_string(), str::to_string));
            let nums = |k: &str, n: usize| -> Result<Vec<f64>, (String, String)> {
                e.get(k)
                    .and_then(Value::as_array)
                    .filter(|a| a.len() == n)
                    .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
                    .ok_or_else(|| (id.clone(), format!("{k} is not {n} numbers")))
            };
            let p = nums("start_position", 3)?;
            let q = nums("start_rotation", 4)?;
            let scene =
                e.get("scene_id").and_then(Value::as_str).ok_or_else(|| (id.clone(), "no scene_id".to_string()))?;
            let category = e
                .get("object_category")
                .and_then(Value::as_str)
                .ok_or_else(|| (id.clone(), "no object_category".to_string()))?;
            let floor = e.get("floor_id").map_or("0".to_string(), |f| f.as_str().map_or(f.to_string(), str::to_string));
            Ok(HabitatEpisode {
                id: id.clone(),
                scan: scan_of(scene),
                floor,
                position: [p[0], p[1], p[2]],
                rotation: [q[0], q[1], q[2], q[3]],
                category: category.to_string(),
            })
        })
        .collect())
}

/// Reads a `*.json.gz` (or plain `*.json`) episode file, capped at 1 GiB uncompressed.
pub fn read_episode_file(path: &Path) -> Result<String, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut text = String::new();
    if bytes.starts_with(&[0x1f, 0x8b]) {
        flate2::read::GzDecoder::new(&bytes[..])
            .take(1 << 30)
            .read_to_string(&mut text)
            .map_err(|e| format!("not a readable gzip of UTF-8 JSON: {e}"))?;
    } else {
        text = String::from_utf8(bytes).map_err(|_| "not UTF-8".to_string())?;
    }
    Ok(text)
}

/// The episode files under `path`: itself, or every `*.json.gz` below it, in name order.
pub fn episode_files(path: &Path) -> Vec<PathBuf> {
    if path.is_file() {
        return vec![path.to_path_buf()];
    }
    let mut out = Vec::new();
    let mut stack = vec![path.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.to_string_lossy().ends_with(".json.gz") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// A split of habitat episodes on the scenes of `scenes`, named `name`, scene paths relative
/// to `base`; with each episode left out and why. `order` forces the quaternion order (else
/// each file's is detected).
pub fn split_from_habitat(
    files: &[PathBuf],
    scenes: &Path,
    base: &Path,
    name: &str,
    order: Option<QuaternionOrder>,
) -> (Split, Vec<(String, String)>) {
    let body = BodyConfig::default();
    let rule = SuccessRule::default();
    let mut skipped = Vec::new();
    let mut episodes = Vec::new();
    // Scenes are loaded once each, with their grids and goal regions.
    type Loaded = Option<(PathBuf, World, NavGrid, BTreeMap<Category, GoalRegion>)>;
    let mut loaded: BTreeMap<(String, String), Loaded> = BTreeMap::new();
    for file in files {
        let label = file.display().to_string();
        let parsed = match read_episode_file(file).and_then(|t| parse_episodes(&t)) {
            Ok(p) => p,
            Err(e) => {
                skipped.push((label, e));
                continue;
            }
        };
        let good: Vec<&HabitatEpisode> = parsed.iter().filter_map(|e| e.as_ref().ok()).collect();
        let file_order = order.or_else(|| detect_order(&good.iter().map(|e| e.rotation).collect::<Vec<_>>()));
        for e in parsed {
            let e = match e {
                Ok(e) => e,
                Err((id, why)) => {
                    skipped.push((format!("{label} #{id}"), why));
                    continue;
                }
            };
            let at = format!("{label} #{}", e.id);
            let Some(o) = file_order else {
                skipped.push((at, "the file's start rotations are about the vertical axis in neither [x, y, z, w] nor [w, x, y, z] order".into()));
                continue;
            };
            let heading = match heading_of(e.rotation, o) {
                Ok(h) => h,
                Err(why) => {
                    skipped.push((at, why));
                    continue;
                }
            };
            let Some(goal) = Category::from_dataset_name(&e.category) else {
                skipped.push((at, format!("object_category {:?} has no name of ours", e.category)));
                continue;
            };
            let key = (e.scan.clone(), e.floor.clone());
            let entry = loaded.entry(key).or_insert_with(|| {
                let candidates =
                    [scenes.join(format!("{}_{}.json", e.scan, e.floor)), scenes.join(format!("{}.json", e.scan))];
                let path = candidates.into_iter().find(|p| p.is_file())?;
                let scene = Scene::load(&path).ok()?;
                let world = World::new(scene);
                let grid = NavGrid::build(&world, body.radius, body.height, 0.05);
                Some((path, world, grid, BTreeMap::new()))
            });
            let Some((path, world, grid, regions)) = entry else {
                skipped.push((
                    at,
                    format!("no readable scene {}_{}.json or {}.json in {}", e.scan, e.floor, e.scan, scenes.display()),
                ));
                continue;
            };
            let start = HabitatPose { position: e.position, yaw: 0.0 }.to_world().position;
            // A start within 0.1 m of where the body fits moves there (the maps' floors are
            // 5 cm cells; the body keeps 0.18 m from walls).
            let Some(cell) = grid.nearest_navigable(start, 0.1) else {
                skipped.push((
                    at,
                    format!(
                        "the start ({:.2}, {:.2}) is not navigable (no place the body fits within 0.1 m)",
                        start.x, start.y
                    ),
                ));
                continue;
            };
            let start = if grid.is_navigable_at(start) { start } else { grid.center(cell) };
            let region = regions.entry(goal).or_insert_with(|| {
                GoalRegion::new(world, grid, goal, &rule, crate::SensorConfig::default().camera_height)
            });
            let d = region.view_points.distance(grid, start);
            if region.cells().is_empty() || !d.is_finite() {
                skipped.push((at, format!("no {goal} is reachable from the start")));
                continue;
            }
            let scene_path = std::fs::canonicalize(&*path).unwrap_or(path.clone());
            let scene_path = scene_path.strip_prefix(base).map(Path::to_path_buf).unwrap_or(scene_path);
            episodes.push(Episode {
                id: format!("{name}/{}_{}-{}", e.scan, e.floor, e.id),
                scene: SceneRef::File(scene_path),
                start: Pose::new(start, heading),
                goal,
                geodesic_distance: (d * 1000.0).round() / 1000.0,
            });
        }
    }
    (Split { name: name.to_string(), episodes }, skipped)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_quaternion_orders_give_the_same_heading_and_a_tilt_is_refused() {
        // A yaw of 20° about +y: [x, y, z, w] = [0, sin 10°, 0, cos 10°].
        let (s, c) = (10f64.to_radians().sin(), 10f64.to_radians().cos());
        let xyzw = [0.0, s, 0.0, c];
        let wxyz = [c, 0.0, s, 0.0];
        let a = heading_of(xyzw, QuaternionOrder::Xyzw).unwrap();
        let b = heading_of(wxyz, QuaternionOrder::Wxyz).unwrap();
        assert!((a - b).abs() < 1e-12);
        // Habitat's yaw 20° faces our heading 110°.
        assert!((a - 110f64.to_radians()).abs() < 1e-9, "{}", a.to_degrees());
        assert_eq!(detect_order(&[xyzw]), Some(QuaternionOrder::Xyzw));
        assert_eq!(detect_order(&[wxyz]), Some(QuaternionOrder::Wxyz));
        // Identity in each order.
        assert_eq!(detect_order(&[[0.0, 0.0, 0.0, 1.0]]), Some(QuaternionOrder::Xyzw));
        assert_eq!(detect_order(&[[1.0, 0.0, 0.0, 0.0]]), Some(QuaternionOrder::Wxyz));
        // A rotation about x fits neither.
        let tilt = [(0.2f64).sin(), 0.0, 0.0, (0.2f64).cos()];
        assert!(heading_of(tilt, QuaternionOrder::Xyzw).unwrap_err().contains("vertical"));
        assert_eq!(detect_order(&[tilt]), None);
        assert_eq!(scan_of("gibson_semantic//Allensville.glb"), "Allensville");
        assert_eq!(scan_of("hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"), "TEEsavR23oF");
    }
}
