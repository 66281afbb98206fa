//! The procedural houses: valid, varied, deterministic, furnished by the priors.

use std::collections::BTreeSet;
use topvnav_core::category::{HM3D_GOALS, MP3D_GOALS};
use topvnav_sim::geom2d::OrientedRect;
use topvnav_sim::procgen::generate_house;
use topvnav_sim::{RoomType, Scene};

#[test]
fn houses_validate_and_round_trip_through_json() {
    for seed in 0..25 {
        let s = generate_house(seed);
        assert!((4..=30).contains(&s.rooms.len()), "seed {seed}: {} rooms", s.rooms.len());
        s.validate().unwrap_or_else(|e| panic!("seed {seed}: {e:?}"));
        let back = Scene::from_json(&s.to_json(), "mem").unwrap();
        assert!(back == s, "seed {seed}: JSON round trip changed the scene");
        assert!(s.rooms.iter().any(|r| r.room_type == RoomType::Bathroom));
        assert!(s.rooms.iter().any(|r| r.room_type == RoomType::Bedroom));
    }
}

#[test]
fn same_seed_same_bytes_and_different_seeds_differ() {
    assert_eq!(generate_house(1234).to_json(), generate_house(1234).to_json());
    assert_ne!(generate_house(1234).to_json(), generate_house(1235).to_json());
}

#[test]
fn some_houses_have_l_shaped_rooms() {
    let l = (0..40).filter(|&s| generate_house(s).rooms.iter().any(|r| r.polygon.len() > 4)).count();
    assert!(l >= 5, "only {l} of 40 houses have a non-rectangular room");
}

#[test]
fn all_goal_categories_appear_and_follow_room_priors() {
    let mut seen = BTreeSet::new();
    let mut toilets_in_bathrooms = 0;
    let mut toilets = 0;
    for seed in 0..60 {
        let s = generate_house(seed);
        for o in &s.objects {
            seen.insert(o.category);
            if o.category == topvnav_core::Category::Toilet {
                toilets += 1;
                if s.rooms[s.room_at(o.boxes[0].center).unwrap()].room_type == RoomType::Bathroom {
                    toilets_in_bathrooms += 1;
                }
            }
        }
    }
    for g in MP3D_GOALS.iter().chain(HM3D_GOALS.iter()) {
        assert!(seen.contains(g), "{g} never generated");
    }
    assert!(toilets > 50);
    assert_eq!(toilets, toilets_in_bathrooms);
}

#[test]
fn objects_do_not_overlap_or_block_doors() {
    for seed in 0..25 {
        let s = generate_house(seed);
        let boxes: Vec<(u32, OrientedRect, f64, f64)> = s
            .objects
            .iter()
            .flat_map(|o| {
                o.boxes.iter().map(move |b| {
                    let (z0, z1) = b.z_range();
                    (o.id, b.footprint(), z0, z1)
                })
            })
            .collect();
        for (i, a) in boxes.iter().enumerate() {
            for b in &boxes[i + 1..] {
                if a.0 != b.0 && a.2 < b.3 - 1e-6 && b.2 < a.3 - 1e-6 {
                    assert!(!a.1.overlaps(&b.1), "seed {seed}: objects {} and {} overlap", a.0, b.0);
                }
            }
            for d in &s.doors {
                // Nothing low stands within 0.6 m of a door's centre.
                assert!(a.2 >= 2.0 || a.1.distance(d.center) > 0.6, "seed {seed}: object {} blocks a door", a.0);
            }
        }
    }
}

