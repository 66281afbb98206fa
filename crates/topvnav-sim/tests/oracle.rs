//! The oracle follower validates dynamics, geodesics and metrics together: following the
//! shortest path on `val-mini` must succeed everywhere, nearly optimally.

use std::collections::HashMap;
use std::sync::Arc;
use topvnav_sim::oracle::oracle_action;
use topvnav_sim::{Env, House, SimConfig, Split};

#[test]
fn oracle_solves_val_mini() {
    let split = Split::named_or_file("val-mini").unwrap();
    assert_eq!(split.episodes.len(), 30);
    let cfg = SimConfig::default();
    let mut houses: HashMap<String, Arc<House>> = HashMap::new();
    let (mut successes, mut spl_sum) = (0, 0.0);
    for ep in &split.episodes {
        let house = houses
            .entry(ep.scene.to_string())
            .or_insert_with(|| Arc::new(House::new(ep.scene.load(std::path::Path::new(".")).unwrap(), &cfg.body)))
            .clone();
        let mut env = Env::new(house, cfg, ep.clone()).unwrap();
        // The split's recorded geodesic is what the environment measures.
        assert!((env.metrics().geodesic_distance - ep.geodesic_distance).abs() < 1e-3);
        while env.end().is_none() {
            env.step(oracle_action(&env));
        }
        let m = env.metrics();
        eprintln!(
            "{} {:>12} d0 {:5.2} p {:5.2} spl {:.3} steps {} coll {} {:?}",
            ep.id,
            ep.goal.name(),
            m.geodesic_distance,
            m.path_length,
            m.spl,
            m.steps,
            env.collisions(),
            env.end()
        );
        successes += usize::from(m.success);
        spl_sum += m.spl;
    }
    let sr = successes as f64 / split.episodes.len() as f64;
    let spl = spl_sum / split.episodes.len() as f64;
    eprintln!("oracle on val-mini: SR {sr:.3} SPL {spl:.3}");
    assert_eq!(successes, split.episodes.len(), "oracle SR {sr}");
    assert!(spl >= 0.9, "oracle SPL {spl}");
}

/// Episodes where the follower used to livelock: `val/005-7` stood 4 cm short of the view
/// distance turning on the spot for 450 steps (nothing 0.2 m closer existed, so its search
/// found nothing); `train/031-8` and `train/034-9` stood on a goal-region cell just short of
/// the view distance and sent `move_forward` into a door jamb 486 and 456 times.
#[test]
fn the_oracle_never_livelocks_at_a_door_jamb_or_a_few_centimetres_short() {
    let cfg = SimConfig::default();
    for (split, id) in [("val", "val/005-7"), ("train", "train/031-8"), ("train", "train/034-9")] {
        let split = Split::named_or_file(split).unwrap();
        let ep = split.episodes.iter().find(|e| e.id == id).unwrap().clone();
        let house = Arc::new(House::new(ep.scene.load(std::path::Path::new(".")).unwrap(), &cfg.body));
        let mut env = Env::new(house, cfg, ep).unwrap();
        while env.end().is_none() {
            env.step(oracle_action(&env));
        }
        let m = env.metrics();
        assert!(m.success, "{id}: {m:?}");
        assert!(env.collisions() <= 3 && m.steps < 150, "{id}: {} collisions in {} steps", env.collisions(), m.steps);
    }
}
