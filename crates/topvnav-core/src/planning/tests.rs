use super::*;
use crate::perception::map::{cell_flags, walled_area};

#[test]
fn the_path_goes_around_an_obstacle() {
    // A 0.2 m-thick wall across x ∈ [2.9, 3.1] for y < 3.0, leaving a gap at the top
    // (y ∈ [3, 4]).
    let mut map = walled_area(|p| (2.9..3.1).contains(&p.x) && p.y < 3.0);
    let g = map.geometry;
    let planner = Planner::default();
    let from = WorldPoint::new(1.0, 1.0);
    let goal = WorldPoint::new(5.0, 1.0);
    let plan = planner.plan(&map, from, goal, 0.1).unwrap();
    // It must pass above the wall's end at (3, 3) with the agent's clearance.
    assert!(plan.path.iter().any(|p| (p.x - 3.0).abs() < 0.1 && p.y > 3.0 + 0.18));
    // No point is within the radius of the wall.
    for p in &plan.path {
        let dx = (p.x - 3.0).abs() - 0.1;
        let dy = p.y - 3.0;
        let d = if p.y <= 3.0 { dx.max(0.0) } else { dx.max(0.0).hypot(dy) };
        assert!(d >= 0.18 - 0.03, "{p:?} is {d} m from the wall");
    }
    // By hand: up and over the wall end and down again, at least 2·hypot(2, 2.18) ≈ 5.92 m.
    assert!(plan.length > 5.9 && plan.length < 7.0, "{}", plan.length);
    // Closing the gap makes the goal unreachable.
    for i in 0..(g.size * g.size) as usize {
        let c = g.cell_at(i);
        let p = g.center(c);
        if (2.9..3.1).contains(&p.x) && (0.0..4.0).contains(&p.y) {
            map.mark(c, cell_flags::OBSTACLE);
        }
    }
    assert!(planner.plan(&map, from, goal, 0.1).is_none());
}

#[test]
fn the_cost_field_gives_every_goal_the_cost_its_plan_has() {
    // The wall of the first test: the way from (1, 1) to (5, 1) goes over its end.
    let map = walled_area(|p| (2.9..3.1).contains(&p.x) && p.y < 3.0);
    let planner = Planner::default();
    let from = WorldPoint::new(1.0, 1.0);
    let field = planner.costs_from(&map, from).unwrap();
    for (goal, tol) in [((5.0, 1.0), 0.1), ((2.0, 3.5), 0.3), ((4.4, 0.6), 0.3), ((1.0, 1.0), 0.1)] {
        let goal = WorldPoint::new(goal.0, goal.1);
        let plan = planner.plan(&map, from, goal, tol).unwrap();
        let c = field.within(goal, tol);
        assert!((c - plan.cost).abs() < 1e-3, "{goal:?}: field {c}, plan {}", plan.cost);
    }
    // Straight east along the row, 1.5 m through plain floor costs 1.5 (no clearance
    // band there: the nearest obstacle is 0.9 m away, beyond 0.18 + 0.15 m).
    let east = field.at(map.geometry.cell_of(WorldPoint::new(2.5, 1.0)).unwrap());
    assert!((east - 1.5).abs() < 1e-3, "{east}");
    // Inside the wall and off the window: no path.
    assert!(field.at(map.geometry.cell_of(WorldPoint::new(3.0, 1.0)).unwrap()).is_infinite());
    assert!(field.within(WorldPoint::new(-40.0, 1.0), 0.3).is_infinite());
}

