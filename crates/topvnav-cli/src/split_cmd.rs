//! `topvnav episodes`: write or summarise a split, sample one on your own scene files, or
//! write the oracle's walk of one episode.

use anyhow::{bail, Context, Result};
use clap::Args;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use topvnav_core::category::HM3D_GOALS;
use topvnav_core::{Category, Rng};
use topvnav_sim::episode::sample_episodes;
use topvnav_sim::habitat_dataset::write_habitat_dataset;
use topvnav_sim::oracle::oracle_action;
use topvnav_sim::{Env, Episode, GoalRegion, House, Scene, SceneRef, SimConfig, Split};

/// Write a split to a JSON file, print its summary, or walk one of its episodes with the
/// oracle follower and write the walk as a poses file for `topvnav render --poses`.
#[derive(Debug, Args)]
pub struct EpisodesArgs {
    /// A built-in split (val-mini, val, val-mp3d) or a split file.
    #[arg(long, default_value = "val-mini")]
    split: String,
    /// Sample a new split on the scene files (`*.json`) of this folder instead: reachable
    /// goals only, geodesic distances from the simulator, every skipped scene or goal named
    /// with its reason. Needs `--out`.
    #[arg(long, value_name = "DIR", requires = "out", conflicts_with = "oracle_walk")]
    scenes: Option<PathBuf>,
    /// With `--scenes`: the goal categories, comma-separated (default: HM3D's six).
    #[arg(long, value_delimiter = ',', requires = "scenes")]
    goals: Vec<String>,
    /// With `--scenes`: episodes per scene.
    #[arg(long, default_value_t = 5, requires = "scenes")]
    per_scene: usize,
    /// With `--scenes`: the seed of the draws (the same seed and files give the same split).
    #[arg(long, default_value_t = 0, requires = "scenes")]
    seed: u64,
    /// Make the split from habitat ObjectNav episode files instead (`*.json.gz`: one file, or
    /// every one under a folder) on the scenes of `--scenes` (as `topvnav scenes
    /// import-semantic-maps` writes them: `SCAN_FLOOR.json`): starts and goals from the files,
    /// geodesic distances from the simulator, every episode left out named with its reason.
    #[arg(long, value_name = "FILE_OR_DIR", requires_all = ["scenes", "out"])]
    habitat_episodes: Option<PathBuf>,
    /// With `--habitat-episodes`: how `start_rotation` is stored (default: detected per file,
    /// from which order makes every rotation one about the vertical axis).
    #[arg(long, value_enum, requires = "habitat_episodes")]
    quaternion: Option<QuaternionArg>,
    /// With `--scenes` or `--habitat-episodes`: the presets whose body, sensors and success
    /// rule the episodes are checked under (as `eval --preset`; `semexp` for SemExp's rule):
    /// only episodes `eval` can play under them are written.
    #[arg(long)]
    preset: Option<String>,
    /// With `--scenes` or `--habitat-episodes`: a configuration file whose `[sim]` the
    /// episodes are checked under (as `eval --config`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Write the split as JSON to this file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Walk this episode (by id) with the oracle follower and write its poses to `--poses-out`.
    #[arg(long, requires = "poses_out")]
    oracle_walk: Option<String>,
    /// Where `--oracle-walk` writes the poses, `[[x, y, heading], ...]`.
    #[arg(long)]
    poses_out: Option<PathBuf>,
    /// Write the split as a habitat-lab ObjectNav dataset under this folder
    /// (`DIR/SPLIT/SPLIT.json.gz` and `DIR/SPLIT/content/*.json.gz`, loadable by
    /// habitat-lab's `ObjectNavDatasetV1`; run it with `python -m topvnav.habitat` and the
    /// `TopvnavSim-v0` backend, see docs/habitat.md).
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scenes", "oracle_walk"])]
    habitat_dataset: Option<PathBuf>,
}

/// The stored order of a quaternion.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum QuaternionArg {
    /// `[x, y, z, w]`, as habitat-lab's datasets store it.
    Xyzw,
    /// `[w, x, y, z]`.
    Wxyz,
}