#[test]
fn layouts_have_real_homes_corridors_closets_open_plans_narrow_doors_and_sizes() {
    let houses: Vec<Scene> = (0..120).map(|s| generate_house(20_000 + s)).collect();
    let rooms_of_door = |s: &Scene, d: &topvnav_sim::scene::Door| -> Vec<usize> {
        let w = &s.walls[s.wall_of_door(d).unwrap()];
        let n = (w.to - w.from).perp() * (1.0 / w.length());
        [d.center + n * 0.3, d.center - n * 0.3].iter().filter_map(|&p| s.room_at(p)).collect()
    };
    // Sizes like HM3D's homes (5–30 rooms): most small, a quarter large.
    let large = houses.iter().filter(|s| s.rooms.len() >= 14).count();
    assert!((15..=60).contains(&large), "{large} of 120 houses have 14 rooms or more");
    assert!(houses.iter().any(|s| s.rooms.len() >= 20));
    // Corridors that several rooms open onto.
    let corridors = houses
        .iter()
        .filter(|s| {
            s.rooms.iter().enumerate().any(|(ri, r)| {
                r.room_type == RoomType::Hallway
                    && s.doors.iter().filter(|d| rooms_of_door(s, d).contains(&ri)).count() >= 4
            })
        })
        .count();
    assert!(corridors >= 15, "{corridors} of 120 houses have a hallway with 4 doors or more");
    // Closets, each with one narrow door, into a bedroom.
    let mut closets = 0;
    for s in &houses {
        for (ri, _) in s.rooms.iter().enumerate().filter(|(_, r)| r.room_type == RoomType::Closet) {
            closets += 1;
            let doors: Vec<&topvnav_sim::scene::Door> =
                s.doors.iter().filter(|d| rooms_of_door(s, d).contains(&ri)).collect();
            assert_eq!(doors.len(), 1, "{}: closet {ri} has {} doors", s.name, doors.len());
            assert!((0.7..=0.8 + 1e-9).contains(&doors[0].width), "{}: closet door {}", s.name, doors[0].width);
            let other = rooms_of_door(s, doors[0]).into_iter().find(|&o| o != ri).unwrap();
            assert_eq!(s.rooms[other].room_type, RoomType::Bedroom, "{}: closet {ri} opens elsewhere", s.name);
        }
    }
    assert!(closets >= 30, "{closets} closets in 120 houses");
    // Interior doors as narrow as real ones.
    let widths: Vec<f64> = houses.iter().flat_map(|s| s.doors.iter().map(|d| d.width)).collect();
    assert!(widths.iter().all(|w| (0.7 - 1e-9..=0.95 + 1e-9).contains(w)), "a door outside 0.7–0.95 m");
    let narrow = widths.iter().filter(|&&w| w <= 0.8 + 1e-9).count() as f64 / widths.len() as f64;
    assert!(narrow >= 0.3, "{:.0}% of doors are 0.8 m or narrower", 100.0 * narrow);
    // Open plans: a living room, kitchen or dining room meeting another with no wall between.
    let social = |t: RoomType| matches!(t, RoomType::LivingRoom | RoomType::Kitchen | RoomType::DiningRoom);
    let open = houses
        .iter()
        .filter(|s| {
            let world = topvnav_sim::World::new((*s).clone());
            s.rooms.iter().enumerate().any(|(a, ra)| {
                s.rooms.iter().enumerate().skip(a + 1).any(|(_, rb)| {
                    social(ra.room_type)
                        && social(rb.room_type)
                        && ra.room_type != rb.room_type
                        && shared_edge_without_wall(&world, &ra.polygon, &rb.polygon)
                })
            })
        })
        .count();
    assert!(open >= 20, "{open} of 120 houses have an open-plan area");
}

/// Whether two room outlines share an edge of at least 1 m across which, at its middle, no wall
/// stands.
fn shared_edge_without_wall(
    world: &topvnav_sim::World,
    a: &[topvnav_core::WorldPoint],
    b: &[topvnav_core::WorldPoint],
) -> bool {
    let edges = |p: &[topvnav_core::WorldPoint]| (0..p.len()).map(|i| (p[i], p[(i + 1) % p.len()])).collect::<Vec<_>>();
    edges(a).iter().any(|&(a0, a1)| {
        edges(b).iter().any(|&(b0, b1)| {
            // Opposite directions along one line (both outlines are counter-clockwise).
            let d = a1 - a0;
            let len = d.norm();
            if len < 1e-9 || (b1 - b0).cross(d).abs() > 1e-9 || d.cross(b0 - a0).abs() > 1e-9 {
                return false;
            }
            let u = d * (1.0 / len);
            let (t0, t1) = ((b0 - a0).dot(u), (b1 - a0).dot(u));
            let (lo, hi) = (t0.min(t1).max(0.0), t0.max(t1).min(len));
            if hi - lo < 1.0 {
                return false;
            }
            let mid = a0 + u * ((lo + hi) / 2.0);
            let n = u.perp() * 0.3;
            !world.wall_between(mid + n, mid - n, 1.0)
        })
    })
}
