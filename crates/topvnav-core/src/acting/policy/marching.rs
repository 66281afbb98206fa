//! Fast marching on the planning window: the travel cost from the agent to every cell.
//!
//! The cost field `T` solves the eikonal equation `|∇T| = cost` (Sethian, PNAS 1996) with
//! the first-order upwind scheme: a cell's value comes from its smaller known neighbour
//! along x, `a`, and along y, `b`, with `h` the cell's side times its cost,
//!
//! ```text
//! T = min(a, b) + h                              when |a − b| ≥ h (or one side is unknown)
//! T = (a + b + √(2h² − (a − b)²)) / 2            otherwise
//! ```
//!
//! so that distances follow straight lines in any direction (within about 1% of the
//! Euclidean length on open floor) rather than the eight directions of a grid search (up to
//! 8% longer). Cells are accepted in increasing `T` from a radix heap, which needs the keys
//! to be monotone, as they are here: one pass over the window, no binary heap.

use super::CostWindow;
use crate::map::Cell;

/// A monotone priority queue of non-negative `f32` keys (compared by their bits, which order
/// like the numbers) with `u32` items: a radix heap (Ahuja et al., J. ACM 1990).
pub(super) struct RadixHeap {
    last: u32,
    len: usize,
    buckets: [Vec<(u32, u32)>; 33],
}

impl RadixHeap {
    /// An empty heap.
    pub(super) fn new() -> Self {
        Self { last: 0, len: 0, buckets: std::array::from_fn(|_| Vec::new()) }
    }

    fn bucket(x: u32) -> usize {
        if x == 0 {
            0
        } else {
            32 - x.leading_zeros() as usize
        }
    }

    /// Adds `item` with `key` (≥ 0); a key below the last one popped (a rounding step of
    /// the caller) is raised to it, which keeps the heap valid.
    pub(super) fn push(&mut self, key: f32, item: u32) {
        let k = key.max(0.0).to_bits().max(self.last);
        self.buckets[Self::bucket(k ^ self.last)].push((k, item));
        self.len += 1;
    }

    /// Removes an item with the smallest key.
    pub(super) fn pop(&mut self) -> Option<(f32, u32)> {
        if self.len == 0 {
            return None;
        }
        if self.buckets[0].is_empty() {
            let i = (1..33).find(|&i| !self.buckets[i].is_empty())?;
            let moved = std::mem::take(&mut self.buckets[i]);
            self.last = moved.iter().map(|&(k, _)| k).min()?;
            for (k, item) in moved {
                self.buckets[Self::bucket(k ^ self.last)].push((k, item));
            }
        }
        let (k, item) = self.buckets[0].pop()?;
        self.len -= 1;
        Some((f32::from_bits(k), item))
    }
}

/// Marches from window index `si` over the cell costs `cost` (`f32::INFINITY`: impassable),
/// `cell_m` metres a cell, until a passable cell with `is_goal` is accepted (never, when it
/// is always false: every reachable cell gets its cost). Returns the costs (metres times cell
/// costs; infinite where no path leads) and the goal cell reached. Accepted cells' costs are
/// final, so stopping at a goal leaves them as a full march would.
pub(super) fn march(
    w: &CostWindow,
    cost: &[f32],
    si: usize,
    cell_m: f32,
    is_goal: impl Fn(Cell) -> bool,
) -> (Vec<f32>, Option<usize>) {
    let (rows, cols) = (w.rows as usize, w.cols as usize);
    let n = cost.len();
    let mut t = vec![f32::INFINITY; n];
    let mut known = vec![false; n];
    let mut heap = RadixHeap::new();
    t[si] = 0.0;
    heap.push(0.0, si as u32);
    while let Some((key, i)) = heap.pop() {
        let i = i as usize;
        if known[i] || key > t[i] {
            continue;
        }
        known[i] = true;
        if is_goal(w.cell(i)) && cost[i].is_finite() {
            return (t, Some(i));
        }
        let (r, k) = (i / cols, i % cols);
        let mut visit = |j: usize, jr: usize, jk: usize| {
            if known[j] || cost[j].is_infinite() {
                return;
            }
            let kn = |m: usize| if known[m] { t[m] } else { f32::INFINITY };
            let a = (if jk > 0 { kn(j - 1) } else { f32::INFINITY }).min(if jk + 1 < cols {
                kn(j + 1)
            } else {
                f32::INFINITY
            });
            let b = (if jr > 0 { kn(j - cols) } else { f32::INFINITY }).min(if jr + 1 < rows {
                kn(j + cols)
            } else {
                f32::INFINITY
            });
            let tj = solve(a, b, cell_m * cost[j]);
            if tj < t[j] {
                t[j] = tj;
                heap.push(tj, j as u32);
            }
        };
        if k + 1 < cols {
            visit(i + 1, r, k + 1);
        }
        if k > 0 {
            visit(i - 1, r, k - 1);
        }
        if r + 1 < rows {
            visit(i + cols, r + 1, k);
        }
        if r > 0 {
            visit(i - cols, r - 1, k);
        }
    }
    (t, None)
}

/// The upwind update of a cell from its smaller known neighbours along x (`a`) and y (`b`),
/// its step `h` (the module's equation).
fn solve(a: f32, b: f32, h: f32) -> f32 {
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    if hi - lo >= h {
        lo + h
    } else {
        let d = hi - lo;
        (lo + hi + (2.0 * h * h - d * d).sqrt()) / 2.0
    }
}

