//! The built-in splits: sizes, reachability, coverage, determinism.

use std::collections::BTreeSet;
use topvnav_core::category::{HM3D_GOALS, MP3D_GOALS};
use topvnav_sim::{Env, House, SimConfig, Split};

#[test]
fn val_and_val_mp3d_have_their_promised_shape() {
    for (name, goals) in [("val", &HM3D_GOALS[..]), ("val-mp3d", &MP3D_GOALS[..])] {
        let split = Split::named_or_file(name).unwrap();
        assert_eq!(split.episodes.len(), 500, "{name}");
        let scenes: BTreeSet<String> = split.episodes.iter().map(|e| e.scene.to_string()).collect();
        assert!(scenes.len() >= 50, "{name}: {} houses", scenes.len());
        let cats: BTreeSet<_> = split.episodes.iter().map(|e| e.goal).collect();
        assert_eq!(cats.len(), goals.len(), "{name}: categories {cats:?}");
        assert!(split.episodes.iter().all(|e| goals.contains(&e.goal)));
        assert!(split.episodes.iter().all(|e| e.geodesic_distance.is_finite() && e.geodesic_distance >= 1.0));
        let ids: BTreeSet<_> = split.episodes.iter().map(|e| &e.id).collect();
        assert_eq!(ids.len(), 500);
    }
}

#[test]
fn splits_are_deterministic_by_name() {
    let a = Split::named_or_file("val-mini").unwrap();
    let b = Split::named_or_file("val-mini").unwrap();
    assert_eq!(a.to_json(), b.to_json());
    assert_eq!(a.episodes.len(), 30);
}

#[test]
fn every_val_mini_episode_is_playable_and_reachable() {
    let split = Split::named_or_file("val-mini").unwrap();
    let cfg = SimConfig::default();
    for ep in &split.episodes {
        let house = std::sync::Arc::new(House::new(ep.scene.load(std::path::Path::new(".")).unwrap(), &cfg.body));
        let env = Env::new(house, cfg, ep.clone()).unwrap();
        let d = env.metrics().geodesic_distance;
        assert!(d.is_finite(), "{}: unreachable goal", ep.id);
        assert!((d - ep.geodesic_distance).abs() < 1e-3, "{}: {d} vs {}", ep.id, ep.geodesic_distance);
    }
}

#[test]
fn episodes_are_hm3d_like_in_distance_and_never_start_with_the_goal_in_view() {
    use rayon::prelude::*;
    let split = Split::named_or_file("val").unwrap();
    let d: Vec<f64> = split.episodes.iter().map(|e| e.geodesic_distance).collect();
    assert!(d.iter().all(|d| (1.0..=30.0).contains(d)), "every distance within 1–30 m");
    let mid = d.iter().filter(|d| (3.0..12.0).contains(*d)).count() as f64 / d.len() as f64;
    assert!(mid >= 0.7, "{:.0}% between 3 and 12 m", 100.0 * mid);
    // Rendered as the agent sees: the goal in view during the first full turn (12 × 30°) in
    // none of the episodes (the sampler asks the renderer the same question).
    let cfg = SimConfig::default();
    let houses = topvnav_sim::HouseCache::default();
    let seen = split
        .episodes
        .par_iter()
        .filter(|ep| {
            let house = houses.get(&ep.scene, std::path::Path::new("."), &cfg.body).unwrap();
            let mut env = Env::new(house, cfg, (*ep).clone()).unwrap();
            for _ in 0..12 {
                if env.goal_seen_at().is_some() {
                    break;
                }
                env.step(topvnav_core::Action::TurnLeft);
            }
            env.goal_seen_at().is_some()
        })
        .count();
    assert_eq!(seen, 0, "{seen} of {} episodes show the goal at once", split.episodes.len());
}

#[test]
fn the_tuning_split_shares_no_house_with_the_reporting_splits() {
    let houses = |name: &str| -> BTreeSet<String> {
        Split::named_or_file(name).unwrap().episodes.iter().map(|e| e.scene.to_string()).collect()
    };
    let train = houses("train");
    assert!(train.len() >= 100, "{} training houses", train.len());
    for other in ["val", "val-mp3d", "val-mini"] {
        assert!(train.is_disjoint(&houses(other)), "train shares a house with {other}");
    }
}

mod common;