/// Prints what was left out, by reason, with the first few of each.
fn print_left_out(skipped: &[(String, String)]) {
    let mut by: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (at, why) in skipped {
        let kind = reason_kind(why);
        by.entry(kind).or_default().push(format!("{at}: {why}"));
    }
    for (kind, items) in &by {
        eprintln!("left out {} episode{}: {kind}", items.len(), if items.len() == 1 { "" } else { "s" });
        for line in items.iter().take(3) {
            eprintln!("  {line}");
        }
    }
}

/// A reason without its particulars (coordinates, names), to group by.
fn reason_kind(why: &str) -> String {
    let head = why.split(" (").next().unwrap_or(why);
    let head: String = head.split(|c: char| c == '(' || c.is_ascii_digit()).next().unwrap_or(head).trim_end().into();
    head.trim_end_matches([':', ',', ' ']).to_string()
}

/// `--habitat-episodes`: the split of the episode files on the scenes, with what was left out.
fn split_of_habitat_episodes(
    files: &Path,
    scenes: &Path,
    out: &Path,
    order: Option<QuaternionArg>,
    sim: &SimConfig,
) -> Result<Split> {
    use topvnav_sim::habitat_episodes::{episode_files, split_from_habitat, QuaternionOrder};
    let walk = episode_files(files)?;
    for (p, why) in &walk.passed_over {
        eprintln!("passed over {}: {why}", p.display());
    }
    if walk.files.is_empty() {
        bail!("{} holds no episode files (*.json.gz)", files.display());
    }
    topvnav_files::refuse_input(out, &walk.files)?;
    let base = out.parent().map(Path::to_path_buf).unwrap_or_default();
    let base = std::fs::canonicalize(&base).unwrap_or(base);
    let name = out.file_stem().map_or("habitat".into(), |n| n.to_string_lossy().trim_end_matches(".json").to_string());
    let order = order.map(|o| match o {
        QuaternionArg::Xyzw => QuaternionOrder::Xyzw,
        QuaternionArg::Wxyz => QuaternionOrder::Wxyz,
    });
    let made = split_from_habitat(&walk.files, scenes, &base, &name, order, sim);
    let (split, skipped, renamed) = (made.split, made.left_out, made.renamed);
    print_left_out(&skipped);
    if !renamed.is_empty() {
        eprintln!(
            "{} episode id{} made valid and unique (control characters, over {} bytes, or used twice):",
            renamed.len(),
            if renamed.len() == 1 { "" } else { "s" },
            topvnav_sim::episode::MAX_EPISODE_ID_BYTES
        );
        for (at, id) in renamed.iter().take(3) {
            eprintln!("  {at} is {id}");
        }
    }
    if split.episodes.is_empty() {
        if skipped.is_empty() {
            bail!("the episode files of {} hold no episodes", files.display());
        }
        bail!("no episode of {} can be played (the reasons above); nothing was written", files.display());
    }
    Ok(split)
}

/// Keeps the episodes of `split` that `eval` can play under `sim` (scene files relative to
/// `base`); the others, `(id, why)`.
pub(crate) fn keep_playable(split: &mut Split, base: &Path, sim: &SimConfig) -> Vec<(String, String)> {
    use rayon::prelude::*;
    let houses = topvnav_sim::HouseCache::default();
    let verdicts: Vec<Option<String>> = split
        .episodes
        .par_iter()
        .map(|ep| match houses.get(&ep.scene, base, &sim.body) {
            Err(e) => Some(e),
            Ok(h) => {
                topvnav_sim::playable(&h, sim, ep).err().map(|e| topvnav_sim::habitat_episodes::playable_reason(&e))
            }
        })
        .collect();
    let mut left_out = Vec::new();
    let mut kept = Vec::new();
    for (ep, why) in std::mem::take(&mut split.episodes).into_iter().zip(verdicts) {
        match why {
            Some(w) => left_out.push((ep.id, w)),
            None => kept.push(ep),
        }
    }
    split.episodes = kept;
    left_out
}

/// The simulator settings episodes are checked under: `--config`, then `--preset`.
fn sim_config(a: &EpisodesArgs) -> Result<SimConfig> {
    Ok(crate::eval::config_with(a.config.as_deref(), a.preset.as_deref())?.sim)
}

/// Writes a split made here: checked to read back as `eval` reads it, never over an input.
fn write_split(split: &Split, out: &Path, inputs: &[PathBuf]) -> Result<()> {
    let json = split.to_json();
    Split::from_json(&json, &out.display().to_string())
        .context("internal error: the split made does not read back; please report it")?;
    topvnav_files::refuse_input(out, inputs)?;
    topvnav_files::write_atomic(out, json.as_bytes())?;
    println!("wrote {} episodes to {}", split.episodes.len(), out.display());
    Ok(())
}

