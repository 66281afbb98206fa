//! Episodes and splits: a scene, a start pose and a goal category, and named built-in
//! splits generated deterministically from their names.

use crate::goal::{GoalRegion, SuccessRule};
use crate::navgrid::NavGrid;
use crate::procgen::generate_house;
use crate::scene::{Scene, SceneError};
use crate::world::World;
use crate::{BodyConfig, SensorConfig};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use topvnav_core::category::{HM3D_GOALS, MP3D_GOALS};
use topvnav_core::rng::fnv1a;
use topvnav_core::{Category, Pose, Rng, WorldPoint};

/// Which house an episode plays in.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum SceneRef {
    /// A procedurally generated house.
    Seed(u64),
    /// A scene file, relative to the split file's folder when not absolute.
    File(PathBuf),
}

impl SceneRef {
    /// Loads or generates the scene.
    pub fn load(&self, base: &Path) -> Result<Scene, SceneError> {
        match self {
            SceneRef::Seed(s) => Ok(generate_house(*s)),
            SceneRef::File(p) => Scene::load(&if p.is_absolute() { p.clone() } else { base.join(p) }),
        }
    }
}

impl std::fmt::Display for SceneRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SceneRef::Seed(s) => write!(f, "seed:{s}"),
            SceneRef::File(p) => write!(f, "{}", p.display()),
        }
    }
}

/// One ObjectNav episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Episode {
    /// Unique within its split.
    pub id: String,
    /// The house.
    pub scene: SceneRef,
    /// Where the agent starts.
    pub start: Pose,
    /// What it must find.
    pub goal: Category,
    /// Geodesic distance from the start to the goal region when the split was made, metres.
    pub geodesic_distance: f64,
}

/// A named list of episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Split {
    /// The split's name.
    pub name: String,
    /// Its episodes, in order.
    pub episodes: Vec<Episode>,
}

/// A split file that could not be read or is malformed: which file, which field, what.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {field}: {message}")]
pub struct SplitError {
    /// The file.
    pub file: String,
    /// The offending field, e.g. `episodes[4].goal`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

/// The built-in splits and how they are made.
#[derive(Debug, Clone, Copy)]
pub struct SplitSpec {
    /// Name, as given to `--split`.
    pub name: &'static str,
    /// Number of houses.
    pub houses: usize,
    /// Episodes per house.
    pub per_house: usize,
    /// Goal categories.
    pub goals: &'static [Category],
}

/// The named built-in splits. `train` is for tuning decision rules and constants; `val` and
/// `val-mp3d` are for reporting only (their houses come from other seeds).
pub const BUILTIN_SPLITS: [SplitSpec; 4] = [
    SplitSpec { name: "val-mini", houses: 10, per_house: 3, goals: &HM3D_GOALS },
    SplitSpec { name: "val", houses: 50, per_house: 10, goals: &HM3D_GOALS },
    SplitSpec { name: "val-mp3d", houses: 50, per_house: 10, goals: &MP3D_GOALS },
    SplitSpec { name: "train", houses: 100, per_house: 10, goals: &HM3D_GOALS },
];

/// How start-to-goal distances are drawn: log-normal with this median, metres, …
///
/// The ObjectNav working group (Batra et al. 2020, "ObjectNav Revisited") samples episodes
/// whose geodesic distance to the nearest goal lies between 1 and 30 m; HM3D's ObjectNav
/// episodes mostly lie between 3 and 12 m. A log-normal with median 6.5 m and log-sd 0.55
/// puts 90% of the draws between 2.6 and 16 m; draws are clipped to [`MIN_GEODESIC`, 30 m]
/// and a house too small for a draw gives its nearest distance.
pub const DISTANCE_MEDIAN: f64 = 6.5;

/// … and this standard deviation of the logarithm.
pub const DISTANCE_LOG_SD: f64 = 0.55;

/// Longest start-to-goal distance drawn, metres.
pub const MAX_GEODESIC: f64 = 30.0;

/// How far a goal instance may be seen from a start, metres: a start from which some goal
/// instance is in plain sight within this distance would show it during the first turn (the
/// renderer draws objects beyond the depth sensor's 5 m), so no episode starts there.
pub const START_SIGHT: f64 = 30.0;

/// The largest coordinate or distance an episode file may give, metres (a scene spans at
/// most [`crate::scene::LIMITS`]' extent).
pub const MAX_COORDINATE: f64 = 10_000.0;

/// Shortest start-to-goal geodesic an episode may have, metres (Habitat uses 1 m too).
const MIN_GEODESIC: f64 = 1.0;

impl Split {
    /// A built-in split by name, or a split file by path.
    pub fn named_or_file(name: &str) -> Result<Split, SplitError> {
        match BUILTIN_SPLITS.iter().find(|s| s.name == name) {
            Some(spec) => Ok(Self::generate(spec)),
            None => Self::load(Path::new(name)),
        }
    }

