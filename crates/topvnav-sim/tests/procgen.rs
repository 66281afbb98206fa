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
        assert!((4..=12).contains(&s.rooms.len()), "seed {seed}: {} rooms", s.rooms.len());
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