use common::{block, closed_room, p};
use topvnav_core::{Category, Pose, Rng};
use topvnav_sim::episode::{clear_inside_floor, in_sight, sample_episodes, seen_in_first_turn, NoEpisode};
use topvnav_sim::scene::Wall;
use topvnav_sim::{BodyConfig, GoalRegion, NavGrid, SensorConfig, SuccessRule, World};

/// A 10 × 6 m room split at x = 4 by a wall with a 4 cm gap at y = 3 (pieces end at 2.93
/// and 3.07 and reach on by half their 0.1 m thickness), and a toilet behind it (x 6.5–7.5,
/// y 1.9–3.9): through the gap, from (1, 3), a sliver of it about 7 cm wide shows (y
/// 2.964–3.036), between the points of its outline taken every 0.25 m (2.9, 3.15). A door
/// at the wall's north end joins the two sides.
fn gap_world() -> World {
    let mut scene = closed_room(
        &[(0.0, 0.0), (10.0, 0.0), (10.0, 6.0), (0.0, 6.0)],
        vec![block(1, Category::Toilet, (7.0, 2.9), [1.0, 2.0, 0.8])],
    );
    scene.walls.push(Wall { from: p(4.0, 0.0), to: p(4.0, 2.93), thickness: None });
    scene.walls.push(Wall { from: p(4.0, 3.07), to: p(4.0, 6.0), thickness: None });
    scene.doors.push(topvnav_sim::scene::Door { center: p(4.0, 5.4), width: 0.9, height: 2.0 });
    World::new(scene)
}

#[test]
fn a_goal_glimpsed_through_a_gap_is_in_sight_as_the_renderer_sees_it() {
    let world = gap_world();
    let body = BodyConfig::default();
    let grid = NavGrid::build(&world, body.radius, body.height, 0.05);
    let (rule, sensors) = (SuccessRule::default(), SensorConfig::default());
    let region = GoalRegion::new(&world, &grid, Category::Toilet, &rule, sensors.camera_height);
    let step = sensors.hfov_deg.to_radians() / f64::from(sensors.width);
    for (at, seen) in [(p(1.0, 3.0), true), (p(1.0, 1.0), false), (p(1.0, 5.2), false)] {
        assert_eq!(in_sight(&world, &region, at, 2.6, step), seen, "{at:?}");
        // The renderer agrees, facing any way.
        for heading in [0.0, 2.0] {
            assert_eq!(
                seen_in_first_turn(&world, &region, &rule, &sensors, &body, Pose::new(at, heading)),
                seen,
                "{at:?}"
            );
        }
    }
    // Sampled starts never see it, by the renderer's own frames.
    let mut rng = Rng::new(7);
    let drawn = sample_episodes(&world, &grid, &[Category::Toilet], (&rule, &sensors, &body), 30, &mut rng).unwrap();
    assert_eq!(drawn.len(), 30);
    for (pose, _, _) in &drawn {
        assert!(!seen_in_first_turn(&world, &region, &rule, &sensors, &body, *pose), "{pose:?}");
        assert!(!in_sight(&world, &region, pose.position, 2.6, step), "{pose:?}");
    }
}

#[test]
fn starts_keep_the_body_inside_the_floor() {
    // A room whose east wall has a doorway onto nothing (the floor ends at x = 6), the bed
    // behind a wall at x = 3 with a door at its north end.
    let mut scene = closed_room(
        &[(0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0)],
        vec![block(1, Category::Bed, (1.0, 1.0), [1.4, 1.6, 0.5])],
    );
    scene.walls.push(Wall { from: p(3.0, 0.0), to: p(3.0, 4.0), thickness: None });
    scene.doors.push(topvnav_sim::scene::Door { center: p(3.0, 3.4), width: 0.9, height: 2.0 });
    scene.doors.push(topvnav_sim::scene::Door { center: p(6.0, 2.0), width: 1.0, height: 2.0 });
    let world = World::new(scene);
    let body = BodyConfig::default();
    assert!(clear_inside_floor(&world, p(3.0, 2.0), body.radius));
    assert!(!clear_inside_floor(&world, p(5.9, 2.0), body.radius), "the rim crosses x = 6");
    assert!(!clear_inside_floor(&world, p(6.3, 2.0), body.radius), "outside");
    let grid = NavGrid::build(&world, body.radius, body.height, 0.05);
    // The navigable floor reaches into the doorway and past it, where the body is not
    // inside the floor; no start is drawn there.
    let outside = grid.navigable_cells().filter(|c| !clear_inside_floor(&world, grid.center(*c), body.radius)).count();
    assert!(outside > 0, "the scene must have navigable cells off the floor");
    let (rule, sensors) = (SuccessRule::default(), SensorConfig::default());
    let drawn =
        sample_episodes(&world, &grid, &[Category::Bed], (&rule, &sensors, &body), 40, &mut Rng::new(3)).unwrap();
    assert!(drawn.len() >= 30, "{}", drawn.len());
    for (pose, _, _) in drawn {
        assert!(clear_inside_floor(&world, pose.position, body.radius), "{pose:?}");
    }
}

