//! `topvnav render`: images of a scene from given poses.

use crate::images::{save_depth, save_rgb, save_semantic};
use anyhow::{bail, Context, Result};
use clap::Args;
use std::path::PathBuf;
use topvnav_core::{Pose, WorldPoint};
use topvnav_sim::dynamics::AgentState;
use topvnav_sim::env::observe;
use topvnav_sim::plan::{draw_plan, PlanMarks};
use topvnav_sim::procgen::generate_house;
use topvnav_sim::{NavGrid, Scene, SensorConfig, World};

/// Render RGB, depth (colour-mapped and raw 16-bit millimetres) and semantic PNGs from
/// one or more poses, plus `plan.png`, the ground-truth top-down plan with the poses.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// A built-in house by seed (the houses of the built-in splits are `seed:N` in their files).
    #[arg(long, conflicts_with = "scene")]
    seed: Option<u64>,
    /// A scene file (see docs/scene-format.md).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// One pose: x y heading (metres, metres, radians counter-clockwise from east).
    #[arg(long, num_args = 3, value_names = ["X", "Y", "HEADING"], allow_negative_numbers = true, conflicts_with = "poses")]
    pose: Option<Vec<f64>>,
    /// A JSON file of poses, `[[x, y, heading], ...]` (as written by `topvnav episodes --oracle-walk`).
    #[arg(long)]
    poses: Option<PathBuf>,
    /// Camera tilt in degrees (positive looks up; the agent can reach ±60 in 30° steps).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pitch: f64,
    /// Output folder.
    #[arg(long, default_value = "out/render")]
    out: PathBuf,
    /// Also write the scene as JSON here (handy to turn a generated house into an editable file).
    #[arg(long)]
    write_scene: Option<PathBuf>,
    /// Also write `NNN.detections.png` per pose: the ground-truth detector's detections
    /// (left) beside the simulated detector's with its default rates (right; green: right
    /// label, orange: a look-alike's label, red: a false box), as docs/detector-model.md shows.
    #[arg(long)]
    detections: bool,
    /// The simulated detector's seed for `--detections`.
    #[arg(long, default_value_t = 0)]
    detector_seed: u64,
}

pub fn run(a: RenderArgs) -> Result<()> {
    if !(a.pitch.is_finite() && a.pitch.abs() <= 90.0) {
        bail!("--pitch {}: give degrees from -90 to 90", a.pitch);
    }
    if let Some(p) = &a.pose {
        let max = topvnav_sim::episode::MAX_COORDINATE;
        if !p.iter().all(|v| v.is_finite()) || p[0].abs() > max || p[1].abs() > max || p[2].abs() > 100.0 {
            bail!("--pose {} {} {}: give finite metres within ±{max} and a heading in radians", p[0], p[1], p[2]);
        }
    }
    if let (Some(out), Some(scene)) = (&a.write_scene, &a.scene) {
        topvnav_files::refuse_input(out, &[scene])?;
    }
    let scene = match (&a.scene, a.seed) {
        (Some(path), _) => Scene::load(path)?,
        (None, Some(seed)) => generate_house(seed),
        (None, None) => bail!("give a house: --seed N or --scene FILE"),
    };
    if let Some(path) = &a.write_scene {
        topvnav_files::write_atomic(path, scene.to_json().as_bytes())?;
    }
    let world = World::new(scene);
    let poses: Vec<Pose> = if let Some(p) = &a.pose {
        vec![Pose::new(WorldPoint::new(p[0], p[1]), p[2])]
    } else if let Some(path) = &a.poses {
        let text = topvnav_files::read_text(path, topvnav_files::Kind::Poses)?;
        let raw: Vec<[f64; 3]> = serde_json::from_str(&text)
            .with_context(|| format!("{}: expected a JSON list of [x, y, heading] triples", path.display()))?;
        let max = topvnav_sim::episode::MAX_COORDINATE;
        if let Some(i) = raw.iter().position(|p| {
            !p.iter().all(|v| v.is_finite()) || p[0].abs() > max || p[1].abs() > max || p[2].abs() > 100.0
        }) {
            bail!("{}: pose {i}: poses must be finite metres within ±{max} and headings in radians", path.display());
        }
        raw.iter().map(|p| Pose::new(WorldPoint::new(p[0], p[1]), p[2])).collect()
    } else {
        vec![default_pose(&world)?]
    };
    std::fs::create_dir_all(&a.out).with_context(|| format!("cannot create {}", a.out.display()))?;
    let sensors = SensorConfig::default();
    for (i, pose) in poses.iter().enumerate() {
        let state = AgentState { pose: *pose, pitch: a.pitch.to_radians() };
        let obs = observe(&world, &sensors, &state);
        let stem = a.out.join(format!("{i:03}"));
        save_rgb(&obs.rgb, &stem.with_extension("rgb.png"))?;
        save_depth(&obs.depth, &stem.with_extension("depth.png"), &stem.with_extension("depth-mm.png"))?;
        if let Some(sem) = &obs.semantic {
            save_semantic(sem, &stem.with_extension("semantic.png"))?;
        }
        if a.detections {
            save_rgb(&detections_picture(&obs, a.detector_seed)?, &stem.with_extension("detections.png"))?;
        }
    }
    let marks = PlanMarks {
        start: poses.first().copied(),
        goal: None,
        trajectory: if poses.len() > 1 { poses.iter().map(|p| p.position).collect() } else { vec![] },
    };
    let (plan, _) = draw_plan(&world, 60.0, &marks);
    save_rgb(&plan.image, &a.out.join("plan.png"))?;
    println!("wrote {} view(s) and plan.png to {}", poses.len(), a.out.display());
    Ok(())
}