pub fn run(a: EpisodesArgs) -> Result<()> {
    if (a.preset.is_some() || a.config.is_some()) && a.scenes.is_none() && a.out.is_none() {
        bail!("--preset and --config choose the rule episodes are checked under: give them with --out (and --scenes or --habitat-episodes)");
    }
    if let (Some(files), Some(dir)) = (&a.habitat_episodes, &a.scenes) {
        let out = a.out.as_ref().context("--habitat-episodes needs --out")?;
        let sim = sim_config(&a)?;
        let split = split_of_habitat_episodes(files, dir, out, a.quaternion, &sim)?;
        write_split(&split, out, std::slice::from_ref(files))?;
        let base = out.parent().map(std::path::Path::to_path_buf).unwrap_or_default();
        return summarise(&split, &base);
    }
    if let Some(dir) = &a.scenes {
        let out = a.out.as_ref().context("--scenes needs --out")?;
        let goals = a
            .goals
            .iter()
            .map(|g| g.trim().parse::<Category>().map_err(anyhow::Error::msg))
            .collect::<Result<Vec<_>>>()?;
        let goals = if goals.is_empty() { HM3D_GOALS.to_vec() } else { goals };
        if a.per_scene == 0 {
            bail!("--per-scene 0 draws no episode: give 1 or more");
        }
        let sim = sim_config(&a)?;
        let split = split_of_scenes(dir, out, &goals, a.per_scene, a.seed, &sim)?;
        write_split(&split, out, &[])?;
        let base = out.parent().map(std::path::Path::to_path_buf).unwrap_or_default();
        return summarise(&split, &base);
    }
    let mut split = Split::named_or_file(&a.split)?;
    if let Some(out) = &a.out {
        // A split written plays: episodes `eval` would refuse under the rule in force are
        // left out, each named (the built-in splits are valid by construction).
        if !topvnav_sim::episode::BUILTIN_SPLITS.iter().any(|s| s.name == a.split) {
            let base = Path::new(&a.split).parent().map(Path::to_path_buf).unwrap_or_default();
            let left_out = keep_playable(&mut split, &base, &sim_config(&a)?);
            print_left_out(&left_out);
            if split.episodes.is_empty() {
                bail!("no episode of {} can be played (the reasons above); nothing was written", a.split);
            }
        }
        write_split(&split, out, &[PathBuf::from(&a.split)])?;
    }
    if let Some(dir) = &a.habitat_dataset {
        let base = Path::new(&a.split).parent().map(Path::to_path_buf).unwrap_or_default();
        let w = write_habitat_dataset(&split, &base, &SimConfig::default(), dir)?;
        println!(
            "wrote habitat-lab ObjectNav dataset {}: {} episodes in {} scenes, {} goal objects, {} view points",
            w.split_file.display(),
            w.episodes,
            w.scenes,
            w.goals,
            w.view_points
        );
        println!(
            "run it: python -m topvnav.habitat --config benchmark/nav/objectnav/objectnav_hm3d.yaml \\\n  \
             --override habitat.simulator.type=TopvnavSim-v0 --override habitat.dataset.split={} \\\n  \
             --override habitat.dataset.data_path={} --out runs/{}",
            split.name,
            w.split_file.display(),
            split.name
        );
        return Ok(());
    }
    if let Some(id) = &a.oracle_walk {
        let Some(ep) = split.episodes.iter().find(|e| &e.id == id) else {
            bail!(
                "split {} has no episode `{id}` (ids look like `{}`)",
                split.name,
                split.episodes.first().map_or("", |e| &e.id)
            );
        };
        let cfg = SimConfig::default();
        let base = std::path::Path::new(&a.split).parent().map(|p| p.to_path_buf()).unwrap_or_default();
        let house = Arc::new(House::new(ep.scene.load(&base)?, &cfg.body));
        let mut env = Env::new(house, cfg, ep.clone())?;
        let mut poses = vec![[env.position().x, env.position().y, env.state().pose.heading]];
        while env.end().is_none() {
            env.step(oracle_action(&env));
            let s = env.state().pose;
            poses.push([s.position.x, s.position.y, s.heading]);
        }
        let m = env.metrics();
        let path = a.poses_out.as_ref().context("--poses-out is required with --oracle-walk")?;
        topvnav_files::write_atomic(path, serde_json::to_string(&poses)?.as_bytes())?;
        println!(
            "oracle walked {id}: success {} spl {:.3} in {} steps ({:.2} m); {} poses written to {}",
            m.success,
            m.spl,
            m.steps,
            m.path_length,
            poses.len(),
            path.display()
        );
        return Ok(());
    }
    let base = std::path::Path::new(&a.split).parent().map(|p| p.to_path_buf()).unwrap_or_default();
    summarise(&split, &base)
}

