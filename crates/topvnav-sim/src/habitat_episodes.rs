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

use crate::env::{House, SimConfig};
use crate::episode::{Episode, SceneRef, Split};
use crate::scene::Scene;
use serde_json::Value;
use std::collections::BTreeMap;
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

/// The most episodes one file may hold (habitat-lab's HM3D train files hold under 100,000
/// a scan).
pub const MAX_EPISODES_PER_FILE: usize = 1_000_000;

/// The episodes of one file's JSON (`{"episodes": [...]}`), each with its problem: the
/// text, or a file read as [`read_episode_file`] reads it.
pub fn parse_episodes(text: &str) -> Result<Vec<Parsed>, String> {
    episodes_of(&mut serde_json::Deserializer::from_str(text)).map_err(|e| e.to_string())
}

/// Reads `{"episodes": [...], …}` from `de`: the other top-level fields (a content file's
/// `goals_by_category`, often most of it) are skipped unread, at most
/// [`MAX_EPISODES_PER_FILE`] episodes are kept, and nothing may follow the document.
fn episodes_of<'de, R: serde_json::de::Read<'de>>(
    de: &mut serde_json::Deserializer<R>,
) -> Result<Vec<Parsed>, serde_json::Error> {
    use serde::de::{DeserializeSeed, Error as _, IgnoredAny, MapAccess, SeqAccess, Visitor};
    struct Top;
    struct Episodes;
    impl<'de> Visitor<'de> for Episodes {
        type Value = Vec<Value>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an array of episodes")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<Value>, A::Error> {
            let mut out = Vec::new();
            while let Some(v) = seq.next_element::<Value>()? {
                if out.len() == MAX_EPISODES_PER_FILE {
                    return Err(A::Error::custom(format!("more than {MAX_EPISODES_PER_FILE} episodes in one file")));
                }
                out.push(v);
            }
            Ok(out)
        }
    }
    impl<'de> DeserializeSeed<'de> for Episodes {
        type Value = Vec<Value>;
        fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Vec<Value>, D::Error> {
            d.deserialize_seq(self)
        }
    }
    impl<'de> Visitor<'de> for Top {
        type Value = Option<Vec<Value>>;
        fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("an object with an \"episodes\" array")
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
            let mut episodes = None;
            while let Some(k) = map.next_key::<String>()? {
                if k == "episodes" {
                    if episodes.is_some() {
                        return Err(A::Error::custom("\"episodes\" given twice"));
                    }
                    episodes = Some(map.next_value_seed(Episodes)?);
                } else {
                    map.next_value::<IgnoredAny>()?;
                }
            }
            Ok(episodes)
        }
    }
    let eps = serde::Deserializer::deserialize_map(&mut *de, Top)?;
    de.end()?;
    let eps = eps.ok_or_else(|| serde_json::Error::custom("no \"episodes\" array"))?;
    Ok(eps.iter().enumerate().map(|(i, e)| episode_of(i, e)).collect())
}

/// One episode of a file's `episodes` array (at index `i`).
fn episode_of(i: usize, e: &Value) -> Parsed {
    let id = match e.get("episode_id") {
        None => i.to_string(),
        Some(Value::String(s)) => s.clone(),
        Some(Value::Number(n)) => n.to_string(),
        Some(v) => return Err((i.to_string(), format!("episode_id is {v}, not a string or a number"))),
    };
    let nums = |k: &str, n: usize| -> Result<Vec<f64>, (String, String)> {
        e.get(k)
            .and_then(Value::as_array)
            .filter(|a| a.len() == n)
            .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
            .filter(|v| v.iter().all(|x| x.is_finite() && x.abs() <= crate::episode::MAX_COORDINATE))
            .ok_or_else(|| (id.clone(), format!("{k} is not {n} finite numbers")))
    };
    let p = nums("start_position", 3)?;
    let q = nums("start_rotation", 4)?;
    let scene = e.get("scene_id").and_then(Value::as_str).ok_or_else(|| (id.clone(), "no scene_id".to_string()))?;
    let category = e
        .get("object_category")
        .and_then(Value::as_str)
        .ok_or_else(|| (id.clone(), "no object_category".to_string()))?;
    let floor = match e.get("floor_id") {
        None | Some(Value::Null) => "0".to_string(),
        Some(Value::String(s)) => s.clone(),
        Some(Value::Number(n)) => n.to_string(),
        Some(v) => return Err((id.clone(), format!("floor_id is {v}, not a string or a number"))),
    };
    Ok(HabitatEpisode {
        id: id.clone(),
        scan: scan_of(scene),
        floor,
        position: [p[0], p[1], p[2]],
        rotation: [q[0], q[1], q[2], q[3]],
        category: category.to_string(),
    })
}

