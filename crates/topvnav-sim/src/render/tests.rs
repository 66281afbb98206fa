//! The tilted camera's direction bins against a BVH walk per ray.

use super::*;
use topvnav_core::{Pose, Rng};

/// The nearest prism hit of one ray by walking the BVH for that ray alone: what a tilted
/// camera did per pixel before the direction bins.
fn walk(world: &World, o: WorldPoint, h: f64, dir: [f64; 3], best: &mut Hit) {
    let d2 = WorldPoint::new(dir[0], dir[1]);
    world.ray_prisms(o, d2, best.s.min(FAR), |pi, s_max| {
        let pr = &world.prisms[pi];
        if let Some((s_in, s_out, n_in)) = pr.rect.ray_interval(o, d2) {
            if let Some((s, normal)) = hit_prism(pr.z0, pr.z1, s_in, s_out, n_in, h, dir[2]) {
                if s < best.s {
                    *best = Hit { s, normal, what: surface_hit(pr.surface) };
                    return s;
                }
            }
        }
        s_max
    });
}

#[test]
fn binned_tilted_rays_hit_exactly_what_a_walk_per_ray_hits() {
    let sensors = SensorConfig::default();
    let k = sensors.intrinsics();
    let (mut rays, mut hits_objects) = (0usize, 0usize);
    for seed in 0..6u64 {
        let world = World::new(crate::procgen::generate_house(30_000 + seed));
        let mut rng = Rng::derive(seed, "tilted poses");
        for _ in 0..8 {
            // A pose in a random room, any heading, pitch ±30° or ±60°. (At the agent's 30°
            // headings about 1 ray in 20,000 meets two wall pieces at one distance, and the
            // walk, pruned by the BVH's box test, keeps a hit one or two ulps farther than
            // the bins' hit on the same surface.)
            let room = &world.scene.rooms[rng.below(world.scene.rooms.len())];
            let c = crate::geom2d::polygon_centroid(&room.polygon);
            let pitch = [30f64, -30.0, 60.0, -60.0][rng.below(4)].to_radians();
            let camera = CameraPose {
                pose: Pose::new(c, rng.range(0.0, std::f64::consts::TAU)),
                height: sensors.camera_height,
                pitch,
            };
            let basis = Basis::new(&camera);
            let bins = DirectionBins::new(&world, c);
            // Every 7th pixel of every 5th row: 4,400 rays a pose.
            for v in (0..k.height).step_by(5) {
                for u in (0..k.width).step_by(7) {
                    let (a, b) = k.ray(u, v);
                    let dir = basis.ray(a, b);
                    let start = floor_or_ceiling(camera.height, dir[2], world.scene.wall_height);
                    let (mut fast, mut slow) = (start, start);
                    bins.trace(&world, camera.height, dir, &mut fast);
                    walk(&world, c, camera.height, dir, &mut slow);
                    assert_eq!(fast.s, slow.s, "seed {seed} pixel ({u}, {v}) pitch {pitch}");
                    assert_eq!(fast.what, slow.what, "seed {seed} pixel ({u}, {v})");
                    assert_eq!(fast.normal, slow.normal);
                    rays += 1;
                    hits_objects += usize::from(matches!(fast.what, Hit3::Object(_)));
                }
            }
        }
    }
    assert!(rays > 200_000 && hits_objects > 5_000, "{rays} rays, {hits_objects} on objects");
}

