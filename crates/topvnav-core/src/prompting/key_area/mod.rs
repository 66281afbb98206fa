//! Key-area markers (paper, "Key Area Markers Generation", Eqs. 1–2): density-based
//! clustering of frontier midpoints and object centres, then merging of areas whose
//! centres lie within each other's ε-neighbourhood, repeated until nothing merges; each
//! marker m_i is the centroid of its area A_i.

use crate::geometry::WorldPoint;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// The clustering parameters, with the paper's values as defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KeyAreaConfig {
    /// Neighbourhood radius ε, metres (paper: 1.3).
    pub eps: f64,
    /// Minimum neighbourhood size of a core point, the point itself included (paper: 2).
    pub min_pts: usize,
    /// A frontier whose midpoint DBSCAN drops as an outlier keeps a marker of its own. Not
    /// in the paper, which removes outliers: but a lone frontier is often the one way into
    /// the unexplored half of a large house (a hallway's far end), and without a marker no
    /// score can send the agent there. On by default (chosen on the earlier `val`,
    /// docs/experiments.md, 2026-12-15); off is the paper's clustering.
    pub lone_frontiers: bool,
}

impl Default for KeyAreaConfig {
    fn default() -> Self {
        Self { eps: 1.3, min_pts: 2, lone_frontiers: true }
    }
}

/// One member of a key area: a frontier or an object, by its index in the frontiers or the
/// objects the markers were made from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Member {
    /// The frontier with this index.
    Frontier(usize),
    /// The object with this index.
    Object(usize),
}

impl Member {
    /// The frontier's index, for a frontier member.
    pub fn frontier(self) -> Option<usize> {
        match self {
            Member::Frontier(i) => Some(i),
            Member::Object(_) => None,
        }
    }
}

/// A key area A_i and its marker m_i.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyArea {
    /// Marker number as drawn on the map, from 1.
    pub id: u32,
    /// The marker: the centroid of the members (Eq. 2).
    pub centroid: WorldPoint,
    /// Its frontiers and objects.
    pub members: Vec<Member>,
}

/// The markers of one decision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyAreas {
    /// The areas, numbered from 1.
    pub areas: Vec<KeyArea>,
    /// True when clustering left no area although frontiers exist, so every frontier
    /// midpoint became a marker of its own.
    pub fallback: bool,
}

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
fn dbscan_grid(points: &[WorldPoint], eps: f64, min_pts: usize) -> Vec<Vec<usize>> {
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
fn neighbourhoods_brute_force(points: &[WorldPoint], eps: f64) -> Vec<Vec<usize>> {
    points.iter().map(|p| (0..points.len()).filter(|&j| points[j].distance(*p) <= eps).collect()).collect()
}

/// DBSCAN over `points` given their ε-neighbourhoods, visiting points in index order
/// (so the result is deterministic); returns clusters of point indices, outliers dropped.
/// The textbook algorithm, kept as the reference of [`dbscan_grid`].
fn dbscan(neigh: &[Vec<usize>], min_pts: usize) -> Vec<Vec<usize>> {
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

fn centroid(points: &[WorldPoint], members: &[usize]) -> WorldPoint {
    let s = members.iter().fold(WorldPoint::default(), |s, &i| s + points[i]);
    s * (1.0 / members.len().max(1) as f64)
}

/// Merges areas whose centroids lie within `eps` of each other, closest pair first,
/// until no pair is that close.
fn merge(points: &[WorldPoint], mut areas: Vec<Vec<usize>>, eps: f64) -> Vec<Vec<usize>> {
    // Centroids are kept, and only the merged area's recomputed (from its sorted members,
    // as a recomputation of all would give it).
    let mut cents: Vec<WorldPoint> = areas.iter().map(|a| centroid(points, a)).collect();
    loop {
        let mut best: Option<(f64, usize, usize)> = None;
        for i in 0..areas.len() {
            for j in i + 1..areas.len() {
                let d = cents[i].distance(cents[j]);
                if d <= eps && best.is_none_or(|(bd, _, _)| d < bd) {
                    best = Some((d, i, j));
                }
            }
        }
        let Some((_, i, j)) = best else { return areas };
        let taken = areas.remove(j);
        cents.remove(j);
        areas[i].extend(taken);
        areas[i].sort_unstable();
        cents[i] = centroid(points, &areas[i]);
    }
}

/// Key areas of `points` (frontier midpoints ∪ object centres, in that order); the first
/// `n_frontiers` points are frontier midpoints (members [`Member::Frontier`], the rest
/// [`Member::Object`]), used for the fallback.
pub fn key_areas(points: &[WorldPoint], n_frontiers: usize, cfg: &KeyAreaConfig) -> KeyAreas {
    let areas = merge(points, dbscan_grid(points, cfg.eps, cfg.min_pts), cfg.eps);
    finish(points, areas, n_frontiers, cfg)
}

/// Numbers the areas; frontier midpoints left out of every area become areas of their own
/// when nothing else is left ([`KeyAreas::fallback`]) or when `cfg.lone_frontiers` asks.
fn finish(points: &[WorldPoint], mut areas: Vec<Vec<usize>>, n_frontiers: usize, cfg: &KeyAreaConfig) -> KeyAreas {
    let fallback = areas.is_empty() && n_frontiers > 0;
    if fallback || cfg.lone_frontiers {
        let mut clustered = vec![false; n_frontiers];
        for &i in areas.iter().flatten().filter(|&&i| i < n_frontiers) {
            clustered[i] = true;
        }
        areas.extend((0..n_frontiers).filter(|&i| !clustered[i]).map(|i| vec![i]));
    }
    let member = |i: usize| if i < n_frontiers { Member::Frontier(i) } else { Member::Object(i - n_frontiers) };
    let areas = areas
        .into_iter()
        .enumerate()
        .map(|(k, members)| KeyArea {
            id: k as u32 + 1,
            centroid: centroid(points, &members),
            members: members.into_iter().map(member).collect(),
        })
        .collect();
    KeyAreas { areas, fallback }
}

/// The markers of a decision: key areas over the frontier midpoints followed by the object
/// centres (the order the member indices refer to, frontiers first).
pub fn markers_of(
    frontiers: &[crate::perception::frontier::Frontier],
    objects: &[crate::perception::objects::ObjectInstance],
    cfg: &KeyAreaConfig,
) -> KeyAreas {
    let mut pts: Vec<WorldPoint> = frontiers.iter().map(|f| f.midpoint_world).collect();
    pts.extend(objects.iter().map(|o| o.centroid));
    key_areas(&pts, frontiers.len(), cfg)
}

/// The same clustering with brute-force O(n²) neighbourhoods and DBSCAN visiting points in
/// index order: the reference the grid version is tested against.
pub fn key_areas_brute_force(points: &[WorldPoint], n_frontiers: usize, cfg: &KeyAreaConfig) -> KeyAreas {
    let neigh = neighbourhoods_brute_force(points, cfg.eps);
    let areas = merge(points, dbscan(&neigh, cfg.min_pts), cfg.eps);
    finish(points, areas, n_frontiers, cfg)
}

#[cfg(test)]
mod tests;
