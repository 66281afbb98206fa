//! Procedural houses: from a seed, a plausible multi-room house.
//!
//! The floor plan is a binary space partition of a rectangle into 4–22 rooms (HM3D's homes
//! have 5–30), sometimes with two neighbouring cells merged into one L- or T-shaped room, in
//! half the larger houses along a corridor that the rooms open onto, with closets in some
//! bedrooms and, in half the houses, an open-plan area where two of the living room, kitchen
//! and dining room meet without a wall. Room types follow
//! size (the living room is the largest room, bathrooms and laundries the smallest);
//! doors (0.75–0.95 m wide, closets' 0.7–0.8 m, as real interior doors) join the rooms along a
//! random spanning tree of the adjacency graph plus a few extra loops, so every room is
//! reachable. Most outer walls get a window (sill at 0.9 m,
//! top at 2.1 m): the camera sees out, the agent cannot pass. Each room is furnished from its
//! room type's [`Furnishing`], read from `data/furnishing.toml`: statistics of furnished real
//! floor plans (3D-FRONT) where they exist, cited estimates elsewhere, with the atypical
//! placements real homes have (tvs and desks in bedrooms, dining tables in living rooms). The
//! room layout is informative about where an object is, as in real homes, but the built-in
//! reasoner's commonsense is its own and does not copy these numbers. Objects never overlap in
//! 3-D, never cross a wall and keep doors clear.

mod furnish;
pub mod furnishing;

pub use furnishing::{prior_of, Furnishing, Item, Placement, Shape};

mod openings;
mod plan;

use crate::geom2d::OrientedRect;
use crate::scene::{Room, RoomType, Scene, SCENE_FORMAT};
use furnish::furnish;
use openings::{place_doors, place_windows, Joining};
use plan::{carve_closet, group_area, l_shaped_pair, outline, partition, walls_of, PlanWall, Rect};
use topvnav_core::Rng;

/// Thickness of every generated wall, metres.
const WALL_THICKNESS: f64 = 0.1;
/// Height of every generated wall, metres.
const WALL_HEIGHT: f64 = 2.6;
/// Share of houses with a corridor the rooms open onto (houses of 7 rooms or more).
const CORRIDOR_SHARE: f64 = 0.5;
/// Share of bedrooms with a closet in a corner.
const CLOSET_SHARE: f64 = 0.5;
/// Share of houses whose living room, kitchen or dining room share an open-plan area.
const OPEN_PLAN_SHARE: f64 = 0.5;

/// How many rooms a house has before closets: HM3D's scenes have 5–30 rooms (Ramakrishnan et
/// al., NeurIPS 2021 datasets track); here three in four houses have 4–12 and the rest 13–22.
fn house_size(rng: &mut Rng) -> usize {
    if rng.chance(0.75) {
        rng.int_in(4, 12)
    } else {
        rng.int_in(13, 22)
    }
}

/// Generates the house of `seed`. The same seed gives the same scene, byte for byte.
pub fn generate_house(seed: u64) -> Scene {
    let mut rng = Rng::derive(seed, "house");
    let n_rooms = house_size(&mut rng);
    let corridor = n_rooms >= 7 && rng.chance(CORRIDOR_SHARE);
    let merge = n_rooms >= 5 && rng.chance(0.45);
    let leaves = n_rooms + usize::from(merge);
    let (mut rects, hall) = partition(&mut rng, leaves, corridor);
    // Rooms as groups of rectangles.
    let mut groups: Vec<Vec<usize>> = (0..rects.len()).map(|i| vec![i]).collect();
    if merge {
        if let Some((a, b)) = l_shaped_pair(&rects, &mut rng, hall) {
            groups.retain(|g| g[0] != a && g[0] != b);
            groups.push(vec![a, b]);
        }
    }
    groups.sort_by(|a, b| group_area(&rects, b).total_cmp(&group_area(&rects, a)));
    // The corridor is a hallway whatever its size; the other rooms are typed by size.
    let hall_group = hall.and_then(|h| groups.iter().position(|g| g == &[h]));
    let mut typed = room_types(&mut rng, groups.len() - usize::from(hall_group.is_some())).into_iter();
    let mut types: Vec<RoomType> = (0..groups.len())
        .map(|gi| if Some(gi) == hall_group { RoomType::Hallway } else { typed.next().unwrap_or(RoomType::Bedroom) })
        .collect();
    let bedroom_of = add_closets(&mut Rng::derive(seed, "closets"), &mut rects, &mut groups, &mut types);
    let room_of_rect = {
        let mut m = vec![0usize; rects.len()];
        for (gi, g) in groups.iter().enumerate() {
            for &r in g {
                m[r] = gi;
            }
        }
        m
    };
    let rooms: Vec<Room> = groups
        .iter()
        .zip(&types)
        .map(|(g, &t)| Room { room_type: t, polygon: outline(&g.iter().map(|&i| rects[i]).collect::<Vec<_>>()) })
        .collect();
    let mut walls = walls_of(&rects, &room_of_rect);
    let open = open_plan(&mut Rng::derive(seed, "open plan"), &mut walls, &types);
    let closet_of = |r: usize| types[r] == RoomType::Closet;
    let joining = |a: usize, b: usize| match (closet_of(a), closet_of(b)) {
        (true, true) => Joining::Never,
        (true, false) | (false, true) => {
            let (c, other) = if closet_of(a) { (a, b) } else { (b, a) };
            if bedroom_of.get(&c) == Some(&other) {
                Joining::First
            } else {
                Joining::Never
            }
        }
        _ if hall_group.is_some_and(|h| h == a || h == b) => Joining::First,
        _ => Joining::Any,
    };
    let doors = place_doors(&mut rng, &walls, rooms.len(), &open.pairs, joining, closet_of);
    let windows = place_windows(&mut Rng::derive(seed, "windows"), &walls);
    let mut scene = Scene {
        format: SCENE_FORMAT.to_string(),
        name: format!("procgen-{seed}"),
        wall_height: WALL_HEIGHT,
        wall_thickness: WALL_THICKNESS,
        rooms,
        walls: walls.iter().map(|w| w.wall.clone()).collect(),
        doors,
        windows,
        objects: Vec::new(),
        obstacles: Vec::new(),
    };
    furnish(&mut scene, &open.passages, &mut Rng::derive(seed, "furniture"));
    scene
}

