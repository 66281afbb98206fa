//! Openings in the plan's walls: doors joining every room, windows in outer walls.

use super::plan::{snap, PlanWall};
use crate::scene::{Door, Wall, Window};
use topvnav_core::Rng;

/// Width of an interior door, metres: real interior doors are 0.7–0.9 m wide.
pub(super) const DOOR_WIDTH: (f64, f64) = (0.75, 0.95);

/// Width of a closet's door, metres.
pub(super) const CLOSET_DOOR_WIDTH: (f64, f64) = (0.7, 0.8);

/// How two rooms may be joined by a door.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Joining {
    /// Joined first (a corridor and the rooms along it, a closet and its bedroom).
    First,
    /// Joined where the spanning tree needs it, and now and then to close a loop.
    Any,
    /// Never joined (a closet and any room but its own).
    Never,
}

/// Doors along a random spanning tree of the room adjacency graph (pairs that `joining` puts
/// `First` before the others), plus a few loops; rooms already `open` to each other (an
/// open-plan living area) count as joined. `narrow` rooms get closet-sized doors.
pub(super) fn place_doors(
    rng: &mut Rng,
    walls: &[PlanWall],
    n_rooms: usize,
    open: &[(usize, usize)],
    joining: impl Fn(usize, usize) -> Joining,
    narrow: impl Fn(usize) -> bool,
) -> Vec<Door> {
    let mut candidates: Vec<(usize, usize, usize)> = walls
        .iter()
        .enumerate()
        .filter_map(|(i, w)| match w.sides {
            (Some(a), Some(b)) if w.wall.length() >= 1.4 && joining(a, b) != Joining::Never => Some((i, a, b)),
            _ => None,
        })
        .collect();
    rng.shuffle(&mut candidates);
    candidates.sort_by_key(|&(_, a, b)| joining(a, b));
    let width = |a: usize, b: usize| if narrow(a) || narrow(b) { CLOSET_DOOR_WIDTH } else { DOOR_WIDTH };
    let mut parent: Vec<usize> = (0..n_rooms).collect();
    fn find(p: &mut [usize], x: usize) -> usize {
        let mut r = x;
        while p[r] != r {
            r = p[r];
        }
        p[x] = r;
        r
    }
    let mut doors = Vec::new();
    let mut joined = std::collections::BTreeSet::new();
    for &(a, b) in open {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        parent[ra] = rb;
        joined.insert((a.min(b), a.max(b)));
    }
    for &(wi, a, b) in &candidates {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra] = rb;
            joined.insert((a.min(b), a.max(b)));
            doors.push(door_on(rng, &walls[wi].wall, width(a, b)));
        }
    }
    for &(wi, a, b) in &candidates {
        let loop_ok = !narrow(a) && !narrow(b);
        if loop_ok && !joined.contains(&(a.min(b), a.max(b))) && rng.chance(0.25) {
            joined.insert((a.min(b), a.max(b)));
            doors.push(door_on(rng, &walls[wi].wall, width(a, b)));
        }
    }
    doors
}

/// Windows in outer walls (walls with a room on one side only): one in 70% of those at
/// least 1.6 m long, 0.8–1.8 m wide, at least 0.3 m from the wall's ends.
pub(super) fn place_windows(rng: &mut Rng, walls: &[PlanWall]) -> Vec<Window> {
    let mut out = Vec::new();
    for w in walls {
        let outer = matches!(w.sides, (Some(_), None) | (None, Some(_)));
        let len = w.wall.length();
        if !outer || len < 1.6 || !rng.chance(0.7) {
            continue;
        }
        let width = snap(rng.range(0.8, (len - 0.6).min(1.8)));
        let margin = 0.3 + width / 2.0;
        let t = if len - 2.0 * margin > 0.0 { snap(rng.range(margin, len - margin)) } else { len / 2.0 };
        let t = t.clamp(width / 2.0 + 0.05, len - width / 2.0 - 0.05);
        out.push(Window { center: w.wall.from + (w.wall.to - w.wall.from) * (t / len), width, sill: 0.9, top: 2.1 });
    }
    out
}

/// A door of a width drawn from `(lo, hi)` (to 5 cm) somewhere along `wall`, clear of its ends.
fn door_on(rng: &mut Rng, wall: &Wall, (lo, hi): (f64, f64)) -> Door {
    let len = wall.length();
    let width = ((rng.range(lo, hi) * 20.0).round() / 20.0).min(len - 0.4);
    let margin = 0.2 + width / 2.0;
    let t = if len - 2.0 * margin > 0.0 { rng.range(margin, len - margin) } else { len / 2.0 };
    let t = snap(t).clamp(width / 2.0 + 0.05, len - width / 2.0 - 0.05);
    Door { center: wall.from + (wall.to - wall.from) * (t / len), width, height: 2.1 }
}
