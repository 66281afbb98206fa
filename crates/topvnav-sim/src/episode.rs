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
#[error("{}", crate::scene::located(file, field, message))]
pub struct SplitError {
    /// The file.
    pub file: String,
    /// The offending field, e.g. `episodes[4].goal`; empty for the file as a whole.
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
            .map_err(|e| err("", format!("{e} (built-in splits: val-mini, val, val-mp3d, train)")))?;
        Self::from_json(&text, &file)
    }

    /// Parses and checks split JSON; `file` names the source in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Split, SplitError> {
        let err = |field: &str, message: String| SplitError { file: file.to_string(), field: field.into(), message };
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let de = &mut serde_json::Deserializer::from_str(text);
        let split: Split = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
            let path = e.path().to_string();
            err(if path == "." { "" } else { &path }, e.into_inner().to_string())
        })?;
        de.end().map_err(|e| err("", format!("{e}: a split file holds one JSON document")))?;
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
                sample_episodes(&world, &grid, spec.goals, (&rule, &sensors, &agent), spec.per_house, &mut rng)
                    .unwrap_or_default()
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

/// Why a scene gave no episode at all: what failed, in the order the sampler meets it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoEpisode {
    /// Nowhere to stand.
    #[error("no navigable floor")]
    NoFloor,
    /// None of the asked categories is in the scene.
    #[error("none of the asked categories is in it (it has no {})", names(.0))]
    NoGoal(Vec<Category>),
    /// The categories it has are out of reach of the floor starts are drawn on.
    #[error("no {} is reachable from the largest navigable area", names(.0))]
    Unreachable(Vec<Category>),
    /// No start could be placed: none keeps the body inside the floor, at least 1 m from
    /// a reachable goal and out of its view.
    #[error("no start could be placed for {}: no cell of the largest navigable area keeps the body's clearance inside the floor, at least 1 m from the goal by the shortest path and out of its view", names(.0))]
    NoStart(Vec<Category>),
}

fn names(c: &[Category]) -> String {
    c.iter().map(|g| g.name()).collect::<Vec<_>>().join(", ")
}

/// Samples up to `n` episodes in one house: starts on the largest navigable component with
/// the body's clearance inside the floor ([`clear_inside_floor`]), goals spread over the
/// categories present whose region is reachable; each start's geodesic distance as near as
/// the house allows to a draw of the HM3D-like distribution ([`DISTANCE_MEDIAN`]), and the
/// goal in view neither by a ray of the frame's resolution ([`in_sight`]) nor in the frames
/// of the first full turn ([`seen_in_first_turn`]). No episode at all: why.
pub fn sample_episodes(
    world: &World,
    grid: &NavGrid,
    goals: &[Category],
    (rule, sensors, body): (&SuccessRule, &SensorConfig, &BodyConfig),
    n: usize,
    rng: &mut Rng,
) -> Result<Vec<(Pose, Category, f64)>, NoEpisode> {
    let (labels, sizes) = grid.components();
    let Some(main) = (1..sizes.len()).max_by_key(|&l| sizes[l]) else { return Err(NoEpisode::NoFloor) };
    let cells: Vec<_> = grid.navigable_cells().filter(|c| labels[grid.index(*c)] == main as u32).collect();
    // The categories present, in a random order; a goal region (a distance field over the
    // house) is computed only for as many reachable ones as the episodes use.
    let mut present: Vec<Category> =
        goals.iter().copied().filter(|g| world.scene.objects.iter().any(|o| o.category == *g)).collect();
    if present.is_empty() {
        return Err(NoEpisode::NoGoal(goals.to_vec()));
    }
    rng.shuffle(&mut present);
    let mut regions: Vec<GoalRegion> = Vec::new();
    for &g in &present {
        if regions.len() >= n {
            break;
        }
        let r = GoalRegion::new(world, grid, g, rule, sensors.camera_height);
        if r.cells().iter().any(|c| labels[grid.index(*c)] == main as u32) {
            regions.push(r);
        }
    }
    if regions.is_empty() || cells.is_empty() {
        present.sort();
        return Err(NoEpisode::Unreachable(present));
    }
    let sight = world.scene.wall_height;
    let step = sensors.hfov_deg.to_radians() / f64::from(sensors.width.max(1));
    let look = Look { world, body, sight, step };
    let mut out = Vec::new();
    for k in 0..n {
        let want = (DISTANCE_MEDIAN * (DISTANCE_LOG_SD * normal(rng)).exp()).clamp(MIN_GEODESIC, MAX_GEODESIC);
        // The episode's goal, or the next one when no start out of its sight is found.
        'goals: for attempt in 0..regions.len() {
            let region = &regions[(k + attempt) % regions.len()];
            // A start whose first turn shows the goal after all is drawn again, a few times.
            for _ in 0..START_REDRAWS {
                let Some((p, d)) = sample_start(grid, region, &cells, want, &look, rng) else { break };
                let heading = (rng.range(-180.0, 180.0_f64) * 10.0).round() / 10.0;
                let pos = WorldPoint::new((p.x * 1000.0).round() / 1000.0, (p.y * 1000.0).round() / 1000.0);
                let pose = Pose::new(pos, heading.to_radians());
                if !seen_in_first_turn(world, region, rule, sensors, body, pose) {
                    out.push((pose, region.category, d));
                    break 'goals;
                }
            }
        }
    }
    if out.is_empty() {
        let mut cats: Vec<Category> = regions.iter().map(|r| r.category).collect();
        cats.sort();
        return Err(NoEpisode::NoStart(cats));
    }
    Ok(out)
}