/// Closets carved into the corners of some bedrooms (single-rectangle ones large enough);
/// each closet is a room of its own, listed after the others. Returns each closet's bedroom,
/// by room index.
fn add_closets(
    rng: &mut Rng,
    rects: &mut Vec<Rect>,
    groups: &mut Vec<Vec<usize>>,
    types: &mut Vec<RoomType>,
) -> std::collections::BTreeMap<usize, usize> {
    let mut bedroom_of = std::collections::BTreeMap::new();
    for gi in 0..groups.len() {
        if types[gi] != RoomType::Bedroom || groups[gi].len() != 1 || !rng.chance(CLOSET_SHARE) {
            continue;
        }
        let r = groups[gi][0];
        if let Some(([a, b], closet)) = carve_closet(rng, rects[r]) {
            rects[r] = a;
            rects.push(b);
            groups[gi].push(rects.len() - 1);
            rects.push(closet);
            groups.push(vec![rects.len() - 1]);
            types.push(RoomType::Closet);
            bedroom_of.insert(groups.len() - 1, gi);
        }
    }
    bedroom_of
}

/// Rooms that share an open-plan area, and the clear passages across each opening.
#[derive(Debug, Default)]
struct OpenPlan {
    /// Pairs of rooms with no wall between them.
    pairs: Vec<(usize, usize)>,
    /// Floor kept clear across each removed wall, as doors keep theirs.
    passages: Vec<OrientedRect>,
}

/// In some houses, the walls between two of the living room, the kitchen and the dining room
/// go: one open-plan area, as real homes have.
fn open_plan(rng: &mut Rng, walls: &mut Vec<PlanWall>, types: &[RoomType]) -> OpenPlan {
    use RoomType::*;
    let social = |r: usize| matches!(types[r], LivingRoom | Kitchen | DiningRoom);
    let mut pairs: Vec<(usize, usize)> = walls
        .iter()
        .filter_map(|w| match w.sides {
            (Some(a), Some(b)) if social(a) && social(b) && types[a] != types[b] && w.wall.length() >= 1.4 => {
                Some((a.min(b), a.max(b)))
            }
            _ => None,
        })
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let mut out = OpenPlan::default();
    if pairs.is_empty() || !rng.chance(OPEN_PLAN_SHARE) {
        return out;
    }
    let Some(&(a, b)) = rng.choose(&pairs) else { return out };
    walls.retain(|w| {
        let between = matches!(w.sides, (Some(x), Some(y)) if (x.min(y), x.max(y)) == (a, b));
        if between {
            let (from, to) = (w.wall.from, w.wall.to);
            let yaw = (to - from).y.atan2((to - from).x);
            let width = (from.distance(to) - 0.2).clamp(0.5, 1.5);
            out.passages.push(OrientedRect::new(from + (to - from) * 0.5, (width, 2.0), yaw));
        }
        !between
    });
    out.pairs.push((a, b));
    out
}

/// Room types for `n` rooms sorted by decreasing area.
fn room_types(rng: &mut Rng, n: usize) -> Vec<RoomType> {
    use RoomType::*;
    let mut types = vec![LivingRoom, Kitchen, Bedroom, Bathroom];
    let mut extra = vec![DiningRoom, Bedroom, Office, Bathroom, Hallway, Laundry, Gym, Bedroom];
    rng.shuffle(&mut extra);
    types.extend(extra.into_iter().take(n.saturating_sub(4)));
    // Larger homes: more bedrooms and bathrooms above all, now and then a second living room.
    const MORE: [RoomType; 10] =
        [Bedroom, Bedroom, Bedroom, Bathroom, Bathroom, Office, Hallway, LivingRoom, Gym, Laundry];
    while types.len() < n {
        types.push(MORE[rng.below(MORE.len())]);
    }
    types.truncate(n);
    // Typical sizes decide which room gets which type; jitter keeps houses varied.
    let typical = |t: RoomType| match t {
        LivingRoom => 30.0,
        DiningRoom => 15.0,
        Kitchen => 14.0,
        Bedroom => 14.0,
        Gym => 13.0,
        Office => 11.0,
        Hallway => 9.0,
        Laundry => 6.0,
        Bathroom => 5.0,
        Closet => 2.0,
    };
    let mut keyed: Vec<(f64, RoomType)> = types.into_iter().map(|t| (typical(t) + rng.range(-3.0, 3.0), t)).collect();
    keyed.sort_by(|a, b| b.0.total_cmp(&a.0));
    keyed.into_iter().map(|(_, t)| t).collect()
}
