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
//! 8% longer). Cells are accepted in increasing `T` (to a quarter of a cell) from a ring of
//! buckets: one pass over the window, O(1) a cell, no heap.

use super::CostWindow;
use crate::perception::map::Cell;
use crate::queue::BucketQueue;

/// Marches from window index `si` over the cell costs `cost` (`f32::INFINITY`: impassable),
/// `cell_m` metres a cell, until one of the window cells `goals` is accepted (never, when
/// there are none: every reachable cell gets its cost). Returns the costs (metres times cell
/// costs; infinite where no path leads) and the goal cell reached. Accepted cells' costs are
/// final, so stopping at a goal leaves them as a full march would.
///
/// Cells wait in buckets a quarter of a cell's side wide (in cost), taken in order and each
/// first-in first-out (the "untidy" queue of Yatziv et al., J. Comput. Phys. 2006): cells of
/// one bucket may be accepted out of order by less than its width, which keeps the error far
/// below the scheme's own, and every step costs O(1).
pub(super) fn march(
    w: &CostWindow,
    cost: &[f32],
    si: usize,
    cell_m: f32,
    goals: &[usize],
) -> (Vec<f32>, Option<usize>) {
    let (rows, cols) = (w.rows as usize, w.cols as usize);
    // A border of impassable cells round the window: neighbours need no bounds checks. Each
    // cell holds its cost so far `t` next to its step `h` (its side times its cost), so one
    // cache line serves both. An accepted cell's `t` carries the sign bit (−0.0 for the
    // start), so one load tells both whether it is final and what it is; impassable cells
    // (the border included) start final at −∞: never updated, read by their neighbours as
    // unknown.
    let pw = cols + 2;
    let pad = |i: usize| (i / cols + 1) * pw + i % cols + 1;
    let mut c = vec![Marching { t: f32::NEG_INFINITY, h: f32::INFINITY }; (rows + 2) * pw];
    let mut max_step: f32 = cell_m;
    for r in 0..rows {
        let row = &mut c[(r + 1) * pw + 1..(r + 1) * pw + 1 + cols];
        for (x, &k) in row.iter_mut().zip(&cost[r * cols..(r + 1) * cols]) {
            x.h = cell_m * k;
            if x.h.is_finite() {
                x.t = f32::INFINITY;
                max_step = max_step.max(x.h);
            }
        }
    }
    let final_value = |x: f32| if x.is_sign_negative() { -x } else { f32::INFINITY };
    let mut is_goal = vec![false; if goals.is_empty() { 0 } else { c.len() }];
    for &g in goals {
        is_goal[pad(g)] = true;
    }
    let mut queue = BucketQueue::new(cell_m * 0.25, max_step);
    let ps = pad(si);
    c[ps].t = 0.0;
    queue.push(0.0, ps as u32);
    let mut found = None;
    while let Some(i) = queue.pop() {
        let i = i as usize;
        let ti = c[i].t;
        if ti.is_sign_negative() {
            continue;
        }
        c[i].t = -ti;
        if !is_goal.is_empty() && is_goal[i] {
            found = Some((i / pw - 1) * cols + (i % pw - 1));
            break;
        }
        // Each neighbour `j` with the step to its other neighbours across the axis it shares
        // with this cell; along that axis its smaller known neighbour is this cell or the
        // cell beyond it, `2j − i`.
        for (j, across) in [(i + 1, pw), (i - 1, pw), (i + pw, 1), (i - pw, 1)] {
            let Marching { t: tj_now, h: hj } = c[j];
            // Final (or impassable), or already as low as this cell could make it.
            if tj_now.is_sign_negative() || tj_now <= ti {
                continue;
            }
            let along = ti.min(final_value(c[j + j - i].t));
            let other = final_value(c[j - across].t).min(final_value(c[j + across].t));
            let tj = solve(along, other, hj);
            if tj < tj_now {
                c[j].t = tj;
                // A cell already queued in the bucket its lower cost falls in keeps its place:
                // it is taken from there no later, and reads its cost when taken.
                if tj_now.is_infinite() || queue.bucket_of(tj) != queue.bucket_of(tj_now) {
                    queue.push(tj, j as u32);
                }
            }
        }
    }
    let mut out = vec![f32::INFINITY; rows * cols];
    for r in 0..rows {
        for (o, x) in out[r * cols..(r + 1) * cols].iter_mut().zip(&c[(r + 1) * pw + 1..(r + 1) * pw + 1 + cols]) {
            *o = x.t.abs();
        }
    }
    (out, found)
}