/// Reads a `*.json.gz` (or plain `*.json`) episode file through `topvnav_files`: a regular
/// file within the episode-file caps on disk and inflated (counted while inflating).
pub fn read_episode_file(path: &Path) -> Result<Vec<Parsed>, String> {
    use std::io::BufRead;
    let kind = topvnav_files::Kind::EpisodeFile;
    let mut r = std::io::BufReader::new(topvnav_files::open(path, kind).map_err(|e| e.to_string())?);
    let gzip = r.fill_buf().map_err(|e| format!("{}: cannot read: {e}", path.display()))?.starts_with(&[0x1f, 0x8b]);
    let parsed = if gzip {
        let inflated = topvnav_files::Inflating::new(flate2::bufread::MultiGzDecoder::new(r), path, kind);
        episodes_of(&mut serde_json::Deserializer::from_reader(std::io::BufReader::new(inflated)))
    } else {
        episodes_of(&mut serde_json::Deserializer::from_reader(r))
    };
    parsed.map_err(|e| {
        let why = match e.io_error_kind() {
            Some(_) => match topvnav_files::into_file_error(std::io::Error::from(e)) {
                Ok(fe) => return fe.to_string(),
                Err(io) => format!("not a readable gzip of JSON: {io}"),
            },
            None => format!("not an ObjectNav episode file: {e}"),
        };
        format!("{}: {why}", path.display())
    })
}

/// The episode files under `path`: itself, or every `*.json.gz` below it, in name order,
/// no link below it followed; with what was passed over and why.
pub fn episode_files(path: &Path) -> Result<topvnav_files::Walk, topvnav_files::FileError> {
    topvnav_files::walk(path, |p| p.to_string_lossy().ends_with(".json.gz"))
}

/// The file name (without `.json`) of a scan's floor as `topvnav scenes
/// import-semantic-maps` writes it: `SCAN_FLOOR`, every character but ASCII letters, digits,
/// `-` and `_` written `_` (so no name from a file can leave the folder); None when it would
/// be longer than [`MAX_STEM_BYTES`].
pub fn scene_stem(scan: &str, floor: Option<&str>) -> Option<String> {
    let safe = |s: &str| -> String {
        s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect()
    };
    let stem = match floor {
        Some(f) => format!("{}_{}", safe(scan), safe(f)),
        None => safe(scan),
    };
    (!stem.is_empty() && stem.len() <= MAX_STEM_BYTES).then_some(stem)
}

/// The longest scene file name written or looked up, bytes (before `.json`).
pub const MAX_STEM_BYTES: usize = 200;