/// The cells from the start to `end` by steepest descent of the marched costs `t` over the
/// eight neighbours (never squeezing diagonally between two impassable cells), start first.
pub(super) fn descend(w: &CostWindow, cost: &[f32], t: &[f32], end: usize) -> Vec<usize> {
    let mut path = vec![end];
    let mut i = end;
    while t[i] > 0.0 {
        let c = w.cell(i);
        let mut best = (t[i], i);
        for (dr, dc, _) in super::NEIGHBOURS {
            let Some(j) = w.idx(Cell::new(c.row + dr, c.col + dc)) else { continue };
            if dr != 0 && dc != 0 {
                let a = w.idx(Cell::new(c.row + dr, c.col));
                let b = w.idx(Cell::new(c.row, c.col + dc));
                if a.is_none_or(|a| cost[a].is_infinite()) && b.is_none_or(|b| cost[b].is_infinite()) {
                    continue;
                }
            }
            if t[j] < best.0 {
                best = (t[j], j);
            }
        }
        if best.1 == i {
            break; // a local minimum other than the start: cannot happen for marched costs
        }
        i = best.1;
        path.push(i);
    }
    path.reverse();
    path
}

/// Shortens a path of window cells by pulling it taut: from each kept cell, on to the
/// farthest later cell that a straight line reaches through passable cells no dearer than the
/// dearest of the cells it replaces (so a pulled path never cuts into an obstacle's clearance
/// band it did not already cross). Returns the corners of the taut path, start and end
/// included ([`along`] gives the cells between them).
pub(super) fn pull_string(w: &CostWindow, cost: &[f32], path: &[usize]) -> Vec<usize> {
    let Some(&first) = path.first() else { return Vec::new() };
    let mut out = vec![first];
    let mut anchor = 0;
    while anchor + 1 < path.len() {
        let mut dearest = cost[path[anchor]];
        let mut reach = anchor + 1;
        for j in anchor + 1..path.len() {
            dearest = dearest.max(cost[path[j]]);
            if j > anchor + 1 && !clear_line(w, cost, path[anchor], path[j], dearest) {
                break;
            }
            reach = j;
        }
        out.push(path[reach]);
        anchor = reach;
    }
    out
}

/// The cells along a path of corners, one per cell step along each straight leg.
pub(super) fn along(w: &CostWindow, corners: &[usize]) -> Vec<usize> {
    let mut out: Vec<usize> = corners.first().copied().into_iter().collect();
    for leg in corners.windows(2) {
        let (ca, cb) = (w.cell(leg[0]), w.cell(leg[1]));
        let (dr, dc) = (cb.row - ca.row, cb.col - ca.col);
        let steps = dr.abs().max(dc.abs());
        for s in 1..=steps {
            let f = f64::from(s) / f64::from(steps);
            let c = Cell::new(ca.row + (f64::from(dr) * f).round() as i32, ca.col + (f64::from(dc) * f).round() as i32);
            out.extend(w.idx(c));
        }
    }
    out
}

/// Whether the straight line between the centres of cells `a` and `b` crosses only cells
/// whose cost is finite and at most `limit` (sampled every quarter cell).
fn clear_line(w: &CostWindow, cost: &[f32], a: usize, b: usize, limit: f32) -> bool {
    let (ca, cb) = (w.cell(a), w.cell(b));
    let (dr, dc) = (f64::from(cb.row - ca.row), f64::from(cb.col - ca.col));
    let steps = (dr.abs().max(dc.abs()) * 4.0).ceil() as i32;
    (1..steps).all(|s| {
        let f = f64::from(s) / f64::from(steps);
        let c = Cell::new(
            (f64::from(ca.row) + dr * f + 0.5).floor() as i32,
            (f64::from(ca.col) + dc * f + 0.5).floor() as i32,
        );
        w.idx(c).is_some_and(|i| cost[i] <= limit)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_radix_heap_pops_in_key_order() {
        let mut h = RadixHeap::new();
        let keys = [3.5f32, 0.25, 7.0, 0.25, 1.0, 100.0, 2.5];
        for (i, &k) in keys.iter().enumerate() {
            h.push(k, i as u32);
        }
        let mut got = Vec::new();
        while let Some((k, _)) = h.pop() {
            got.push(k);
            if k == 1.0 {
                h.push(1.5, 99); // a push between pops, above the last key
            }
        }
        assert_eq!(got, vec![0.25, 0.25, 1.0, 1.5, 2.5, 3.5, 7.0, 100.0]);
    }

    #[test]
    fn the_update_is_the_eikonal_solution() {
        // One known neighbour: a step of h.
        assert_eq!(solve(2.0, f32::INFINITY, 0.5), 2.5);
        // Two equal neighbours: a + h/√2 (the front crosses the cell diagonally).
        let t = solve(1.0, 1.0, 1.0);
        assert!((t - (1.0 + std::f32::consts::FRAC_1_SQRT_2)).abs() < 1e-6, "{t}");
        // And the solution satisfies (T − a)² + (T − b)² = h².
        let (a, b, h) = (1.0f32, 1.4f32, 1.0f32);
        let t = solve(a, b, h);
        assert!(((t - a).powi(2) + (t - b).powi(2) - h * h).abs() < 1e-5, "{t}");
    }
}
