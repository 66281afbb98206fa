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
    // at most 5% of the episodes.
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
    assert!(seen * 20 <= split.episodes.len(), "{seen} of {} episodes show the goal at once", split.episodes.len());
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
