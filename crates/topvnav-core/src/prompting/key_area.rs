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

/// The neighbour lists N_ε(p_i) (Eq. 1), the point itself included, via a uniform grid
/// with ε-sized buckets.
fn neighbourhoods(points: &[WorldPoint], eps: f64) -> Vec<Vec<usize>> {
    let key = |p: WorldPoint| ((p.x / eps).floor() as i64, (p.y / eps).floor() as i64);
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, p) in points.iter().enumerate() {
        grid.entry(key(*p)).or_default().push(i);
    }
    points
        .iter()
        .map(|p| {
            let (kx, ky) = key(*p);
            let mut n: Vec<usize> = (-1..=1)
                .flat_map(|dx| (-1..=1).map(move |dy| (kx + dx, ky + dy)))
                .filter_map(|k| grid.get(&k))
                .flatten()
                .copied()
                .filter(|&j| points[j].distance(*p) <= eps)
                .collect();
            n.sort_unstable();
            n
        })
        .collect()
}

/// DBSCAN over `points` given their ε-neighbourhoods, visiting points in index order
/// (so the result is deterministic); returns clusters of point indices, outliers dropped.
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
    loop {
        let cents: Vec<WorldPoint> = areas.iter().map(|a| centroid(points, a)).collect();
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
        areas[i].extend(taken);
        areas[i].sort_unstable();
    }
}

/// Key areas of `points` (frontier midpoints ∪ object centres, in that order); the first
/// `n_frontiers` points are frontier midpoints (members [`Member::Frontier`], the rest
/// [`Member::Object`]), used for the fallback.
pub fn key_areas(points: &[WorldPoint], n_frontiers: usize, cfg: &KeyAreaConfig) -> KeyAreas {
    let neigh = neighbourhoods(points, cfg.eps);
    let areas = merge(points, dbscan(&neigh, cfg.min_pts), cfg.eps);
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
    frontiers: &[crate::frontier::Frontier],
    objects: &[crate::objects::ObjectInstance],
    cfg: &KeyAreaConfig,
) -> KeyAreas {
    let mut pts: Vec<WorldPoint> = frontiers.iter().map(|f| f.midpoint_world).collect();
    pts.extend(objects.iter().map(|o| o.centroid));
    key_areas(&pts, frontiers.len(), cfg)
}

/// The same clustering with brute-force O(n²) neighbourhoods: the reference the indexed
/// version is tested against.
pub fn key_areas_brute_force(points: &[WorldPoint], n_frontiers: usize, cfg: &KeyAreaConfig) -> KeyAreas {
    let neigh: Vec<Vec<usize>> =
        points.iter().map(|p| (0..points.len()).filter(|&j| points[j].distance(*p) <= cfg.eps).collect()).collect();
    let areas = merge(points, dbscan(&neigh, cfg.min_pts), cfg.eps);
    finish(points, areas, n_frontiers, cfg)
}

#[cfg(test)]
mod tests {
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
        assert_eq!(dbscan(&neighbourhoods(&ring, 1.3), 2).len(), 2);
        let m = key_areas(&ring, 0, &KeyAreaConfig::default());
        assert_eq!(m.areas.len(), 1, "{m:?}");
        assert_eq!(m.areas[0].members.len(), 10);
        // Only outliers, but frontiers exist: every frontier midpoint becomes a marker.
        let lone = vec![p(0.0, 0.0), p(5.0, 0.0), p(10.0, 0.0)];
        let f = key_areas(&lone, 2, &KeyAreaConfig::default());
        assert!(f.fallback);
        assert_eq!(f.areas.len(), 2);
        assert_eq!(f.areas[1].centroid, p(5.0, 0.0));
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
}
