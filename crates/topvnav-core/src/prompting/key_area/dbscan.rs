//! DBSCAN (paper, Eq. 1) over the key-area points: the grid version that runs in time
//! linear in the points, and the textbook one it is tested against.

use crate::geometry::WorldPoint;
use std::collections::HashMap;

/// A cheap hasher for cell keys (pairs of small integers): a multiply–xorshift per word,
/// several times faster than the default SipHash, which guards against attacks that cell
/// coordinates cannot mount.
#[derive(Default, Clone, Copy)]
struct CellHasher(u64);

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(u64::from(*b));
        }
    }
    fn write_i64(&mut self, v: i64) {
        self.write_u64(v as u64);
    }
    fn write_u64(&mut self, v: u64) {
        let h = (self.0 ^ v).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = h ^ (h >> 29);
    }
}

type CellMap<V> = HashMap<(i64, i64), V, std::hash::BuildHasherDefault<CellHasher>>;

/// DBSCAN (Eq. 1: N_ε(p_i), the point itself included; a core point has at least
/// `min_pts` neighbours) in time linear in the number of points for bounded density: points
/// are bucketed in square cells of side ε/√2, so that all points of one cell are neighbours
/// (a cell holding `min_pts` points holds only core points), and only the 5 × 5 cells
/// around a cell can hold neighbours. Clusters are the connected core points (two core
/// cells join when any pair of their core points is within ε); a border point joins the
/// first cluster that has a core point within ε of it. Clusters come in the order of their
/// smallest core point, each sorted: exactly [`dbscan`]'s result, which visits points in
/// index order.
///
/// The cells live in flat arrays (points grouped by cell, each cell's neighbour cells in
/// one list), found through a dense index over the points' bounding box where that is
/// small, else a hash map: no allocation per cell.
pub(super) fn dbscan_grid(points: &[WorldPoint], eps: f64, min_pts: usize) -> Vec<Vec<usize>> {
    let n = points.len();
    if n == 0 || eps.is_nan() || eps <= 0.0 {
        return Vec::new();
    }
    let side = eps / std::f64::consts::SQRT_2;
    let key = |p: WorldPoint| ((p.x / side).floor() as i64, (p.y / side).floor() as i64);
    let keys_of: Vec<(i64, i64)> = points.iter().map(|p| key(*p)).collect();
    let cells = CellIndex::new(&keys_of);
    let m = cells.keys.len();
    // Points grouped by cell (counting sort; index order within a cell).
    let mut start = vec![0usize; m + 1];
    for &c in &cells.cell {
        start[c + 1] += 1;
    }
    for c in 0..m {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut order = vec![0usize; n];
    for (i, &c) in cells.cell.iter().enumerate() {
        order[fill[c]] = i;
        fill[c] += 1;
    }
    let members = |c: usize| &order[start[c]..start[c + 1]];
    // The occupied cells of each cell's 5 × 5 block without its corners (which lie farther
    // than ε from every point of the centre cell), itself included.
    let mut block_start = Vec::with_capacity(m + 1);
    let mut block = Vec::with_capacity(m * 9);
    block_start.push(0);
    for &(kx, ky) in &cells.keys {
        for dx in -2..=2i64 {
            for dy in -2..=2i64 {
                if dx.abs() + dy.abs() < 4 {
                    if let Some(d) = cells.get((kx + dx, ky + dy)) {
                        block.push(d);
                    }
                }
            }
        }
        block_start.push(block.len());
    }
    let near = |c: usize| &block[block_start[c]..block_start[c + 1]];
    // `distance ≤ ε`, decided on the squared distance where it is far from ε² (no square
    // root) and exactly as the reference decides it (with one) where it is near.
    let (lo, hi) = (eps * eps * (1.0 - 1e-9), eps * eps * (1.0 + 1e-9));
    let within = |i: usize, j: usize| {
        let d = points[i] - points[j];
        let d2 = d.x * d.x + d.y * d.y;
        d2 < lo || (d2 <= hi && d2.sqrt() <= eps)
    };
    // Core points: in a full cell, or with enough neighbours counted across the block.
    let mut core = vec![false; n];
    for c in 0..m {
        let here = members(c);
        if here.len() >= min_pts {
            here.iter().for_each(|&i| core[i] = true);
            continue;
        }
        for &i in here {
            let mut count = 0;
            'count: for &d in near(c) {
                for &j in members(d) {
                    count += usize::from(within(i, j));
                    if count >= min_pts {
                        break 'count;
                    }
                }
            }
            core[i] = count >= min_pts;
        }
    }
    // Each cell's core points, grouped the same way.
    let mut core_start = Vec::with_capacity(m + 1);
    let mut cores = Vec::with_capacity(n);
    core_start.push(0);
    for c in 0..m {
        cores.extend(members(c).iter().copied().filter(|&i| core[i]));
        core_start.push(cores.len());
    }
    let cores_of = |c: usize| &cores[core_start[c]..core_start[c + 1]];
    // Core cells joined by a close pair of core points (union–find over cells).
    let mut parent: Vec<usize> = (0..m).collect();
    fn find(parent: &mut [usize], mut a: usize) -> usize {
        while parent[a] != a {
            parent[a] = parent[parent[a]];
            a = parent[a];
        }
        a
    }
    for a in 0..m {
        if cores_of(a).is_empty() {
            continue;
        }
        for &b in near(a) {
            if b <= a || cores_of(b).is_empty() || find(&mut parent, a) == find(&mut parent, b) {
                continue;
            }
            if cores_of(b).iter().any(|&j| cores_of(a).iter().any(|&i| within(i, j))) {
                let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
                parent[ra.max(rb)] = ra.min(rb);
            }
        }
    }
    // Clusters in the order of their smallest core point.
    let mut cluster_of_root: Vec<Option<usize>> = vec![None; m];
    let mut label: Vec<Option<usize>> = vec![None; n];
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    for i in (0..n).filter(|&i| core[i]) {
        let root = find(&mut parent, cells.cell[i]);
        let c = *cluster_of_root[root].get_or_insert_with(|| {
            clusters.push(Vec::new());
            clusters.len() - 1
        });
        label[i] = Some(c);
        clusters[c].push(i);
    }
    // Border points: the earliest cluster with a core point within ε.
    for i in (0..n).filter(|&i| !core[i]) {
        let best = near(cells.cell[i])
            .iter()
            .flat_map(|&d| cores_of(d))
            .filter(|&&j| within(i, j))
            .filter_map(|&j| label[j])
            .min();
        if let Some(c) = best {
            clusters[c].push(i);
        }
    }
    for c in &mut clusters {
        c.sort_unstable();
    }
    clusters
}