#[test]
fn rendering_some_columns_draws_exactly_those_of_the_full_frame() {
    let sensors = SensorConfig::default();
    let w = sensors.width as usize;
    let world = World::new(crate::procgen::generate_house(30_101));
    let c = crate::geom2d::polygon_centroid(&world.scene.rooms[0].polygon);
    let camera = CameraPose { pose: Pose::new(c, 0.7), height: sensors.camera_height, pitch: 0.0 };
    let full = render(&world, &camera, &sensors);
    // The columns looking north of east (a floor-plane direction with y > 0.3).
    let keep = |d: WorldPoint| d.y > 0.3;
    let part = render_columns(&world, &camera, &sensors, &keep);
    let mut drawn = 0;
    for i in 0..full.semantic.ids.len() {
        let u = i % w;
        let a = sensors.intrinsics().ray(u as u32, 0).0;
        let kept = {
            let basis = Basis::new(&camera);
            let d = basis.ray(a, 0.0);
            keep(WorldPoint::new(d[0], d[1]))
        };
        if kept {
            drawn += 1;
            assert_eq!(part.semantic.ids[i], full.semantic.ids[i], "pixel {i}");
            assert_eq!(part.depth.data[i], full.depth.data[i], "pixel {i}");
        } else {
            assert_eq!((part.semantic.ids[i], part.depth.data[i]), (0, 0.0), "pixel {i} is not drawn");
        }
    }
    assert!(drawn > 0 && drawn < full.semantic.ids.len(), "{drawn}");
}

/// No pixel sees past a wall that the floor-plane ray test ([`World::wall_distance`], which
/// the episode sampler's sight check uses) says stands across the whole height the ray
/// passes through: the camera and the sampler agree on what a wall hides. Poses on a 5 cm
/// grid at the agent's 30° headings, where rays run along wall faces and past door jambs.
#[test]
fn no_pixel_sees_past_a_wall_the_ray_test_says_blocks() {
    let sensors = SensorConfig { colour: false, min_depth: 0.0, max_depth: FAR as f32, ..SensorConfig::default() };
    let k = sensors.intrinsics();
    let (mut rays, mut stopped) = (0usize, 0usize);
    for seed in 0..8u64 {
        let world = World::new(crate::procgen::generate_house(30_000 + seed));
        let mut rng = Rng::derive(seed, "grid poses");
        for _ in 0..12 {
            let room = &world.scene.rooms[rng.below(world.scene.rooms.len())];
            let c0 = crate::geom2d::polygon_centroid(&room.polygon);
            let grid = |x: f64| (x * 20.0).round() / 20.0;
            let c = WorldPoint::new(grid(c0.x + rng.range(-2.0, 2.0)), grid(c0.y + rng.range(-2.0, 2.0)));
            if world.room_index_at(c).is_none() {
                continue;
            }
            let heading = (rng.below(12) as f64 * 30.0).to_radians();
            let camera = CameraPose { pose: Pose::new(c, heading), height: sensors.camera_height, pitch: 0.0 };
            let frame = render(&world, &camera, &sensors);
            let basis = Basis::new(&camera);
            for v in (0..k.height).step_by(4) {
                for u in 0..k.width {
                    let (a, b) = k.ray(u, v);
                    let dir = basis.ray(a, b);
                    let n = dir[0].hypot(dir[1]);
                    let unit = WorldPoint::new(dir[0] / n, dir[1] / n);
                    let depth = f64::from(frame.depth.get(u, v));
                    let z = camera.height + depth * dir[2];
                    let (z0, z1) = (z.min(camera.height) + 1e-6, z.max(camera.height) - 1e-6);
                    let wall = world.wall_distance(c, unit, FAR, (z0, z1.max(z0)));
                    // A camera closer than 25 cm to a wall stands in it (no agent does).
                    if wall < 0.25 || depth >= FAR - 1.0 {
                        continue;
                    }
                    rays += 1;
                    stopped += usize::from(wall < FAR);
                    assert!(
                        depth * n <= wall + 1e-3,
                        "house {seed} at ({:.2}, {:.2}) heading {heading:.3} pixel ({u}, {v}): drawn {:.3} m away, a wall at {wall:.3} m",
                        c.x,
                        c.y,
                        depth * n
                    );
                }
            }
        }
    }
    assert!(rays > 500_000 && stopped > rays / 4, "{rays} rays, {stopped} with a wall across");
}