    /// An episode by index (`"3"`) or by id (`"val-mini/001-0"`).
    pub fn episode(&self, which: &str) -> Result<&Episode, String> {
        match which.parse::<usize>() {
            Ok(i) => self
                .episodes
                .get(i)
                .ok_or_else(|| format!("split {} has {} episodes; no index {i}", self.name, self.episodes.len())),
            Err(_) => self.episodes.iter().find(|e| e.id == which).ok_or_else(|| {
                format!(
                    "split {} has no episode `{which}` (ids look like `{}`)",
                    self.name,
                    self.episodes.first().map_or("", |e| &e.id)
                )
            }),
        }
    }

    /// Reads and checks a split file.
    pub fn load(path: &Path) -> Result<Split, SplitError> {
        let file = path.display().to_string();
        let err = |field: &str, message: String| SplitError { file: file.clone(), field: field.into(), message };
        let text = topvnav_files::read_text(path, topvnav_files::Kind::Split)
            .map_err(|e| err("(file)", format!("{e} (built-in splits: val-mini, val, val-mp3d, train)")))?;
        Self::from_json(&text, &file)
    }

    /// Parses and checks split JSON; `file` names the source in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Split, SplitError> {
        let err = |field: &str, message: String| SplitError { file: file.to_string(), field: field.into(), message };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let de = &mut serde_json::Deserializer::from_str(text);
        let split: Split = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            err(if path == "." { "(document)" } else { &path }, e.into_inner().to_string())
        })?;
        let mut ids = std::collections::BTreeSet::new();
        for (i, ep) in split.episodes.iter().enumerate() {
            if let Some(why) = id_problem(&ep.id) {
                return Err(err(&format!("episodes[{i}].id"), why));
            }
            if !ids.insert(ep.id.clone()) {
                return Err(err(&format!("episodes[{i}].id"), format!("episode id `{}` is used twice", ep.id)));
            }
            let p = ep.start.position;
            if !p.is_finite() || p.x.abs() > MAX_COORDINATE || p.y.abs() > MAX_COORDINATE {
                return Err(err(
                    &format!("episodes[{i}].start.position"),
                    format!("expected finite numbers within ±{MAX_COORDINATE} m"),
                ));
            }
            let h = ep.start.heading;
            if !h.is_finite() || h.abs() > 2.0 * std::f64::consts::TAU {
                return Err(err(
                    &format!("episodes[{i}].start.heading"),
                    format!("expected radians within ±4π, found {h}"),
                ));
            }
            if !ep.geodesic_distance.is_finite() || ep.geodesic_distance < 0.0 || ep.geodesic_distance > MAX_COORDINATE
            {
                return Err(err(
                    &format!("episodes[{i}].geodesic_distance"),
                    "expected a finite, non-negative number".into(),
                ));
            }
        }
        Ok(split)
    }

    /// The split as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Generates a built-in split; the same spec always gives the same episodes.
    pub fn generate(spec: &SplitSpec) -> Split {
        let base = fnv1a(spec.name.as_bytes());
        let agent = BodyConfig::default();
        let sensors = SensorConfig::default();
        let rule = SuccessRule::default();
        // Houses in parallel, each from its own seed: the result is the same in any order.
        use rayon::prelude::*;
        let per_house: Vec<Vec<Episode>> = (0..spec.houses)
            .into_par_iter()
            .map(|h| {
                let seed = base.wrapping_add(h as u64 * 0x9E37_79B9) % 1_000_000_007;
                let world = World::new(generate_house(seed));
                let grid = NavGrid::build(&world, agent.radius, agent.height, 0.05);
                let mut rng = Rng::derive(seed, spec.name);
                sample_episodes(&world, &grid, spec.goals, &rule, &sensors, spec.per_house, &mut rng)
                    .into_iter()
                    .enumerate()
                    .map(|(k, (start, goal, d))| Episode {
                        id: format!("{}/{h:03}-{k}", spec.name),
                        scene: SceneRef::Seed(seed),
                        start,
                        goal,
                        geodesic_distance: (d * 1000.0).round() / 1000.0,
                    })
                    .collect()
            })
            .collect();
        Split { name: spec.name.to_string(), episodes: per_house.into_iter().flatten().collect() }
    }
}