/// A cell of the march: its cost so far (negative once accepted) and its step.
#[derive(Clone, Copy)]
struct Marching {
    t: f32,
    h: f32,
}

/// The upwind update of a cell from its smaller known neighbours along x (`a`) and y (`b`),
/// its step `h` (the module's equation); symmetric in `a` and `b`, so either axis may come
/// first.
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
    use crate::rng::Rng;

    /// The march as first written: costs and steps in two arrays, impassable cells tested
    /// by their step, and a new queue entry for every lowered cost. The march above must
    /// give the same costs, bit for bit, and stop at the same goal.
    fn reference_march(
        cost: &[f32],
        (rows, cols): (usize, usize),
        si: usize,
        cell_m: f32,
        goals: &[usize],
    ) -> (Vec<f32>, Option<usize>) {
        let pw = cols + 2;
        let pad = |i: usize| (i / cols + 1) * pw + i % cols + 1;
        // Steps over the window with a border of ∞, built cell by cell.
        let inside = |j: usize| (1..=rows).contains(&(j / pw)) && (1..=cols).contains(&(j % pw));
        let h: Vec<f32> = (0..(rows + 2) * pw)
            .map(|j| if inside(j) { cell_m * cost[(j / pw - 1) * cols + j % pw - 1] } else { f32::INFINITY })
            .collect();
        let max_step = h.iter().copied().filter(|x| x.is_finite()).fold(cell_m, f32::max);
        let mut t = vec![f32::INFINITY; h.len()];
        let final_value = |x: f32| if x.is_sign_negative() { -x } else { f32::INFINITY };
        let is_goal: Vec<bool> = (0..h.len()).map(|i| goals.iter().any(|&g| pad(g) == i)).collect();
        let mut queue = BucketQueue::new(cell_m * 0.25, max_step);
        t[pad(si)] = 0.0;
        queue.push(0.0, pad(si) as u32);
        let mut found = None;
        while let Some(i) = queue.pop() {
            let i = i as usize;
            if t[i].is_sign_negative() {
                continue;
            }
            t[i] = -t[i];
            if is_goal[i] {
                found = Some((i / pw - 1) * cols + (i % pw - 1));
                break;
            }
            let ti = -t[i];
            for j in [i + 1, i - 1, i + pw, i - pw] {
                if t[j].is_sign_negative() || t[j] <= ti || h[j].is_infinite() {
                    continue;
                }
                let a = final_value(t[j - 1]).min(final_value(t[j + 1]));
                let b = final_value(t[j - pw]).min(final_value(t[j + pw]));
                let tj = solve(a, b, h[j]);
                if tj < t[j] {
                    t[j] = tj;
                    queue.push(tj, j as u32);
                }
            }
        }
        ((0..rows * cols).map(|i| t[pad(i)].abs()).collect(), found)
    }

    #[test]
    fn the_march_gives_the_reference_costs_bit_for_bit() {
        let mut rng = Rng::new(19);
        for case in 0..40 {
            let (rows, cols) = (rng.int_in(3, 90) as i32, rng.int_in(3, 90) as i32);
            // Free floor, unknown cells, clearance bands, walls, the escape hatch's cost.
            let levels = [1.0, 1.0, 1.0, 2.0, 4.0, 8.0, f32::INFINITY];
            let cost: Vec<f32> = (0..rows * cols).map(|_| levels[rng.below(levels.len())]).collect();
            let w = CostWindow { r0: 0, c0: 0, rows, cols };
            let si = rng.below(cost.len());
            let goals: Vec<usize> =
                if case % 2 == 0 { Vec::new() } else { (0..3).map(|_| rng.below(cost.len())).collect() };
            let cell_m = [0.05f32, 0.1, 0.25][case % 3];
            let (got, found) = march(&w, &cost, si, cell_m, &goals);
            let (want, want_found) = reference_march(&cost, (rows as usize, cols as usize), si, cell_m, &goals);
            assert_eq!(found, want_found, "case {case}");
            let same = got.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "case {case}: costs differ from the reference");
            assert!(
                got.iter().filter(|x| x.is_finite()).count() > 1 || goals.contains(&si),
                "case {case}: nothing reached"
            );
        }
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