/// How many times a start whose first turn shows the goal is drawn again.
const START_REDRAWS: usize = 3;

/// What a start must pass besides its distance: the house, the body, and the sight test's
/// height and angular step.
struct Look<'a> {
    world: &'a World,
    body: &'a BodyConfig,
    sight: f64,
    step: f64,
}

/// Of up to 200 random starts among `cells` with the body inside the floor and the goal
/// out of sight, the one whose geodesic distance to `region` is nearest `want` (the first
/// within 10% of it).
fn sample_start(
    grid: &NavGrid,
    region: &GoalRegion,
    cells: &[crate::navgrid::GridCell],
    want: f64,
    look: &Look,
    rng: &mut Rng,
) -> Option<(WorldPoint, f64)> {
    let mut best: Option<(f64, WorldPoint, f64)> = None;
    for _ in 0..200 {
        let c = cells[rng.below(cells.len())];
        let p = grid.center(c);
        let d = f64::from(region.view_points.field.at(grid, c));
        if !d.is_finite() || d < MIN_GEODESIC {
            continue;
        }
        let miss = (d - want).abs();
        let (improves, close) = (best.is_none_or(|b| miss < b.0), miss < 0.1 * want);
        // The costlier tests only for a start that would count.
        if !(improves || close)
            || !clear_inside_floor(look.world, p, look.body.radius)
            || in_sight(look.world, region, p, look.sight, look.step)
        {
            continue;
        }
        if improves {
            best = Some((miss, p, d));
        }
        if close {
            break;
        }
    }
    best.map(|(_, p, d)| (p, d))
}

/// Whether a body of `radius` at `p` lies inside the floor (the union of the rooms): its
/// centre and 16 points of its rim each in some room. A navigable cell in a doorway that
/// opens onto nothing, or on a plan's outer edge, fails.
pub fn clear_inside_floor(world: &World, p: WorldPoint, radius: f64) -> bool {
    let rim = (0..16).map(|k| p + WorldPoint::from_heading(f64::from(k) * std::f64::consts::TAU / 16.0) * radius);
    std::iter::once(p).chain(rim).all(|q| world.scene.room_at(q).is_some())
}

/// Whether the goal shows in the frames of a first full turn from `start` (one frame per
/// turn of the body, each rendered as the agent sees it, the success rule's pixel count):
/// the test `topvnav episodes` reports on a split. Only the frames whose field of view
/// holds the direction of some goal instance within [`START_SIGHT`] are rendered (the
/// others cannot show it).
pub fn seen_in_first_turn(
    world: &World,
    region: &GoalRegion,
    rule: &SuccessRule,
    sensors: &SensorConfig,
    body: &BodyConfig,
    start: Pose,
) -> bool {
    use topvnav_core::geometry::wrap_angle;
    let p = start.position;
    let spans = goal_spans(world, region, p);
    let half_fov = sensors.hfov_deg.to_radians() / 2.0;
    let turns = (360.0 / body.turn_deg).round().max(1.0) as usize;
    (0..turns).any(|k| {
        let heading = start.heading + (k as f64 * body.turn_deg).to_radians();
        // A frame whose field of view holds no instance's direction cannot show it.
        spans.iter().any(|&(_, mid, half)| wrap_angle(mid - heading).abs() <= half_fov + half + 1e-3)
            && frame_shows_goal(world, region, rule, sensors, Pose::new(p, heading), 0.0, &spans)
    })
}