/// A split of `per_scene` episodes on each scene file of `dir` (sorted by name), the files
/// named relative to `out`'s folder where they lie under it. Prints why a scene or a goal
/// gives no episode; fails only when no scene gives any.
pub(crate) fn split_of_scenes(
    dir: &Path,
    out: &Path,
    goals: &[Category],
    per_scene: usize,
    seed: u64,
    sim: &SimConfig,
) -> Result<Split> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read the folder {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("{} holds no scene files (*.json)", dir.display());
    }
    let name = dir.file_name().map_or("scenes".into(), |n| n.to_string_lossy().into_owned());
    let base = out.parent().map(Path::to_path_buf).unwrap_or_default();
    let base = std::fs::canonicalize(&base).unwrap_or(base);
    let (agent, sensors, rule) = (sim.body, sim.sensors, sim.success);
    let mut episodes = Vec::new();
    let mut unplayable = Vec::new();
    let mut not_scenes = Vec::new();
    for (h, file) in files.iter().enumerate() {
        let text = match topvnav_files::read_text(file, topvnav_files::Kind::Scene) {
            Ok(t) => t,
            Err(e) => {
                eprintln!("skipped {}: {e}", file.display());
                continue;
            }
        };
        if !looks_like_a_scene(&text) {
            not_scenes.push(file.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned()));
            continue;
        }
        let scene = match Scene::from_json(&text, &file.display().to_string()) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("skipped {}: {e}", file.display());
                continue;
            }
        };
        let house = House::new(scene, &agent);
        let (world, grid) = (&house.world, &house.grid);
        // The draws depend on the file's content and the seed, not on its folder or name.
        let mut rng = Rng::derive(seed, &format!("{:016x}", topvnav_core::rng::fnv1a(text.as_bytes())));
        let drawn = match sample_episodes(world, grid, goals, (&rule, &sensors, &agent), per_scene, &mut rng) {
            Ok(d) => d,
            Err(why) => {
                eprintln!("skipped {}: {why}", file.display());
                continue;
            }
        };
        // Why an asked goal the scene has gave no episode: not reachable from the floor the
        // starts are drawn on (the largest navigable area), or not drawn this time.
        let (labels, sizes) = grid.components();
        let main = (1..sizes.len()).max_by_key(|&l| sizes[l]);
        for g in goals {
            if drawn.iter().any(|(_, c, _)| c == g) || !world.scene.objects.iter().any(|o| o.category == *g) {
                continue;
            }
            let region = GoalRegion::new(world, grid, *g, &rule, sensors.camera_height);
            if !main.is_some_and(|m| region.cells().iter().any(|c| labels[grid.index(*c)] == m as u32)) {
                eprintln!(
                    "{}: no {} episode: no {g} is reachable from the largest navigable area",
                    file.display(),
                    g.name()
                );
            }
        }
        let path = std::fs::canonicalize(file).unwrap_or_else(|_| file.clone());
        let scene_path = path.strip_prefix(&base).map(Path::to_path_buf).unwrap_or(path.clone());
        for (k, (start, goal, d)) in drawn.into_iter().enumerate() {
            let episode = Episode {
                id: format!("{name}/{h:03}-{k}"),
                scene: SceneRef::File(scene_path.clone()),
                start,
                goal,
                geodesic_distance: (d * 1000.0).round() / 1000.0,
            };
            // The test `eval` applies, under the same rule: what is written plays.
            match topvnav_sim::playable(&house, sim, &episode) {
                Ok(_) => episodes.push(episode),
                Err(e) => unplayable.push((episode.id.clone(), topvnav_sim::habitat_episodes::playable_reason(&e))),
            }
        }
    }
    if !not_scenes.is_empty() {
        eprintln!(
            "not scenes (JSON without a scene's \"rooms\" and \"walls\", or of another \"format\"), left out: {}",
            not_scenes.join(", ")
        );
    }
    print_left_out(&unplayable);
    if episodes.is_empty() {
        bail!("no scene of {} gave an episode (the reasons above)", dir.display());
    }
    Ok(Split { name, episodes })
}

