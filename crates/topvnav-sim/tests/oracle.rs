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
