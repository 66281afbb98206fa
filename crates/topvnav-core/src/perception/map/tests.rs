//! The row-major map update against the column-by-column pass it replaced, on frames where
//! the order of the marks matters: random depths (lines of sight of early columns crossing
//! cells that later columns see as obstacles), a pitched camera, strides 1 to 4, and maps
//! that already hold obstacles and collision marks.

use super::*;
use crate::geometry::Pose;
use crate::perception::observation::{CameraPose, DepthImage, Intrinsics, Observation, RgbImage};
use crate::rng::Rng;

/// The map update as it was first written: column by column, each column's points marked
/// (obstacles at once), then its line of sight.
fn integrate_column_by_column(map: &mut TopViewMap, obs: &Observation) {
    let cfg = map.config;
    let cam = &obs.camera;
    let k = &obs.intrinsics;
    let depth = &obs.depth;
    let o = cam.pose.position;
    let stride = cfg.stride.max(1);
    let (fl, (sp, cp)) = (k.focal(), cam.pitch.sin_cos());
    let f = cam.pose.forward();
    let right = WorldPoint::new(f.y, -f.x);
    let (w, h) = (depth.width, depth.height);
    let mut u = stride / 2;
    while u < w {
        let a = (f64::from(u) + 0.5 - f64::from(w) / 2.0) / fl;
        let mut nearest_obstacle = f64::INFINITY;
        let mut farthest_floor: f64 = 0.0;
        let mut any_hit = false;
        let mut v = stride / 2;
        while v < h {
            let b = (f64::from(v) + 0.5 - f64::from(h) / 2.0) / fl;
            let (along, rise) = (cp + b * sp, sp - b * cp);
            let d = f64::from(depth.get(u, v));
            let (near, far) = depth.surface_range();
            if d > near && d < far {
                any_hit = true;
                let z = cam.height + d * rise;
                let p = o + f * (d * along) + right * (d * a);
                let q = p - o;
                let horizontal2 = q.x * q.x + q.y * q.y;
                if let Some(c) = map.geometry.cell_of(p) {
                    if z < cfg.floor_height {
                        map.mark(c, cell_flags::EXPLORED | cell_flags::FREE);
                        farthest_floor = farthest_floor.max(horizontal2);
                    } else if z < cfg.obstacle_height {
                        map.mark(c, cell_flags::EXPLORED | cell_flags::OBSTACLE);
                        nearest_obstacle = nearest_obstacle.min(horizontal2);
                    } else {
                        map.mark(c, cell_flags::EXPLORED);
                    }
                }
            }
            v += stride;
        }
        let reach = if nearest_obstacle.is_finite() {
            nearest_obstacle.sqrt() - 1.5 * map.geometry.cell_size()
        } else if any_hit {
            farthest_floor.sqrt()
        } else {
            0.0
        };
        if reach > 0.0 {
            let dir = f * 1.0 + right * a;
            let dir = dir * (1.0 / dir.norm());
            mark_free_ray(map, o, dir, reach);
        }
        u += stride;
    }
    map.mark_footprint(o, cfg.footprint_radius);
}

/// The line of sight as first written: half-cell steps, each cell marked through
/// [`TopViewMap::mark`], stopping at the first obstacle.
fn mark_free_ray(map: &mut TopViewMap, o: WorldPoint, dir: WorldPoint, reach: f64) {
    let step = map.geometry.cell_size() * 0.5;
    let mut last = None;
    for i in 0..=(reach / step) as usize {
        if let Some(c) = map.geometry.cell_of(o + dir * (i as f64 * step)) {
            if last == Some(c) {
                continue;
            }
            last = Some(c);
            if map.is_obstacle(c) {
                break;
            }
            map.mark(c, cell_flags::EXPLORED | cell_flags::FREE);
        }
    }
}