/// Samples up to `n` episodes in one house: starts on the largest navigable component, goals
/// spread over the categories present whose region is reachable; each start's geodesic
/// distance as near as the house allows to a draw of the HM3D-like distribution
/// ([`DISTANCE_MEDIAN`]), and no instance of the goal in plain sight from it ([`START_SIGHT`]).
pub fn sample_episodes(
    world: &World,
    grid: &NavGrid,
    goals: &[Category],
    rule: &SuccessRule,
    sensors: &SensorConfig,
    n: usize,
    rng: &mut Rng,
) -> Vec<(Pose, Category, f64)> {
    let (labels, sizes) = grid.components();
    let Some(main) = (1..sizes.len()).max_by_key(|&l| sizes[l]) else { return vec![] };
    let cells: Vec<_> = grid.navigable_cells().filter(|c| labels[grid.index(*c)] == main as u32).collect();
    // The categories present, in a random order; a goal region (a distance field over the
    // house) is computed only for as many reachable ones as the episodes use.
    let mut present: Vec<Category> =
        goals.iter().copied().filter(|g| world.scene.objects.iter().any(|o| o.category == *g)).collect();
    rng.shuffle(&mut present);
    let mut regions: Vec<GoalRegion> = Vec::new();
    for g in present {
        if regions.len() >= n {
            break;
        }
        let r = GoalRegion::new(world, grid, g, rule, sensors.camera_height);
        if r.cells().iter().any(|c| labels[grid.index(*c)] == main as u32) {
            regions.push(r);
        }
    }
    if regions.is_empty() || cells.is_empty() {
        return vec![];
    }
    let sight = sensors.camera_height.min(world.scene.wall_height);
    let mut out = Vec::new();
    for k in 0..n {
        let want = (DISTANCE_MEDIAN * (DISTANCE_LOG_SD * normal(rng)).exp()).clamp(MIN_GEODESIC, MAX_GEODESIC);
        // The episode's goal, or the next one when no start out of its sight is found.
        for attempt in 0..regions.len() {
            let region = &regions[(k + attempt) % regions.len()];
            if let Some((p, d)) = sample_start(world, grid, region, &cells, want, sight, rng) {
                let heading = (rng.range(-180.0, 180.0_f64) * 10.0).round() / 10.0;
                let pos = WorldPoint::new((p.x * 1000.0).round() / 1000.0, (p.y * 1000.0).round() / 1000.0);
                out.push((Pose::new(pos, heading.to_radians()), region.category, d));
                break;
            }
        }
    }
    out
}

/// Of up to 200 random starts among `cells` with the goal out of sight, the one whose
/// geodesic distance to `region` is nearest `want` (the first within 10% of it).
fn sample_start(
    world: &World,
    grid: &NavGrid,
    region: &GoalRegion,
    cells: &[crate::navgrid::GridCell],
    want: f64,
    sight: f64,
    rng: &mut Rng,
) -> Option<(WorldPoint, f64)> {
    let mut best: Option<(f64, WorldPoint, f64)> = None;
    for _ in 0..200 {
        let c = cells[rng.below(cells.len())];
        let p = grid.center(c);
        let d = f64::from(region.view_points.field.at(grid, c));
        if !d.is_finite() || d < MIN_GEODESIC || in_sight(world, region, p, sight) {
            continue;
        }
        let miss = (d - want).abs();
        if best.is_none_or(|b| miss < b.0) {
            best = Some((miss, p, d));
        }
        if miss < 0.1 * want {
            break;
        }
    }
    best.map(|(_, p, d)| (p, d))
}

/// A standard normal draw (Box–Muller), from two uniform draws.
fn normal(rng: &mut Rng) -> f64 {
    let u = 1.0 - rng.next_f64(); // (0, 1]
    let v = rng.next_f64();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// Whether some instance of the region's goal is in plain sight from `p` within
/// [`START_SIGHT`]: a point of its outline (every 0.25 m) with no wall in between at the
/// camera's height. Furniture is ignored, so the test errs towards "in sight".
pub fn in_sight(world: &World, region: &GoalRegion, p: WorldPoint, height: f64) -> bool {
    region.objects.iter().any(|&oi| {
        world.object_distance(oi, p) <= START_SIGHT
            && world.scene.objects[oi].boxes.iter().any(|b| {
                let f = b.footprint();
                f.outline(0.25).any(|q| q.distance(p) <= START_SIGHT && !world.wall_between(p, q, height))
            })
    })
}

/// The longest episode id a split may use, bytes: ids name folders and appear in every
/// record, so they stay short enough for any file system.
pub const MAX_EPISODE_ID_BYTES: usize = 256;

/// What is wrong with an episode id, if anything: it must not be empty, must be at most
/// [`MAX_EPISODE_ID_BYTES`] long and must hold no control characters (a record names the
/// episode by it, and its files lie in a folder named after it).
pub fn id_problem(id: &str) -> Option<String> {
    if id.is_empty() {
        return Some("an episode id must not be empty".into());
    }
    if id.len() > MAX_EPISODE_ID_BYTES {
        let head: String = id.chars().take(40).collect();
        return Some(format!(
            "the id `{head}…` is {} bytes long; ids may have at most {MAX_EPISODE_ID_BYTES}",
            id.len()
        ));
    }
    if let Some(c) = id.chars().find(|c| c.is_control()) {
        return Some(format!("the id {id:?} holds the control character {:?}; ids must be printable", c));
    }
    None
}