/// The frame twice, side by side: the ground-truth detector's detections on the left, the
/// simulated detector's on the right, each mask tinted, boxed and labelled with its
/// category and score.
fn detections_picture(obs: &topvnav_core::Observation, seed: u64) -> Result<topvnav_core::RgbImage> {
    use topvnav_core::perception::detection::{Detector, GroundTruthDetector};
    use topvnav_core::prompting::canvas::{Canvas, LabelStyle};
    use topvnav_sim::detector::Truth;
    let truth = GroundTruthDetector::default().detect(obs, &[])?;
    let mut sim =
        topvnav_sim::SimulatedDetector::new(topvnav_sim::SimulatedDetectorConfig { seed, ..Default::default() });
    sim.begin_episode("render");
    let simulated = sim.detect_explained(obs, &[])?;
    let (w, h) = (obs.rgb.width, obs.rgb.height);
    let gap = 8u32;
    let mut c = Canvas::new(2 * w + gap, h, [255, 255, 255]);
    for half in 0..2 {
        for v in 0..h {
            for u in 0..w {
                let i = ((v * w + u) * 3) as usize;
                let px = [obs.rgb.data[i], obs.rgb.data[i + 1], obs.rgb.data[i + 2]];
                c.put(i64::from(half * (w + gap) + u), i64::from(v), px);
            }
        }
    }
    let draw = |c: &mut Canvas, x0: u32, d: &topvnav_core::perception::detection::Detection, colour: [u8; 3]| {
        for i in d.pixels(w) {
            c.blend(i64::from(x0 + i % w), i64::from(i / w), colour, 0.35);
        }
        let [u0, v0, u1, v1] = d.bbox;
        let (x, y) = (f64::from(x0 + u0), f64::from(v0));
        c.stroke_rect(x, y, f64::from(x0 + u1), f64::from(v1), 2.0, colour);
        let style = LabelStyle { px: 13.0, text: [0, 0, 0], background: colour, border: colour, padding: 2.0 };
        c.label(x, (y - 18.0).max(0.0), &format!("{} {:.2}", d.category.name(), d.score), &style);
    };
    for d in &truth {
        draw(&mut c, 0, d, [90, 200, 90]);
    }
    for (d, t) in &simulated {
        let colour = match t {
            Truth::Right(_) => [90, 200, 90],
            Truth::Confused(_) => [255, 160, 40],
            Truth::Hallucinated => [230, 60, 60],
        };
        draw(&mut c, w + gap, d, colour);
    }
    Ok(c.image)
}

/// A navigable pose in the largest room, facing its longer axis.
fn default_pose(world: &World) -> Result<Pose> {
    let grid = NavGrid::build(world, 0.18, 0.88, 0.05);
    let room = world
        .scene
        .rooms
        .iter()
        .max_by(|a, b| {
            let area = |r: &topvnav_sim::scene::Room| topvnav_sim::geom2d::signed_area2(&r.polygon).abs();
            area(a).total_cmp(&area(b))
        })
        .context("the scene has no rooms")?;
    let c = topvnav_sim::geom2d::polygon_centroid(&room.polygon);
    let cell = grid.nearest_navigable(c, 5.0).context("no navigable floor near the largest room's centre")?;
    Ok(Pose::new(grid.center(cell), 0.0))
}