#[test]
fn a_door_too_narrow_for_the_body_is_passed_with_the_squeeze_radius() {
    // Two 3 m × 4 m rooms side by side, split by a 0.2 m wall at x ∈ [2.9, 3.1] with a
    // 0.35 m door at y ∈ [1.825, 2.175] (the map's cells: 0.35 m between the obstacle
    // cells' faces). A cell's centre must keep the radius from those faces: the full
    // radius (0.18 m) needs 0.36 m: shut. The squeeze radius (0.13 m) leaves the middle
    // 0.09 m: open, and the path runs straight through the door, from (1, 2) to (5, 2): 4 m
    // (a little more on the 5 cm grid).
    let map = walled_area(|p| (2.9..3.1).contains(&p.x) && !(1.825..2.175).contains(&p.y));
    let (from, goal) = (WorldPoint::new(1.0, 2.0), WorldPoint::new(5.0, 2.0));
    let full = Planner::default();
    assert!(full.plan(&map, from, goal, 0.1).is_none(), "the body does not fit the door");
    let squeeze = full.with_radius(full.config.squeeze_radius);
    let plan = squeeze.plan(&map, from, goal, 0.1).expect("the squeeze body fits");
    assert!(plan.length > 3.85 && plan.length < 4.3, "{}", plan.length);
    assert!(plan.path.iter().any(|p| (p.x - 3.0).abs() < 0.05 && (p.y - 2.0).abs() < 0.05));
}

/// A 50 m × 50 m map centred on the origin, explored, free except where `wall` says.
fn open_floor(wall: impl Fn(WorldPoint) -> bool) -> TopViewMap {
    use crate::perception::map::MapConfig;
    let mut map = TopViewMap::new(MapConfig::default(), WorldPoint::new(0.0, 0.0));
    map.mark_where(|p| cell_flags::EXPLORED | if wall(p) { cell_flags::OBSTACLE } else { cell_flags::FREE });
    map
}

/// The planner with no clearance band: costs are plain metres.
fn geometric() -> Planner {
    Planner::new(PlannerConfig { clearance: 0.0, ..PlannerConfig::default() }, 0.18)
}

#[test]
fn distances_on_open_floor_are_euclidean_within_two_percent_in_every_direction() {
    let map = open_floor(|_| false);
    let field = geometric().costs_from(&map, WorldPoint::new(0.0, 0.0)).unwrap();
    // 20 m away at 0°, the 16-neighbour stencil's worst 13.3°, 26.6°, 30°, 45°, 60°, 100°, 225°:
    // an 8-connected search is 8.2% long at 22.5°, fast marching within about 1%.
    for deg in [0.0f64, 13.28, 22.5, 26.57, 30.0, 45.0, 60.0, 100.0, 225.0] {
        let p = WorldPoint::from_heading(deg.to_radians()) * 20.0;
        let c = map.geometry.cell_of(p).unwrap();
        let exact = map.geometry.center(c).norm();
        let got = field.at(c);
        assert!((got / exact - 1.0).abs() <= 0.02, "{deg}°: {got:.3} m for {exact:.3} m");
    }
}

#[test]
fn the_distance_around_a_wall_end_is_the_two_straight_legs() {
    // A wall x ∈ [4.9, 5.1] for y < 5 (0.2 m thick, ending at y = 5). From (2, 0) to (8, 0)
    // the way leads over its end: the inflated wall (radius 0.18 m) leaves the corners
    // (4.72, 5.18) and (5.28, 5.18), so by hand 2 · hypot(2.72, 5.18) + 0.56 = 12.261 m.
    let map = open_floor(|p| (4.9..5.1).contains(&p.x) && p.y < 5.0);
    let planner = geometric();
    let (from, goal) = (WorldPoint::new(2.0, 0.0), WorldPoint::new(8.0, 0.0));
    let hand = 2.0 * 2.72f64.hypot(5.18) + 0.56;
    let field = planner.costs_from(&map, from).unwrap();
    let got = field.at(map.geometry.cell_of(goal).unwrap());
    assert!((got / hand - 1.0).abs() <= 0.02, "{got:.3} m around the wall, by hand {hand:.3} m");
    // The plan agrees with the field, and its path, pulled taut, is the two legs over the
    // end (on cell centres, so within a few centimetres).
    let plan = planner.plan(&map, from, goal, 0.05).unwrap();
    assert!((plan.cost - field.within(goal, 0.05)).abs() < 1e-3, "{} vs {}", plan.cost, field.within(goal, 0.05));
    assert!(plan.path.iter().any(|p| (p.x - 5.0).abs() < 0.35 && p.y > 5.15));
    assert!((plan.length / hand - 1.0).abs() <= 0.02, "{} m, by hand {hand:.3} m", plan.length);
}
