//! A bounding-volume hierarchy over footprints on the floor plane.
//!
//! The simulator's houses are 2.5-D: every wall piece and furniture box is an upright
//! prism (a rectangle on the floor plane extruded between two heights). So one 2-D BVH
//! over their footprints answers every spatial question: which prisms a camera ray
//! crosses (the vertical part is solved exactly per prism), which ones lie within the
//! agent's radius, and whether a sight line is blocked. Built once per scene with
//! median splits on the longer axis; flattened, so a query is a loop over an array.

use crate::geom2d::Aabb;
use topvnav_core::WorldPoint;

const LEAF_SIZE: usize = 2;

#[derive(Debug, Clone)]
struct Node {
    aabb: Aabb,
    /// Leaf: index of the first item in `order`; inner: index of the right child
    /// (the left child is the next node).
    index: u32,
    /// Number of items of a leaf; 0 for an inner node.
    count: u32,
}

/// A flattened 2-D BVH over items identified by their index in the build slice.
#[derive(Debug, Clone)]
pub struct Bvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

impl Bvh {
    /// Builds the hierarchy over the given boxes.
    pub fn build(boxes: &[Aabb]) -> Self {
        let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
        let mut nodes = Vec::with_capacity(boxes.len() * 2);
        if !boxes.is_empty() {
            build_node(boxes, &mut order, 0, boxes.len(), &mut nodes);
        }
        Self { nodes, order }
    }

    /// Calls `visit(item, s_max)` for every item whose box the ray `o + s·d`, `0 ≤ s ≤ s_max`,
    /// crosses (and possibly for other items of the same leaf: the visitor does the exact
    /// test), nearest node first. `visit` returns the new `s_max` (pass the old one to keep
    /// it), which prunes what lies beyond.
    #[inline]
    pub fn ray(&self, o: WorldPoint, d: WorldPoint, mut s_max: f64, mut visit: impl FnMut(usize, f64) -> f64) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = WorldPoint::new(1.0 / d.x, 1.0 / d.y);
        let mut stack = [0u32; 64];
        let mut top = 0usize;
        let mut node = 0usize;
        if self.nodes[0].aabb.ray_hit(o, inv, s_max).is_none() {
            return;
        }
        loop {
            let n = &self.nodes[node];
            if n.count > 0 {
                for &item in &self.order[n.index as usize..(n.index + n.count) as usize] {
                    s_max = visit(item as usize, s_max);
                }
            } else {
                let (l, r) = (node + 1, n.index as usize);
                let hl = self.nodes[l].aabb.ray_hit(o, inv, s_max);
                let hr = self.nodes[r].aabb.ray_hit(o, inv, s_max);
                match (hl, hr) {
                    (Some(a), Some(b)) => {
                        let (first, second) = if a.0 <= b.0 { (l, r) } else { (r, l) };
                        stack[top] = second as u32;
                        top += 1;
                        node = first;
                        continue;
                    }
                    (Some(_), None) => {
                        node = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = r;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop the next node that is still in front of s_max.
            loop {
                if top == 0 {
                    return;
                }
                top -= 1;
                let cand = stack[top] as usize;
                if self.nodes[cand].aabb.ray_hit(o, inv, s_max).is_some() {
                    node = cand;
                    break;
                }
            }
        }
    }

    /// Calls `visit(item)` for every item whose box lies within `r` of `p` (and possibly for
    /// other items of the same leaf: the visitor does the exact test); stops early
    /// when `visit` returns `true`, and then returns `true`.
    pub fn any_within(&self, p: WorldPoint, r: f64, mut visit: impl FnMut(usize) -> bool) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let mut stack = vec![0usize];
        while let Some(node) = stack.pop() {
            let n = &self.nodes[node];
            if n.aabb.distance(p) > r {
                continue;
            }
            if n.count > 0 {
                for &item in &self.order[n.index as usize..(n.index + n.count) as usize] {
                    if visit(item as usize) {
                        return true;
                    }
                }
            } else {
                stack.push(n.index as usize);
                stack.push(node + 1);
            }
        }
        false
    }
}

fn build_node(boxes: &[Aabb], order: &mut [u32], start: usize, end: usize, nodes: &mut Vec<Node>) -> usize {
    let aabb = order[start..end].iter().fold(Aabb::EMPTY, |b, &i| b.union(boxes[i as usize]));
    let me = nodes.len();
    nodes.push(Node { aabb, index: start as u32, count: (end - start) as u32 });
    if end - start <= LEAF_SIZE {
        return me;
    }
    let size = aabb.size();
    let key = |i: &u32| {
        let c = boxes[*i as usize].center();
        if size.x >= size.y {
            c.x
        } else {
            c.y
        }
    };
    let mid = (start + end) / 2;
    order[start..end].select_nth_unstable_by(mid - start, |a, b| key(a).total_cmp(&key(b)));
    build_node(boxes, order, start, mid, nodes);
    let right = build_node(boxes, order, mid, end, nodes);
    nodes[me].index = right as u32;
    nodes[me].count = 0;
    me
}

#[cfg(test)]
mod tests {
    use super::*;
    use topvnav_core::Rng;

    #[test]
    fn queries_match_brute_force() {
        let mut rng = Rng::new(7);
        let boxes: Vec<Aabb> = (0..300)
            .map(|_| {
                let c = WorldPoint::new(rng.range(0.0, 20.0), rng.range(0.0, 20.0));
                Aabb::of_points([c, c + WorldPoint::new(rng.range(0.05, 1.5), rng.range(0.05, 1.5))])
            })
            .collect();
        let bvh = Bvh::build(&boxes);
        for _ in 0..200 {
            let o = WorldPoint::new(rng.range(-1.0, 21.0), rng.range(-1.0, 21.0));
            let a = rng.range(0.0, std::f64::consts::TAU);
            let d = WorldPoint::from_heading(a);
            let mut got = vec![];
            bvh.ray(o, d, 8.0, |i, s| {
                got.push(i);
                s
            });
            got.sort();
            let inv = WorldPoint::new(1.0 / d.x, 1.0 / d.y);
            let want: Vec<usize> = (0..boxes.len()).filter(|&i| boxes[i].ray_hit(o, inv, 8.0).is_some()).collect();
            assert!(want.iter().all(|i| got.contains(i)), "missed: {want:?} not all in {got:?}");
            // Leaves are small, so the candidates stay few.
            assert!(got.len() <= want.len() * 3 + 6, "{} candidates for {} hits", got.len(), want.len());
            let r = rng.range(0.0, 2.0);
            let mut near = vec![];
            bvh.any_within(o, r, |i| {
                near.push(i);
                false
            });
            near.sort();
            let want: Vec<usize> = (0..boxes.len()).filter(|&i| boxes[i].distance(o) <= r).collect();
            assert!(want.iter().all(|i| near.contains(i)), "missed: {want:?} not all in {near:?}");
            assert!(near.len() <= want.len() * 3 + 6);
        }
    }
}
