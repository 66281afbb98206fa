//! Key-area markers (paper, "Key Area Markers Generation", Eqs. 1–2): density-based
//! clustering of frontier midpoints and object centres, then merging of areas whose
//! centres lie within each other's ε-neighbourhood, repeated until nothing merges; each
//! marker m_i is the centroid of its area A_i.

use crate::geometry::WorldPoint;
use serde::{Deserialize, Serialize};

mod dbscan;

use dbscan::{dbscan, dbscan_grid, neighbourhoods_brute_force};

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
    /// When clustering leaves no area at all although frontiers exist, every frontier
    /// midpoint becomes a marker of its own ([`KeyAreas::fallback`]). Not in the paper, which
    /// has no markers then (PTD's target alone shapes the value map); on by default, so that
    /// the reasoner always has a place to score.
    pub frontier_fallback: bool,
}

impl Default for KeyAreaConfig {
    fn default() -> Self {
        Self { eps: 1.3, min_pts: 2, lone_frontiers: true, frontier_fallback: true }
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
    /// midpoint became a marker of its own ([`KeyAreaConfig::frontier_fallback`]).
    pub fallback: bool,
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
/// when nothing else is left and `cfg.frontier_fallback` allows it ([`KeyAreas::fallback`]),
/// or when `cfg.lone_frontiers` asks.
fn finish(points: &[WorldPoint], mut areas: Vec<Vec<usize>>, n_frontiers: usize, cfg: &KeyAreaConfig) -> KeyAreas {
    let fallback = cfg.frontier_fallback && areas.is_empty() && n_frontiers > 0;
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
