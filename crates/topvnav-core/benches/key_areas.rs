//! Key-area clustering at equal work with scikit-learn's DBSCAN (ε 1.3 m, min_pts 2) on
//! 2,000 uniform points: `cargo bench -p topvnav-core --bench key_areas`. The clustering
//! is linear in the number of points; the goal is at most 0.5 ms for 2,000.

use divan::{black_box, Bencher};
use topvnav_core::prompting::key_area::{key_areas, KeyAreaConfig};
use topvnav_core::{Rng, WorldPoint};

fn main() {
    divan::main();
}

/// `n` points uniform in a `side` × `side` square (seeded).
fn points(n: usize, side: f64) -> Vec<WorldPoint> {
    let mut rng = Rng::new(7);
    (0..n).map(|_| WorldPoint::new(rng.range(0.0, side), rng.range(0.0, side))).collect()
}

/// 2,000 points over 30 × 30 m (about 12 within ε of each) and over 10 × 10 m (about 100),
/// then 500 / 1,000 / 4,000 / 8,000 over an area growing with n (constant density) to show
/// the growth.
#[divan::bench(args = [(2000, 30.0), (2000, 10.0), (500, 15.0), (1000, 21.2), (4000, 42.4), (8000, 60.0)])]
fn dbscan_and_merge(b: Bencher, (n, side): (usize, f64)) {
    let pts = points(n, side);
    let cfg = KeyAreaConfig { lone_frontiers: false, ..KeyAreaConfig::default() };
    b.bench(|| key_areas(black_box(&pts), 0, &cfg).areas.len());
}