/// The occupied cells of a set of cell keys: each key's cell number and a lookup, through a
/// dense array over the keys' bounding box when it has at most 16 slots per key (plus 1,024),
/// else a hash map.
struct CellIndex {
    /// The occupied cells' keys, numbered in order of first point.
    keys: Vec<(i64, i64)>,
    /// Each point's cell.
    cell: Vec<usize>,
    lookup: Lookup,
}

enum Lookup {
    Dense { x0: i64, y0: i64, w: i64, h: i64, slots: Vec<u32> },
    Sparse(CellMap<usize>),
}

impl CellIndex {
    fn new(keys_of: &[(i64, i64)]) -> Self {
        let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for &(x, y) in keys_of {
            (x0, y0, x1, y1) = (x0.min(x), y0.min(y), x1.max(x), y1.max(y));
        }
        let (w, h) = (x1.saturating_sub(x0).saturating_add(1), y1.saturating_sub(y0).saturating_add(1));
        let budget = 16 * keys_of.len() as i64 + 1024;
        let mut keys = Vec::new();
        let mut cell = Vec::with_capacity(keys_of.len());
        let lookup = if w > 0 && h > 0 && w <= budget && h <= budget && w * h <= budget {
            let mut slots = vec![u32::MAX; (w * h) as usize];
            for &(x, y) in keys_of {
                let s = &mut slots[((y - y0) * w + (x - x0)) as usize];
                if *s == u32::MAX {
                    *s = keys.len() as u32;
                    keys.push((x, y));
                }
                cell.push(*s as usize);
            }
            Lookup::Dense { x0, y0, w, h, slots }
        } else {
            let mut map = CellMap::default();
            for &k in keys_of {
                let c = *map.entry(k).or_insert_with(|| {
                    keys.push(k);
                    keys.len() - 1
                });
                cell.push(c);
            }
            Lookup::Sparse(map)
        };
        Self { keys, cell, lookup }
    }

