//! Objects on the map: detections projected to the floor plane with depth and fused into
//! instances, so the map knows every detected object's category and where it is (the
//! text boxes of AVPG are drawn from these).

use crate::category::Category;
use crate::geometry::WorldPoint;
use crate::perception::detection::Detection;
use crate::perception::observation::Observation;
use serde::{Deserialize, Serialize};

/// When frames that should have shown an instance and did not make it forgotten
/// ([`ObjectMap::note_misses`]); the agent's goal checks hold it
/// ([`crate::acting::confirm::GoalCheck::misses`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissRule {
    /// Forget an instance missed this many times, more often than seen (0: never).
    pub forget_misses: u32,
    /// Only frames within this distance of the instance count a miss, metres.
    pub miss_range: f64,
    /// Only instances seen in at most this many frames can be forgotten.
    pub forget_below: u32,
}

/// How detections become instances.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectConfig {
    /// A detection joins an instance of the same category whose extent, grown by this
    /// much, contains the detection's centre, metres.
    pub fuse_distance: f64,
    /// Use every n-th pixel of a mask.
    pub stride: usize,
    /// Detections with fewer projected points are ignored.
    pub min_points: usize,
}

impl Default for ObjectConfig {
    fn default() -> Self {
        Self { fuse_distance: 0.6, stride: 7, min_points: 5 }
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
    /// Sightings from different places: a detection counts when the camera has moved at
    /// least [`VIEW_SPACING`] or turned at least [`VIEW_TURN`] since the last one counted.
    #[serde(default)]
    pub views: u32,
    /// The camera pose `(x, y, heading)` of the last sighting counted in `views`.
    #[serde(default)]
    pub view_pose: (f64, f64, f64),
    /// Frames that should have shown it (in view, near, nothing in front) and did not
    /// detect it.
    #[serde(default)]
    pub misses: u32,
}

/// How far the camera must move for a sighting to count as another view, metres.
pub const VIEW_SPACING: f64 = 0.25;
/// How far the camera must turn for a sighting to count as another view, radians (25°).
pub const VIEW_TURN: f64 = 0.436;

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
            views: 2,
            view_pose: (c.x, c.y, 0.0),
            misses: 0,
        }
    }

    /// The diagonal of its bounding box on the floor, metres.
    pub fn extent(&self) -> f64 {
        (self.max.x - self.min.x).hypot(self.max.y - self.min.y)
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
    /// Instances made so far (forgotten ones included), so ids are never reused.
    #[serde(default)]
    pub made: u32,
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
        camera: &crate::perception::observation::CameraPose,
        detections: &[Detection],
        cfg: &ObjectConfig,
        step: u32,
    ) -> Vec<u32> {
        let mut touched = Vec::new();
        // Mask pixels are projected only where the frame saw a surface.
        let (near, far) = obs.depth.surface_range();
        for det in detections {
            let pixels = det.pixels(obs.depth.width);
            let mut pts = Vec::new();
            for &i in pixels.iter().step_by(cfg.stride.max(1)) {
                let (u, v) = (i % obs.depth.width, i / obs.depth.width);
                if v >= obs.depth.height {
                    continue;
                }
                let d = f64::from(obs.depth.get(u, v));
                if d > near && d < far {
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
            let pose = camera.pose;
            let new_view = |o: &ObjectInstance| {
                let (x, y, hd) = o.view_pose;
                pose.position.distance(WorldPoint::new(x, y)) >= VIEW_SPACING
                    || crate::geometry::wrap_angle(pose.heading - hd).abs() >= VIEW_TURN
            };
            let here = (pose.position.x, pose.position.y, pose.heading);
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
                    if new_view(o) {
                        o.views += 1;
                        o.view_pose = here;
                    }
                    touched.push(o.id);
                }
                None => {
                    self.made = self.made.max(self.instances.len() as u32) + 1;
                    let id = self.made;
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
                        views: 1,
                        view_pose: here,
                        misses: 0,
                    });
                    touched.push(id);
                }
            }
        }
        touched
    }

    /// Counts a miss for every instance of `category` the frame should have shown and
    /// did not detect (not in `detected`), and forgets those missed at least
    /// `check.forget_misses` times and more often than seen, if seen in at most
    /// `check.forget_below` frames (`forget_misses` 0: never forget). "Should have shown":
    /// a level camera, the instance's centre within 80% of the field of view and within
    /// `check.miss_range` metres, and the frame's centre row at its bearing no nearer than
    /// it (nothing in front). Returns the ids forgotten.
    pub fn note_misses(
        &mut self,
        obs: &Observation,
        camera: &crate::perception::observation::CameraPose,
        detected: &[u32],
        category: Category,
        check: &MissRule,
    ) -> Vec<u32> {
        let (range, forget_misses) = (check.miss_range, check.forget_misses);
        if camera.pitch.abs() > 1e-6 || forget_misses == 0 {
            return Vec::new();
        }
        let k = &obs.intrinsics;
        let (f, cx) = (k.focal(), f64::from(k.width) / 2.0);
        let pose = camera.pose;
        for o in self.instances.iter_mut().filter(|o| o.category == category && !detected.contains(&o.id)) {
            let d = o.centroid - pose.position;
            let r = o.distance(pose.position);
            let bearing = crate::geometry::wrap_angle(d.y.atan2(d.x) - pose.heading);
            if r > range || r < 0.3 || bearing.abs() > 0.8 * k.hfov / 2.0 {
                continue;
            }
            // Bearing to the left is positive; image columns grow to the right.
            let u = (cx - f * bearing.tan()).floor();
            if u < 0.0 || u >= f64::from(k.width) {
                continue;
            }
            let planar = r * bearing.cos();
            let seen = f64::from(obs.depth.get(u as u32, k.height / 2));
            if seen + 0.3 >= planar {
                o.misses += 1;
            }
        }
        let mut forgotten = Vec::new();
        self.instances.retain(|o| {
            let keep = o.misses < forget_misses || o.misses <= o.observations || o.observations > check.forget_below;
            if !keep {
                forgotten.push(o.id);
            }
            keep
        });
        forgotten
    }

    /// The instances of one category.
    pub fn of_category(&self, c: Category) -> impl Iterator<Item = &ObjectInstance> {
        self.instances.iter().filter(move |o| o.category == c)
    }
}

#[cfg(test)]
mod tests;
