use super::*;
use crate::rng::Rng;

#[test]
fn indexed_clustering_matches_brute_force_on_random_points() {
    let cfg = KeyAreaConfig::default();
    assert_eq!((cfg.eps, cfg.min_pts), (1.3, 2));
    for seed in 0..40 {
        let mut rng = Rng::new(seed);
        let n = rng.int_in(0, 120);
        let side = rng.range(3.0, 25.0);
        let points: Vec<WorldPoint> =
            (0..n).map(|_| WorldPoint::new(rng.range(0.0, side), rng.range(0.0, side))).collect();
        let nf = n / 2;
        assert_eq!(key_areas(&points, nf, &cfg), key_areas_brute_force(&points, nf, &cfg), "seed {seed}");
    }
}

#[test]
fn hand_made_clusters_merge_and_drop_outliers() {
    let p = WorldPoint::new;
    let points = vec![
        // Two pairs 1.0 m apart chain into one area (1.0 < ε).
        p(0.0, 0.0),
        p(0.5, 0.0),
        p(1.5, 0.0),
        p(2.0, 0.0),
        // A pair 10 m away.
        p(10.0, 0.0),
        p(10.0, 1.0),
        // A lone outlier.
        p(5.0, 5.0),
    ];
    let k = key_areas(&points, 0, &KeyAreaConfig::default());
    assert!(!k.fallback);
    assert_eq!(k.areas.len(), 2);
    let objects = |v: &[usize]| v.iter().map(|&i| Member::Object(i)).collect::<Vec<_>>();
    assert_eq!(k.areas[0].members, objects(&[0, 1, 2, 3]));
    assert!((k.areas[0].centroid.x - 1.0).abs() < 1e-12);
    assert_eq!(k.areas[1].members, objects(&[4, 5]));
    assert!((k.areas[1].centroid.y - 0.5).abs() < 1e-12);
    // A tight pair at the origin ringed by eight points 1.5 m out: every ring point is
    // farther than ε from the pair, so DBSCAN finds two clusters, but both centroids sit
    // at the origin, within each other's ε-neighbourhood, so they merge into one area.
    let mut ring = vec![p(-0.05, 0.0), p(0.05, 0.0)];
    ring.extend((0..8).map(|k| {
        let a = f64::from(k) * std::f64::consts::FRAC_PI_4;
        p(1.5 * a.cos(), 1.5 * a.sin())
    }));
    assert_eq!(dbscan_grid(&ring, 1.3, 2).len(), 2);
    let m = key_areas(&ring, 0, &KeyAreaConfig::default());
    assert_eq!(m.areas.len(), 1, "{m:?}");
    assert_eq!(m.areas[0].members.len(), 10);
    // Only outliers, but frontiers exist: every frontier midpoint becomes a marker.
    let lone = vec![p(0.0, 0.0), p(5.0, 0.0), p(10.0, 0.0)];
    let f = key_areas(&lone, 2, &KeyAreaConfig::default());
    assert!(f.fallback);
    assert_eq!(f.areas.len(), 2);
    assert_eq!(f.areas[1].centroid, p(5.0, 0.0));
    // The paper's clustering has no such fallback: only outliers, no markers.
    let paper = KeyAreaConfig { lone_frontiers: false, frontier_fallback: false, ..KeyAreaConfig::default() };
    let none = key_areas(&lone, 2, &paper);
    assert!(!none.fallback);
    assert!(none.areas.is_empty(), "{none:?}");
    // Lone frontiers alone still keep theirs (the same two markers, not called a fallback).
    let lone_only = key_areas(&lone, 2, &KeyAreaConfig { frontier_fallback: false, ..KeyAreaConfig::default() });
    assert!(!lone_only.fallback);
    assert_eq!(lone_only.areas, f.areas);
}

#[test]
fn lone_frontiers_keep_a_marker_of_their_own_when_asked() {
    let p = WorldPoint::new;
    // Frontier midpoints first: one beside a chair pair, one alone at a hallway's end
    // 8 m away; then the two chairs and a lone lamp.
    let points = vec![p(0.0, 0.0), p(8.0, 0.0), p(0.5, 0.0), p(1.0, 0.0), p(4.0, 4.0)];
    let paper = key_areas(&points, 2, &KeyAreaConfig { lone_frontiers: false, ..KeyAreaConfig::default() });
    assert_eq!(paper.areas.len(), 1);
    assert_eq!(paper.areas[0].members, vec![Member::Frontier(0), Member::Object(0), Member::Object(1)]);
    let cfg = KeyAreaConfig::default();
    assert!(cfg.lone_frontiers, "on by default");
    let kept = key_areas(&points, 2, &cfg);
    assert!(!kept.fallback);
    assert_eq!(kept.areas.len(), 2, "{kept:?}");
    assert_eq!(kept.areas[0], paper.areas[0]);
    assert_eq!((kept.areas[1].id, kept.areas[1].members.clone()), (2, vec![Member::Frontier(1)]));
    assert_eq!(kept.areas[1].centroid, p(8.0, 0.0));
    // The lone lamp is not a frontier: it stays an outlier either way.
    assert!(kept.areas.iter().all(|a| !a.members.contains(&Member::Object(2))));
    assert_eq!(key_areas_brute_force(&points, 2, &cfg), kept);
}

#[test]
fn grid_dbscan_gives_the_textbook_clusters_sparse_and_dense() {
    // Uniform points from sparse (120 in 25 m square) to dense (400 in 2 m square, every cell
    // full), and min_pts from 2 to 6: the same clusters, in the same order, as DBSCAN over
    // brute-force neighbourhoods.
    for seed in 0..60 {
        let mut rng = Rng::new(1000 + seed);
        let n = rng.int_in(0, 400);
        let side = rng.range(2.0, 25.0);
        let eps = rng.range(0.3, 2.0);
        let min_pts = rng.int_in(2, 6);
        let points: Vec<WorldPoint> =
            (0..n).map(|_| WorldPoint::new(rng.range(-side, side), rng.range(0.0, side))).collect();
        let want = dbscan(&neighbourhoods_brute_force(&points, eps), min_pts);
        assert_eq!(dbscan_grid(&points, eps, min_pts), want, "seed {seed}: {n} points, side {side}, eps {eps}");
    }
}
