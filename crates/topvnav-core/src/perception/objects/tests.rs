use super::*;
use crate::geometry::Pose;
use crate::perception::observation::{CameraPose, DepthImage, Intrinsics, RgbImage};

/// A level camera at the origin facing east whose every pixel reads `depth`.
fn frame(depth: f32) -> Observation<'static> {
    let k = Intrinsics { width: 64, height: 48, hfov: 79f64.to_radians() };
    Observation {
        rgb: RgbImage::new(k.width, k.height),
        depth: DepthImage { width: 64, height: 48, data: vec![depth; 64 * 48].into(), min: 0.5, max: 5.0 },
        semantic: None,
        camera: CameraPose { pose: Pose::new(WorldPoint::new(0.0, 0.0), 0.0), height: 0.88, pitch: 0.0 },
        intrinsics: k,
    }
}

/// A toilet seen once, 1.5 m straight ahead.
fn seen_once() -> ObjectMap {
    let mut o = ObjectInstance::at_point(1, Category::Toilet, WorldPoint::new(1.5, 0.0));
    o.observations = 1;
    ObjectMap { instances: vec![o], made: 1 }
}

#[test]
fn a_goal_the_frames_should_show_and_do_not_is_forgotten_after_three_misses() {
    let check = MissRule { forget_misses: 3, miss_range: 2.5, forget_below: 3 };
    let mut map = seen_once();
    let obs = frame(3.0);
    // Nothing in front (the centre row reads 3 m, beyond it): two misses keep it...
    for _ in 0..2 {
        assert!(map.note_misses(&obs, &obs.camera, &[], Category::Toilet, &check).is_empty());
    }
    assert_eq!(map.instances[0].misses, 2);
    // ...the third forgets it (3 misses, more than its 1 sighting).
    assert_eq!(map.note_misses(&obs, &obs.camera, &[], Category::Toilet, &check), vec![1]);
    assert!(map.instances.is_empty());
    // A new instance never reuses the forgotten id.
    let det = Detection { category: Category::Toilet, score: 0.9, bbox: [20, 20, 40, 40], mask: None };
    let ids = map.integrate(&frame(2.0), &[det], &ObjectConfig::default(), 5);
    assert_eq!(ids, vec![2]);
}

#[test]
fn a_miss_needs_the_goal_in_view_near_and_unhidden_and_a_goal_seen_often_stays() {
    let check = MissRule { forget_misses: 3, miss_range: 2.5, forget_below: 3 };
    let cam = frame(3.0).camera;
    // Something 1.0 m ahead hides a toilet at 1.5 m: no miss.
    let mut map = seen_once();
    map.note_misses(&frame(1.0), &cam, &[], Category::Toilet, &check);
    assert_eq!(map.instances[0].misses, 0);
    // Detected this frame, or of another category: no miss.
    map.note_misses(&frame(3.0), &cam, &[1], Category::Toilet, &check);
    map.note_misses(&frame(3.0), &cam, &[], Category::Bed, &check);
    assert_eq!(map.instances[0].misses, 0);
    // Beyond miss_range (2.5 m): no miss.
    let mut far = seen_once();
    far.instances[0] =
        ObjectInstance { observations: 1, ..ObjectInstance::at_point(1, Category::Toilet, WorldPoint::new(3.0, 0.0)) };
    far.note_misses(&frame(4.0), &cam, &[], Category::Toilet, &check);
    assert_eq!(far.instances[0].misses, 0);
    // Behind the camera's field of view (60° off the axis; 80% of half of 79° is 31.6°).
    let mut aside = ObjectMap {
        instances: vec![ObjectInstance {
            observations: 1,
            ..ObjectInstance::at_point(1, Category::Toilet, WorldPoint::new(0.75, 1.3))
        }],
        made: 1,
    };
    aside.note_misses(&frame(3.0), &cam, &[], Category::Toilet, &check);
    assert_eq!(aside.instances[0].misses, 0);
    // Seen in 4 frames (more than forget_below = 3): missed 10 times, it stays.
    let mut often = seen_once();
    often.instances[0].observations = 4;
    for _ in 0..10 {
        often.note_misses(&frame(3.0), &cam, &[], Category::Toilet, &check);
    }
    assert_eq!(often.instances.len(), 1);
    // Forgetting off: nothing is ever counted.
    let mut off = seen_once();
    off.note_misses(&frame(3.0), &cam, &[], Category::Toilet, &MissRule { forget_misses: 0, ..check });
    assert_eq!(off.instances[0].misses, 0);
}

#[test]
fn a_sighting_counts_as_a_new_view_only_after_moving_or_turning() {
    let cfg = ObjectConfig::default();
    let det = Detection { category: Category::Toilet, score: 0.9, bbox: [20, 20, 40, 40], mask: None };
    let mut map = ObjectMap::default();
    let mut obs = frame(2.0);
    map.integrate(&obs, std::slice::from_ref(&det), &cfg, 0);
    // 10 cm forward: the same view; 30 cm: a new one; then a 30° turn in place: another.
    for (x, heading, views) in [(0.1, 0.0, 1), (0.3, 0.0, 2), (0.3, 0.52, 3)] {
        obs.camera.pose = Pose::new(WorldPoint::new(x, 0.0), heading);
        let step = map.instances[0].last_seen + 1;
        map.integrate(&obs, std::slice::from_ref(&det), &cfg, step);
        assert_eq!(map.instances.len(), 1);
        assert_eq!(map.instances[0].views, views, "at x = {x}, heading {heading}");
    }
}