/// A split of habitat episodes on the scenes of `scenes`, named `name`, scene paths relative
/// to `base`, every episode checked as `eval` checks it under `sim` ([`crate::playable`]:
/// its body, sensors and success rule); with each episode left out and why. `order` forces
/// the quaternion order (else each file's is detected). Ids are `NAME/SCAN_FLOOR-ID`, made
/// valid and unique ([`crate::episode::unique_id`]), those changed listed.
pub fn split_from_habitat(
    files: &[PathBuf],
    scenes: &Path,
    base: &Path,
    name: &str,
    order: Option<QuaternionOrder>,
    sim: &SimConfig,
) -> HabitatSplit {
    let mut skipped = Vec::new();
    let mut renamed = Vec::new();
    let mut episodes = Vec::new();
    let mut used = std::collections::HashSet::new();
    // Scenes are loaded once each.
    let mut loaded: BTreeMap<(String, String), Option<(PathBuf, House)>> = BTreeMap::new();
    for file in files {
        let label = file.display().to_string();
        let parsed = match read_episode_file(file) {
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
                    skipped.push((format!("{label} #{}", printable(&id)), why));
                    continue;
                }
            };
            let at = format!("{label} #{}", printable(&e.id));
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
                let candidates = [scene_stem(&e.scan, Some(&e.floor)), scene_stem(&e.scan, None)];
                let path = candidates
                    .into_iter()
                    .flatten()
                    .map(|s| scenes.join(format!("{s}.json")))
                    .find(|p| std::fs::symlink_metadata(p).is_ok_and(|m| m.is_file()))?;
                let scene = Scene::load(&path).ok()?;
                Some((path, House::new(scene, &sim.body)))
            });
            let Some((path, house)) = entry else {
                let stem = scene_stem(&e.scan, Some(&e.floor)).unwrap_or_else(|| "(a name too long)".into());
                skipped.push((
                    at,
                    format!(
                        "no readable scene {stem}.json or {}.json in {}",
                        scene_stem(&e.scan, None).unwrap_or_default(),
                        scenes.display()
                    ),
                ));
                continue;
            };
            let start = HabitatPose { position: e.position, yaw: 0.0 }.to_world().position;
            // A start within 0.1 m of where the body fits moves there (the maps' floors are
            // 5 cm cells; the body keeps 0.18 m from walls).
            let Some(cell) = house.grid.nearest_navigable(start, 0.1) else {
                skipped.push((
                    at,
                    format!(
                        "the start ({:.2}, {:.2}) is not navigable (no place the body fits within 0.1 m)",
                        start.x, start.y
                    ),
                ));
                continue;
            };
            let start = if house.grid.is_navigable_at(start) { start } else { house.grid.center(cell) };
            let id = crate::episode::unique_id(&format!("{name}/{}_{}-{}", e.scan, e.floor, e.id), &mut used);
            if id != format!("{name}/{}_{}-{}", e.scan, e.floor, e.id) {
                renamed.push((at.clone(), id.clone()));
            }
            let scene_path = std::fs::canonicalize(&*path).unwrap_or(path.clone());
            let scene_path = scene_path.strip_prefix(base).map(Path::to_path_buf).unwrap_or(scene_path);
            let mut episode = Episode {
                id,
                scene: SceneRef::File(scene_path),
                start: Pose::new(start, heading),
                goal,
                geodesic_distance: 0.0,
            };
            match crate::playable(house, sim, &episode) {
                Ok(region) => {
                    let d = region.distance_near(&house.grid, start);
                    episode.geodesic_distance = (d * 1000.0).round() / 1000.0;
                    episodes.push(episode);
                }
                Err(why) => {
                    used.remove(&episode.id);
                    skipped.push((at, playable_reason(&why)));
                }
            }
        }
    }
    HabitatSplit { split: Split { name: name.to_string(), episodes }, left_out: skipped, renamed }
}

/// What [`split_from_habitat`] made of the files.
#[derive(Debug, Clone)]
pub struct HabitatSplit {
    /// The playable episodes.
    pub split: Split,
    /// Each episode left out, `(file #id, why)`.
    pub left_out: Vec<(String, String)>,
    /// Each episode whose id was changed to be valid and unique, `(file #id, new id)`.
    pub renamed: Vec<(String, String)>,
}

/// Why an episode is not playable, without the episode's id (the caller names it).
pub fn playable_reason(e: &crate::env::EnvError) -> String {
    match e {
        crate::env::EnvError::Episode { field, message, .. } => format!("{field}: {message}"),
        e => e.to_string(),
    }
}

/// An id from a file as it may be printed: control characters escaped, at most 60 characters.
fn printable(id: &str) -> String {
    let s: String = id.chars().flat_map(char::escape_debug).take(60).collect();
    s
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