/// Whether the frame from `pose` tilted `pitch` shows the goal as the success rule counts
/// it, rendered as the agent sees it but only the columns that look towards an instance
/// (`spans`, from [`goal_spans`] at the pose; a column wider, so no pixel at a box's edge is
/// lost) and without colour (the semantic image is the same without it).
pub(crate) fn frame_shows_goal(
    world: &World,
    region: &GoalRegion,
    rule: &SuccessRule,
    sensors: &SensorConfig,
    pose: Pose,
    pitch: f64,
    spans: &[(crate::geom2d::OrientedRect, f64, f64)],
) -> bool {
    use topvnav_core::geometry::wrap_angle;
    if spans.is_empty() {
        return false;
    }
    let sensors = SensorConfig { colour: false, ..*sensors };
    let margin = sensors.hfov_deg.to_radians() / f64::from(sensors.width.max(1));
    let towards = |d: WorldPoint| {
        let a = d.y.atan2(d.x);
        spans.iter().any(|&(_, mid, half)| wrap_angle(a - mid).abs() <= half + margin)
    };
    let camera = topvnav_core::perception::observation::CameraPose { pose, height: sensors.camera_height, pitch };
    let frame = crate::render::render_columns(world, &camera, &sensors, &towards);
    region.in_frame(&frame.semantic, rule.min_visible_pixels)
}

/// The box footprints of the goal's instances within [`START_SIGHT`] of `p`, each with the
/// directions it spans from `p`: (footprint, centre angle, half-width), radians (a box
/// around `p` spans every direction).
pub(crate) fn goal_spans(
    world: &World,
    region: &GoalRegion,
    p: WorldPoint,
) -> Vec<(crate::geom2d::OrientedRect, f64, f64)> {
    use topvnav_core::geometry::wrap_angle;
    region
        .objects
        .iter()
        .filter(|&&oi| world.object_distance(oi, p) <= START_SIGHT)
        .flat_map(|&oi| world.scene.objects[oi].boxes.iter().map(|b| b.footprint()))
        .map(|f| {
            let c = f.center - p;
            let mid = c.y.atan2(c.x);
            let half = f
                .corners()
                .iter()
                .map(|q| {
                    let d = *q - p;
                    wrap_angle(d.y.atan2(d.x) - mid).abs()
                })
                .fold(0.0, f64::max);
            (f, mid, if f.contains(p) { std::f64::consts::PI } else { half })
        })
        .collect()
}

/// A standard normal draw (Box–Muller), from two uniform draws.
fn normal(rng: &mut Rng) -> f64 {
    let u = 1.0 - rng.next_f64(); // (0, 1]
    let v = rng.next_f64();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// Whether some instance of the region's goal could be in view from `p` within
/// [`START_SIGHT`] during a full turn: a floor-plane ray at every `step` radians around (the
/// frame's angular resolution: its field of view over its width) that meets one of the
/// instance's boxes before a wall standing from the floor to `height` (the walls' height:
/// a window or the space above a door hides nothing). Nothing narrower than a column of the
/// frame slips between two rays, so a goal glimpsed through a door gap is caught. Furniture
/// and the frame's vertical extent are ignored, so the test errs towards "in view".
pub fn in_sight(world: &World, region: &GoalRegion, p: WorldPoint, height: f64, step: f64) -> bool {
    let step = step.max(1e-4);
    // Only the directions the boxes span are cast, at the frame's resolution.
    goal_spans(world, region, p).iter().any(|&(f, mid, half)| {
        let n = (2.0 * half / step).ceil() as usize;
        (0..=n).any(|k| {
            let dir = WorldPoint::from_heading(mid - half + 2.0 * half * k as f64 / n.max(1) as f64);
            match f.ray_interval(p, dir) {
                Some((s_in, _, _)) => {
                    let hit = s_in.max(0.0);
                    hit <= START_SIGHT && hit < world.wall_distance(p, dir, hit + 1e-9, (0.0, height))
                }
                None => false,
            }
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

/// `raw` made a valid episode id ([`id_problem`]) that `used` does not hold yet, and added
/// to it: control characters written `?`, an id over [`MAX_EPISODE_ID_BYTES`] cut and given
/// a hash of the whole, a second use given `~2` (then `~3`, …). A valid, unused id is kept
/// as it is.
pub fn unique_id(raw: &str, used: &mut std::collections::HashSet<String>) -> String {
    let mut id: String = raw.chars().map(|c| if c.is_control() { '?' } else { c }).collect();
    if id.is_empty() {
        id.push('?');
    }
    // Room for the hash and a `~N` suffix.
    let room = MAX_EPISODE_ID_BYTES - 24;
    if id.len() > room {
        let mut cut = room;
        while !id.is_char_boundary(cut) {
            cut -= 1;
        }
        id = format!("{}~{:016x}", &id[..cut], fnv1a(raw.as_bytes()));
    }
    let mut out = id.clone();
    let mut n = 1;
    while used.contains(&out) {
        n += 1;
        out = format!("{id}~{n}");
    }
    used.insert(out.clone());
    out
}
