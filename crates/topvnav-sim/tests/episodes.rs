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
        let house = std::sync::Arc::new(House::new(ep.scene.load(std::path::Path::new(".")).unwrap(), &cfg.agent));
        let env = Env::new(house, cfg, ep.clone()).unwrap();
        let d = env.metrics().geodesic_distance;
        assert!(d.is_finite(), "{}: unreachable goal", ep.id);
        assert!((d - ep.geodesic_distance).abs() < 1e-3, "{}: {d} vs {}", ep.id, ep.geodesic_distance);
    }
}