/// A frame of random depths: a fifth of the pixels without a return (0 or beyond range),
/// the rest between 0.3 m and 4.9 m, seen from a random pose and pitch.
fn random_frame(rng: &mut Rng, k: Intrinsics) -> Observation<'static> {
    let data: Vec<f32> = (0..k.width * k.height)
        .map(|_| match rng.below(10) {
            0 => 0.0,
            1 => 5.0,
            _ => rng.range(0.3, 4.9) as f32,
        })
        .collect();
    let pose = Pose::new(WorldPoint::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0)), rng.range(-3.2, 3.2));
    let pitch = [0.0, 0.0, -0.52, 0.52, rng.range(-0.6, 0.6)][rng.below(5)];
    Observation {
        rgb: RgbImage::new(0, 0),
        depth: DepthImage { width: k.width, height: k.height, data: data.into(), min: 0.0, max: 5.0 },
        semantic: None,
        camera: CameraPose { pose, height: 0.88, pitch },
        intrinsics: k,
    }
}

#[test]
fn the_row_major_update_marks_exactly_the_cells_the_column_pass_marks() {
    let mut rng = Rng::new(7);
    let small = Intrinsics { width: 96, height: 72, hfov: 79f64.to_radians() };
    for trial in 0..24 {
        let stride = 1 + trial % 4;
        let config = MapConfig { size: 240, stride, ..MapConfig::default() };
        let mut map = TopViewMap::new(config, WorldPoint::new(0.0, 0.0));
        // Collision marks and earlier obstacles already on the map.
        for _ in 0..40 {
            let c = Cell::new(rng.below(240) as i32, rng.below(240) as i32);
            map.mark(
                c,
                if rng.chance(0.5) { cell_flags::BLOCKED } else { cell_flags::OBSTACLE | cell_flags::EXPLORED },
            );
        }
        let mut reference = map.clone();
        for _ in 0..3 {
            let obs = random_frame(&mut rng, small);
            map.integrate(&obs);
            integrate_column_by_column(&mut reference, &obs);
            assert!(map == reference, "trial {trial} (stride {stride}): the maps differ");
        }
        let explored = map.raw().iter().filter(|f| **f & cell_flags::EXPLORED != 0).count();
        let obstacles = map.raw().iter().filter(|f| **f & cell_flags::OBSTACLE != 0).count();
        assert!(explored > 500 && obstacles > 100, "trial {trial}: {explored} explored, {obstacles} obstacles");
    }
}

#[test]
fn a_full_resolution_frame_gives_the_column_pass_map() {
    let mut rng = Rng::new(11);
    let obs = random_frame(&mut rng, Intrinsics::habitat_objectnav());
    let config = MapConfig { stride: 1, ..MapConfig::default() };
    let mut map = TopViewMap::new(config, WorldPoint::new(0.0, 0.0));
    let mut reference = map.clone();
    map.integrate(&obs);
    integrate_column_by_column(&mut reference, &obs);
    assert!(map == reference);
    assert_eq!(map.explored_cell_bounds(), reference.explored_cell_bounds());
}

/// A level camera 0.88 m up looking at a wall (every pixel at `d` metres) of a sensor whose
/// range ends at `max`.
fn facing(d: f32, max: f32) -> Observation<'static> {
    let k = Intrinsics { width: 64, height: 48, hfov: 79f64.to_radians() };
    Observation {
        rgb: RgbImage::new(0, 0),
        depth: DepthImage { width: 64, height: 48, data: vec![d; 64 * 48].into(), min: 0.5, max },
        semantic: None,
        camera: CameraPose { pose: Pose::new(WorldPoint::new(0.0, 0.0), 0.0), height: 0.88, pitch: 0.0 },
        intrinsics: k,
    }
}

