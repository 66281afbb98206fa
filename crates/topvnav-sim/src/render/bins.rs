//! A tilted camera's direction bins: the prisms sorted once per frame by the arc of
//! floor-plane directions each footprint covers.

use super::{hit_prism, surface_hit, Hit};
use crate::world::World;
use topvnav_core::WorldPoint;

/// Floor-plane directions of a tilted camera's pixels, binned into this many equal steps of
/// the diamond angle over the full circle (at most 0.35° wide).
pub(super) const BINS: usize = 2048;

/// For one camera position, the prisms whose footprint a floor-plane ray of each direction
/// bin may cross: a footprint (a convex rectangle) seen from outside covers an arc of
/// directions, and a ray crosses it exactly when the ray's direction lies on that arc, so a
/// prism is listed in every bin its arc overlaps (every bin when the camera stands on its
/// footprint). Lists hold the prisms nearest first; a pixel tests its bin's list, exactly,
/// until a footprint lies beyond its best hit. No BVH walk, and nothing missed.
pub(super) struct DirectionBins {
    /// Horizontal distance from the camera to each prism's footprint (0 inside it).
    near: Vec<f64>,
    /// The camera in each prism footprint's own frame.
    local: Vec<WorldPoint>,
    /// Bin `k`'s prisms are `items[starts[k]..starts[k + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl DirectionBins {
    /// The prisms binned by the arc of directions their footprints cover, seen from the
    /// camera's floor position `o`, nearest footprint first within each bin.
    pub(super) fn new(world: &World, o: WorldPoint) -> Self {
        let near: Vec<f64> = world.prisms.iter().map(|p| p.rect.distance(o)).collect();
        let local = world.prisms.iter().map(|p| p.rect.to_local(o)).collect();
        let mut order: Vec<u32> = (0..world.prisms.len() as u32).collect();
        order.sort_unstable_by(|&x, &y| near[x as usize].total_cmp(&near[y as usize]).then(x.cmp(&y)));
        // Each prism's bins, as a first bin and a count (wrapping round the circle).
        let span = |pi: usize| -> (usize, usize) {
            if near[pi] <= 0.0 {
                return (0, BINS);
            }
            let corners = world.prisms[pi].rect.corners().map(|c| diamond(c - o));
            // Seen from outside, a footprint covers less than half the circle (2 diamond
            // units): unwrap the corners' diamond angles around the first one.
            let unwrap = |t: f64| {
                let d = t - corners[0];
                corners[0]
                    + if d > 2.0 {
                        d - 4.0
                    } else if d < -2.0 {
                        d + 4.0
                    } else {
                        d
                    }
            };
            let (lo, hi) = corners.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &t| {
                let u = unwrap(t);
                (lo.min(u), hi.max(u))
            });
            // Widened by a hair so that rounding never drops a bin at either end.
            let scale = BINS as f64 / 4.0;
            let (k0, k1) = (((lo - 1e-9) * scale).floor() as i64, ((hi + 1e-9) * scale).floor() as i64);
            (k0.rem_euclid(BINS as i64) as usize, ((k1 - k0 + 1) as usize).min(BINS))
        };
        let spans: Vec<(usize, usize)> = order.iter().map(|&pi| span(pi as usize)).collect();
        let mut counts = vec![0u32; BINS + 1];
        for &(k0, n) in &spans {
            for j in 0..n {
                counts[(k0 + j) % BINS + 1] += 1;
            }
        }
        for k in 0..BINS {
            counts[k + 1] += counts[k];
        }
        let starts = counts.clone();
        let mut items = vec![0u32; starts[BINS] as usize];
        for (&pi, &(k0, n)) in order.iter().zip(&spans) {
            for j in 0..n {
                let k = (k0 + j) % BINS;
                items[counts[k] as usize] = pi;
                counts[k] += 1;
            }
        }
        Self { near, local, starts, items }
    }

    /// The bin of floor-plane direction `d`: equal steps of the diamond angle.
    #[inline]
    pub(super) fn bin(d: WorldPoint) -> usize {
        ((diamond(d) * (BINS as f64 / 4.0)) as usize).min(BINS - 1)
    }

    /// [`DirectionBins::trace_all`] for the one ray `dir`.
    #[cfg(test)]
    pub(super) fn trace(&self, world: &World, h: f64, dir: [f64; 3], best: &mut Hit) {
        self.trace_all(world, h, &[dir], std::slice::from_mut(best));
    }

    /// Lowers each `best[i]` to the nearest prism hit of the ray `dirs[i]` from height `h`:
    /// the prisms of its direction's bin, nearest footprint first, until a footprint lies
    /// beyond the best hit. Rays go in runs: each ray's length bound and bin first, for the
    /// whole run (independent arithmetic, no branch on the scene), then each ray's walk down
    /// its bin.
    pub(super) fn trace_all(&self, world: &World, h: f64, dirs: &[[f64; 3]], best: &mut [Hit]) {
        const RUN: usize = 32;
        for (dirs, best) in dirs.chunks(RUN).zip(best.chunks_mut(RUN)) {
            let mut reach = [(0.0f64, 0usize); RUN];
            for (r, dir) in reach.iter_mut().zip(dirs) {
                let (ax, ay) = (dir[0].abs(), dir[1].abs());
                // An upper bound of the direction's length (the regular octagon's norm, at
                // most 8.3% above it, exact along the axes): no footprint within the best
                // hit's reach is ever skipped, and a ray needs no square root.
                let len = ax.max(ay) + (std::f64::consts::SQRT_2 - 1.0) * ax.min(ay);
                *r = (len, Self::bin(WorldPoint::new(dir[0], dir[1])));
            }
            for ((&(len, k), dir), best) in reach.iter().zip(dirs).zip(best.iter_mut()) {
                if len < 1e-12 {
                    continue; // straight up or down: floor or ceiling
                }
                let d2 = WorldPoint::new(dir[0], dir[1]);
                for &pi in &self.items[self.starts[k] as usize..self.starts[k + 1] as usize] {
                    if self.near[pi as usize] > best.s * len {
                        break;
                    }
                    let pr = &world.prisms[pi as usize];
                    if let Some((s_in, s_out, n_in)) = pr.rect.ray_interval_from(self.local[pi as usize], d2) {
                        if let Some((s, normal)) = hit_prism(pr.z0, pr.z1, s_in, s_out, n_in, h, dir[2]) {
                            if s < best.s {
                                *best = Hit { s, normal, what: surface_hit(pr.surface) };
                            }
                        }
                    }
                }
            }
        }
    }
}

/// The "diamond angle" of direction `d`: 0 at +x, 1 at +y, 2 at −x, 3 at −y, 4 back at +x,
/// growing with the angle (the position along the diamond |x| + |y| = 1).
#[inline]
fn diamond(d: WorldPoint) -> f64 {
    let t = d.y / (d.x.abs() + d.y.abs());
    if d.x >= 0.0 {
        if d.y >= 0.0 {
            t
        } else {
            4.0 + t
        }
    } else {
        2.0 - t
    }
}