#[test]
fn a_scene_without_episodes_says_what_failed() {
    let body = BodyConfig::default();
    let (rule, sensors) = (SuccessRule::default(), SensorConfig::default());
    let sample = |world: &World, goals: &[Category]| {
        let grid = NavGrid::build(world, body.radius, body.height, 0.05);
        sample_episodes(world, &grid, goals, (&rule, &sensors, &body), 5, &mut Rng::new(1)).unwrap_err()
    };
    // Every fixture reachable, but the room is so small that no start lies 1 m from the
    // toilet by the shortest path: no start, not "no reachable goal".
    let tiny = World::new(closed_room(
        &[(0.0, 0.0), (1.6, 0.0), (1.6, 1.6), (0.0, 1.6)],
        vec![block(1, Category::Toilet, (0.3, 0.3), [0.4, 0.6, 0.4])],
    ));
    let e = sample(&tiny, &[Category::Toilet, Category::Bed]);
    assert_eq!(e, NoEpisode::NoStart(vec![Category::Toilet]));
    assert!(e.to_string().starts_with("no start could be placed for toilet"), "{e}");
    // None of the asked categories: named, only those.
    let e = sample(&tiny, &[Category::Bed, Category::Sofa]);
    assert_eq!(e.to_string(), "none of the asked categories is in it (it has no bed, sofa)");
    // The only toilet sealed in a closet of its own.
    let mut sealed = closed_room(
        &[(0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0)],
        vec![block(1, Category::Toilet, (5.5, 3.5), [0.4, 0.4, 0.4])],
    );
    sealed.walls.push(Wall { from: p(5.0, 3.0), to: p(6.0, 3.0), thickness: None });
    sealed.walls.push(Wall { from: p(5.0, 3.0), to: p(5.0, 4.0), thickness: None });
    assert_eq!(sample(&World::new(sealed), &[Category::Toilet]), NoEpisode::Unreachable(vec![Category::Toilet]));
}

/// SemExp's success rule counts every place within 1 m of the goal, walls or not; the paper's
/// (and habitat's) only the places that see it.
#[test]
fn semexps_goal_region_reaches_through_walls_and_the_papers_does_not() {
    // A toilet against the east side of a wall at x = 4 (its west face at x = 4.3): places at
    // x 3.5–3.95 on the wall's west side are within 1 m of it, behind the wall.
    let mut scene = closed_room(
        &[(0.0, 0.0), (10.0, 0.0), (10.0, 6.0), (0.0, 6.0)],
        vec![block(1, Category::Toilet, (4.7, 2.0), [0.8, 0.8, 0.8])],
    );
    scene.walls.push(Wall { from: p(4.0, 0.0), to: p(4.0, 6.0), thickness: None });
    let world = World::new(scene);
    let body = BodyConfig::default();
    let grid = NavGrid::build(&world, body.radius, body.height, 0.05);
    let region = |rule: SuccessRule| GoalRegion::new(&world, &grid, Category::Toilet, &rule, 0.88);
    let west = |r: &GoalRegion| r.cells().iter().filter(|c| grid.center(**c).x < 4.0).count();
    let (paper, semexp) = (region(SuccessRule::paper()), region(SuccessRule::semexp()));
    assert_eq!(west(&paper), 0, "the paper's region is on the toilet's side of the wall");
    // West of the wall the body's centre stays 0.18 m + 0.05 m from it (x ≤ 3.77), and the
    // toilet's face is at x = 4.3: a 0.47 m-deep band of places within 1 m, 0.8 m of wall
    // long plus the corners' arcs.
    assert!(west(&semexp) > 40, "{} places west of the wall", west(&semexp));
    assert!(semexp.cells().len() > paper.cells().len());
    let s = SuccessRule::semexp();
    assert!(!s.require_visible && !s.line_of_sight && s.view_distance == 1.0 && s.tolerance == 0.0);
}