    /// The cell number of key `k`, if a point lies in it.
    fn get(&self, (x, y): (i64, i64)) -> Option<usize> {
        match &self.lookup {
            Lookup::Dense { x0, y0, w, h, slots } => {
                let (dx, dy) = (x - x0, y - y0);
                if dx < 0 || dy < 0 || dx >= *w || dy >= *h {
                    return None;
                }
                let s = slots[(dy * w + dx) as usize];
                (s != u32::MAX).then_some(s as usize)
            }
            Lookup::Sparse(map) => map.get(&(x, y)).copied(),
        }
    }
}

/// The neighbour lists N_ε(p_i) (Eq. 1), the point itself included, by brute force: the
/// reference [`dbscan_grid`] is tested against.
pub(super) fn neighbourhoods_brute_force(points: &[WorldPoint], eps: f64) -> Vec<Vec<usize>> {
    points.iter().map(|p| (0..points.len()).filter(|&j| points[j].distance(*p) <= eps).collect()).collect()
}

/// DBSCAN over `points` given their ε-neighbourhoods, visiting points in index order
/// (so the result is deterministic); returns clusters of point indices, outliers dropped.
/// The textbook algorithm, kept as the reference of [`dbscan_grid`].
pub(super) fn dbscan(neigh: &[Vec<usize>], min_pts: usize) -> Vec<Vec<usize>> {
    let n = neigh.len();
    let mut label: Vec<Option<usize>> = vec![None; n];
    let mut clusters: Vec<Vec<usize>> = Vec::new();
    for i in 0..n {
        if label[i].is_some() || neigh[i].len() < min_pts {
            continue;
        }
        let k = clusters.len();
        clusters.push(Vec::new());
        let mut queue = vec![i];
        label[i] = Some(k);
        while let Some(p) = queue.pop() {
            clusters[k].push(p);
            if neigh[p].len() < min_pts {
                continue; // a border point: part of the area, but it does not extend it
            }
            for &q in &neigh[p] {
                if label[q].is_none() {
                    label[q] = Some(k);
                    queue.push(q);
                }
            }
        }
        clusters[k].sort_unstable();
    }
    clusters
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn grid_dbscan_over_a_wide_empty_span_finds_its_cells_by_hash() {
        // Two clumps 10 km apart: the cells' bounding box is far too large for the dense index,
        // so cells are found through the hash map, with the same clusters as brute force.
        let mut rng = Rng::new(77);
        let mut points = Vec::new();
        for origin in [WorldPoint::new(0.0, 0.0), WorldPoint::new(10_000.0, -3_000.0)] {
            for _ in 0..150 {
                points.push(origin + WorldPoint::new(rng.range(-4.0, 4.0), rng.range(-4.0, 4.0)));
            }
        }
        let cells: Vec<(i64, i64)> =
            points.iter().map(|p| ((p.x / 0.9).floor() as i64, (p.y / 0.9).floor() as i64)).collect();
        assert!(matches!(CellIndex::new(&cells).lookup, Lookup::Sparse(_)));
        for min_pts in [2, 4] {
            let want = dbscan(&neighbourhoods_brute_force(&points, 1.3), min_pts);
            assert_eq!(dbscan_grid(&points, 1.3, min_pts), want);
            assert!(want.len() >= 2, "both clumps cluster");
        }
    }
}