#[test]
fn a_sensors_own_range_decides_what_no_return_is() {
    let count = |m: &TopViewMap, flag: u8| m.raw().iter().filter(|f| **f & flag != 0).count();
    let fresh = || TopViewMap::new(MapConfig { size: 200, ..MapConfig::default() }, WorldPoint::new(0.0, 0.0));
    // A 3 m sensor that saw nothing reads 3.0 everywhere: no obstacle, and nothing explored
    // beyond the agent's own footprint.
    let mut empty = fresh();
    empty.integrate(&facing(3.0, 3.0));
    let footprint = {
        let mut m = fresh();
        m.mark_footprint(WorldPoint::new(0.0, 0.0), MapConfig::default().footprint_radius);
        count(&m, cell_flags::EXPLORED)
    };
    assert_eq!(count(&empty, cell_flags::OBSTACLE), 0, "no-return pixels of a 3 m sensor made walls");
    assert_eq!(count(&empty, cell_flags::EXPLORED), footprint);
    // The same 3.0 m from a 5 m sensor is a wall 3 m ahead: each of the 16 columns read (64
    // pixels at stride 4, 0.3 m apart at that range) marks its own obstacle cell, and every
    // obstacle cell lies at x = 3.0 m.
    let mut wall = fresh();
    wall.integrate(&facing(3.0, 5.0));
    assert!(count(&wall, cell_flags::OBSTACLE) >= 16, "{}", count(&wall, cell_flags::OBSTACLE));
    let g = wall.geometry;
    for (i, f) in wall.raw().iter().enumerate() {
        if f & cell_flags::OBSTACLE != 0 {
            let x = g.center(g.cell_at(i)).x;
            assert!((2.9..3.1).contains(&x), "an obstacle cell at x = {x}");
        }
    }
    // Just inside the 3 m sensor's range (2.98 m < 3.0 − 0.01) is a surface again.
    let mut near = fresh();
    near.integrate(&facing(2.98, 3.0));
    assert!(count(&near, cell_flags::OBSTACLE) >= 16, "{}", count(&near, cell_flags::OBSTACLE));
}

/// A frame as habitat-lab hands it over: habitat-sim renders 0 where a ray hit no mesh (a
/// hole in a scan, a window), habitat-lab clips it up to `min_depth` (0.5 m) and normalises;
/// such pixels are no return, not a surface half a metre ahead.
#[test]
fn habitat_sims_holes_clipped_to_min_depth_mark_nothing() {
    use crate::habitat::DepthEncoding;
    let count = |m: &TopViewMap, flag: u8| m.raw().iter().filter(|f| **f & flag != 0).count();
    let fresh = || TopViewMap::new(MapConfig { size: 200, ..MapConfig::default() }, WorldPoint::new(0.0, 0.0));
    let (w, h, min, max) = (64usize, 48usize, 0.5f32, 5.0f32);
    // Left half holes (0), right half a wall 2.0 m ahead, as habitat-sim renders them.
    let raw: Vec<f32> = (0..w * h).map(|i| if i % w < w / 2 { 0.0 } else { 2.0 }).collect();
    for encoding in [DepthEncoding::Normalized, DepthEncoding::Metres] {
        let mut sensor = raw.clone();
        encoding.encode_clipped(&mut sensor, min, max);
        let metres = encoding.decode_all(&sensor, min, max);
        assert_eq!(metres[0], min, "{encoding:?}: a hole reaches the agent at min_depth");
        let mut obs = facing(2.0, max);
        obs.depth = DepthImage { width: w as u32, height: h as u32, data: metres.into(), min, max };
        let mut map = fresh();
        map.integrate(&obs);
        let g = map.geometry;
        let obstacles: Vec<WorldPoint> = map
            .raw()
            .iter()
            .enumerate()
            .filter(|(_, f)| **f & cell_flags::OBSTACLE != 0)
            .map(|(i, _)| g.center(g.cell_at(i)))
            .collect();
        // The wall's 8 columns (stride 4 over the right half) mark it; the holes mark none.
        assert!(obstacles.len() >= 8, "{encoding:?}: {} obstacle cells", obstacles.len());
        for p in &obstacles {
            assert!((1.9..2.1).contains(&p.x), "{encoding:?}: an obstacle at x = {} (a hole read as a wall)", p.x);
            assert!(p.y <= 0.05, "{encoding:?}: an obstacle on the holes' side (y = {})", p.y);
        }
        // A frame of nothing but holes explores the footprint alone.
        let mut empty = fresh();
        let mut holes = vec![0.0f32; w * h];
        encoding.encode_clipped(&mut holes, min, max);
        obs.depth.data = encoding.decode_all(&holes, min, max).into();
        empty.integrate(&obs);
        assert_eq!(count(&empty, cell_flags::OBSTACLE), 0, "{encoding:?}");
    }
}
