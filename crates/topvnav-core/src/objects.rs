//! Objects on the map: detections projected to the floor plane with depth and fused into
//! instances, so the map knows every detected object's category and where it is (the
//! text boxes of AVPG are drawn from these).

use crate::category::Category;
use crate::detection::Detection;
use crate::geometry::WorldPoint;
use crate::observation::Observation;
use serde::{Deserialize, Serialize};

/// How detections become instances.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectConfig {
    /// A detection joins an instance of the same category whose extent, grown by this
    /// much, contains the detection's centre, metres.
    pub fuse_distance: f64,
    /// Use every n-th pixel of a mask.
    pub stride: usize,
    /// Mask pixels with depth at or beyond this are not projected, metres.
    pub max_depth: f64,
    /// Detections with fewer projected points are ignored.
    pub min_points: usize,
}

impl Default for ObjectConfig {
    fn default() -> Self {
        Self { fuse_distance: 0.6, stride: 7, max_depth: 4.99, min_points: 5 }
    }
}

/// One object instance on the map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectInstance {
    /// Instance number on this map, from 1.
    pub id: u32,
    /// What it is.
    pub category: Category,
    /// Mean of all projected points, world metres.
    pub centroid: WorldPoint,
    /// Lower-left corner of the points' bounding box.
    pub min: WorldPoint,
    /// Upper-right corner of the points' bounding box.
    pub max: WorldPoint,
    /// Number of frames it was detected in.
    pub observations: u32,
    /// Best detection score.
    pub best_score: f32,
    /// Projected points so far (the centroid's weight).
    pub points: u64,
    /// Step of the last detection.
    pub last_seen: u32,
    /// How far the last detection was from the camera, metres: the horizontal distance to
    /// its near side (the 5th percentile of its points). The map's extent can be wrong
    /// (points seen through a doorway, a wall not yet mapped); the frame's depth is not.
    #[serde(default)]
    pub last_range: f64,
}

impl ObjectInstance {
    /// An instance seen as a single point `c` (twice, ten points): for hand-made maps in
    /// tests and tools.
    pub fn at_point(id: u32, category: Category, c: WorldPoint) -> Self {
        Self {
            id,
            category,
            centroid: c,
            min: c,
            max: c,
            observations: 2,
            best_score: 1.0,
            points: 10,
            last_seen: 0,
            last_range: 0.0,
        }
    }

    /// Distance from `p` to the instance's bounding box (0 inside).
    pub fn distance(&self, p: WorldPoint) -> f64 {
        let dx = (self.min.x - p.x).max(p.x - self.max.x).max(0.0);
        let dy = (self.min.y - p.y).max(p.y - self.max.y).max(0.0);
        dx.hypot(dy)
    }
}

/// All object instances of an episode.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ObjectMap {
    /// The instances, in order of first detection.
    pub instances: Vec<ObjectInstance>,
}

impl ObjectMap {
    /// Projects `detections` of `obs` and fuses them; returns the ids of the instances
    /// they updated or created.
    pub fn integrate(
        &mut self,
        obs: &Observation,
        detections: &[Detection],
        cfg: &ObjectConfig,
        step: u32,
    ) -> Vec<u32> {
        self.integrate_from(obs, &obs.camera, detections, cfg, step)
    }

    /// [`Self::integrate`] with the camera pose given in the map's frame.
    pub fn integrate_from(
        &mut self,
        obs: &Observation,
        camera: &crate::observation::CameraPose,
        detections: &[Detection],
        cfg: &ObjectConfig,
        step: u32,
    ) -> Vec<u32> {
        let mut touched = Vec::new();
        for det in detections {
            let pixels = det.pixels(obs.depth.width);
            let mut pts = Vec::new();
            for &i in pixels.iter().step_by(cfg.stride.max(1)) {
                let (u, v) = (i % obs.depth.width, i / obs.depth.width);
                if v >= obs.depth.height {
                    continue;
                }
                let d = f64::from(obs.depth.get(u, v));
                if d > 0.0 && d < cfg.max_depth {
                    let p = camera.unproject(&obs.intrinsics, u, v, d);
                    pts.push(WorldPoint::new(p[0], p[1]));
                }
            }
            if pts.len() < cfg.min_points {
                continue;
            }
            let mut ranges: Vec<f64> = pts.iter().map(|p| p.distance(camera.pose.position)).collect();
            let k = ranges.len() / 20;
            let range = *ranges.select_nth_unstable_by(k, f64::total_cmp).1;
            let n = pts.len() as f64;
            let c = pts.iter().fold(WorldPoint::default(), |s, p| s + *p) * (1.0 / n);
            let lo = pts.iter().fold(WorldPoint::new(f64::INFINITY, f64::INFINITY), |a, p| {
                WorldPoint::new(a.x.min(p.x), a.y.min(p.y))
            });
            let hi = pts.iter().fold(WorldPoint::new(f64::NEG_INFINITY, f64::NEG_INFINITY), |a, p| {
                WorldPoint::new(a.x.max(p.x), a.y.max(p.y))
            });
            let existing = self
                .instances
                .iter_mut()
                .filter(|o| o.category == det.category && o.distance(c) <= cfg.fuse_distance)
                .min_by(|a, b| a.centroid.distance(c).total_cmp(&b.centroid.distance(c)));
            match existing {
                Some(o) => {
                    let (wa, wb) = (o.points as f64, n);
                    o.centroid = (o.centroid * wa + c * wb) * (1.0 / (wa + wb));
                    o.min = WorldPoint::new(o.min.x.min(lo.x), o.min.y.min(lo.y));
                    o.max = WorldPoint::new(o.max.x.max(hi.x), o.max.y.max(hi.y));
                    o.points += pts.len() as u64;
                    o.best_score = o.best_score.max(det.score);
                    if o.last_seen != step {
                        o.observations += 1;
                    }
                    o.last_seen = step;
                    o.last_range = range;
                    touched.push(o.id);
                }
                None => {
                    let id = self.instances.len() as u32 + 1;
                    self.instances.push(ObjectInstance {
                        id,
                        category: det.category,
                        centroid: c,
                        min: lo,
                        max: hi,
                        observations: 1,
                        best_score: det.score,
                        points: pts.len() as u64,
                        last_seen: step,
                        last_range: range,
                    });
                    touched.push(id);
                }
            }
        }
        touched
    }

    /// The instances of one category.
    pub fn of_category(&self, c: Category) -> impl Iterator<Item = &ObjectInstance> {
        self.instances.iter().filter(move |o| o.category == c)
    }
}