/// Whether a JSON text is meant as a scene: an object with `rooms` and `walls` whose
/// `format`, if it has one, is a topvnav scene's. (A broken scene is still a scene, and its
/// error is said; other JSON in the folder is listed once as not a scene.)
fn looks_like_a_scene(text: &str) -> bool {
    match serde_json::from_str::<serde_json::Value>(text.strip_prefix('\u{feff}').unwrap_or(text)) {
        Ok(serde_json::Value::Object(o)) => {
            let format_ok = o.get("format").is_none_or(|f| f.as_str().is_some_and(|f| f.starts_with("topvnav-scene/")));
            format_ok && (o.contains_key("rooms") || o.contains_key("walls"))
        }
        Ok(_) => false,
        // Unparseable: a scene file with a typo is more likely than another file gone bad.
        Err(_) => true,
    }
}

/// Histogram bins of start-to-goal geodesic distance, metres.
const BINS: [f64; 8] = [0.0, 1.0, 3.0, 6.0, 9.0, 12.0, 20.0, 30.0];

fn summarise(split: &Split, base: &std::path::Path) -> Result<()> {
    let houses: std::collections::BTreeSet<String> = split.episodes.iter().map(|e| e.scene.to_string()).collect();
    let mut per: BTreeMap<&str, (usize, f64)> = BTreeMap::new();
    for e in &split.episodes {
        let s = per.entry(e.goal.name()).or_default();
        s.0 += 1;
        s.1 += e.geodesic_distance;
    }
    println!("split {}: {} episodes in {} houses", split.name, split.episodes.len(), houses.len());
    println!("{:<18} {:>8} {:>14}", "goal", "episodes", "mean geodesic");
    for (goal, (n, d)) in per {
        println!("{goal:<18} {n:>8} {:>12.2} m", d / n as f64);
    }
    let total = split.episodes.len().max(1) as f64;
    println!("start-to-goal geodesic distance:");
    for (k, lo) in BINS.iter().enumerate() {
        let hi = BINS.get(k + 1).copied().unwrap_or(f64::INFINITY);
        let n = split.episodes.iter().filter(|e| e.geodesic_distance >= *lo && e.geodesic_distance < hi).count();
        let range = if hi.is_finite() { format!("{lo:>4.0}–{hi:<3.0} m") } else { format!("{lo:>4.0}+     m") };
        println!(
            "  {range} {n:>6} {:>5.1}%  {}",
            100.0 * n as f64 / total,
            "#".repeat((60.0 * n as f64 / total).round() as usize)
        );
    }
    // The goal in view during the first full turn (12 turns of 30°), rendered as the agent sees.
    let houses = topvnav_sim::HouseCache::default();
    let cfg = SimConfig::default();
    let seen: Vec<bool> = {
        use rayon::prelude::*;
        split
            .episodes
            .par_iter()
            .map(|ep| -> Result<bool> {
                let house = houses.get(&ep.scene, base, &cfg.body).map_err(anyhow::Error::msg)?;
                let mut env = Env::new(house, cfg, ep.clone())?;
                for _ in 0..12 {
                    if env.goal_seen_at().is_some() {
                        break;
                    }
                    env.step(topvnav_core::Action::TurnLeft);
                }
                Ok(env.goal_seen_at().is_some())
            })
            .collect::<Result<_>>()?
    };
    let n = seen.iter().filter(|s| **s).count();
    println!(
        "goal in view during the first full turn: {n} of {} episodes ({:.1}%)",
        seen.len(),
        100.0 * n as f64 / total
    );
    let ids: Vec<&str> = split.episodes.iter().zip(&seen).filter(|(_, s)| **s).map(|(e, _)| e.id.as_str()).collect();
    if !ids.is_empty() {
        println!("  {}", ids.join(", "));
    }
    Ok(())
}
