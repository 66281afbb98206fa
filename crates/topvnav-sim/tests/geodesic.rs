//! Geodesic distances on the navigability grid against hand computation.

mod common;
use common::*;
use topvnav_core::WorldPoint;
use topvnav_sim::navgrid::NAV_MARGIN;
use topvnav_sim::{NavGrid, World};

/// Length of the shortest path from `s` to `t` that wraps around a disc of radius `rho`
/// centred on `c` (tangent, arc, tangent), the path bending around the disc's side
/// between angles `from` and `to` (counter-clockwise).
fn wrap_length(s: WorldPoint, t: WorldPoint, c: WorldPoint, rho: f64) -> f64 {
    let (ds, dt) = (s.distance(c), t.distance(c));
    let tangent = (ds * ds - rho * rho).sqrt() + (dt * dt - rho * rho).sqrt();
    // Tangent points: the path leaves S's direction and arrives at T's direction around c.
    let a_s = (s - c).y.atan2((s - c).x) + (rho / ds).acos();
    let a_t = (t - c).y.atan2((t - c).x) - (rho / dt).acos();
    let mut arc = a_t - a_s;
    while arc < 0.0 {
        arc += std::f64::consts::TAU;
    }
    tangent + rho * arc
}

#[test]
fn l_shaped_corridor_matches_the_hand_computed_length() {
    // A corridor 1.2 m wide (wall centre lines): east along y ∈ [0, 1.2], then north along
    // x ∈ [6.8, 8]. The inner corner's wall material ends at (6.85, 1.15) (both inner walls
    // are 0.1 m thick around their centre lines at y = 1.2 and x = 6.8); the agent's
    // centre keeps radius + margin from it, so the shortest path is tangent – arc – tangent
    // around a disc of that radius at the corner.
    let world =
        World::new(closed_room(&[(0.0, 0.0), (8.0, 0.0), (8.0, 8.0), (6.8, 8.0), (6.8, 1.2), (0.0, 1.2)], vec![]));
    let radius = 0.18;
    let grid = NavGrid::build(&world, radius, 0.88, 0.05);
    let s = p(1.025, 0.575);
    let t = p(7.425, 7.025);
    let rho = radius + NAV_MARGIN;
    let want = wrap_length(s, t, p(6.85, 1.15), rho);
    // By hand: tangents 5.8504 + 5.9002, arc 0.185 × 1.4378 rad = 0.266: 12.017 m.
    assert!((want - 12.017).abs() < 0.002, "{want}");
    let field = grid.distance_field(&[grid.cell_of(t).unwrap()]);
    let got = f64::from(field.at_point(&grid, s));
    assert!((got - want).abs() / want < 0.02, "grid geodesic {got:.3} vs hand-computed {want:.3}");
    // A* with an admissible heuristic finds the same distance.
    let mut goal = vec![false; grid.nx as usize * grid.ny as usize];
    goal[grid.index(grid.cell_of(t).unwrap())] = true;
    let astar = grid.geodesic(grid.cell_of(s).unwrap(), &goal, |q| q.distance(t) - 0.05).unwrap();
    assert!((astar - got).abs() < 1e-3, "A* {astar} vs Dijkstra {got}");
}

#[test]
fn straight_line_distances_in_an_open_room_are_near_exact() {
    let world = World::new(closed_room(&[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)], vec![]));
    let grid = NavGrid::build(&world, 0.18, 0.88, 0.05);
    let t = grid.cell_of(p(5.025, 5.025)).unwrap();
    let field = grid.distance_field(&[t]);
    let c = grid.center(t);
    for (dx, dy) in [(3.0, 0.0), (2.0, 2.0), (3.0, 1.0), (1.0, 3.7), (-2.5, 3.9)] {
        let q = c + WorldPoint::new(dx, dy);
        let want = f64::hypot(dx, dy);
        let got = f64::from(field.at_point(&grid, q));
        assert!((got - want).abs() / want < 0.014, "({dx}, {dy}): {got} vs {want}");
    }
    // Cells closer than the radius to a wall are not navigable; others are.
    assert!(!grid.is_navigable_at(p(0.2, 5.0)));
    assert!(grid.is_navigable_at(p(0.3, 5.0)));
}

#[test]
fn a_wall_with_a_door_is_passed_through_the_door() {
    // Two rooms split by a wall at x = 4 with a 0.9 m door centred at y = 1.0.
    let mut scene = closed_room(&[(0.0, 0.0), (8.0, 0.0), (8.0, 4.0), (0.0, 4.0)], vec![]);
    scene.walls.push(topvnav_sim::scene::Wall { from: p(4.0, 0.0), to: p(4.0, 4.0), thickness: None });
    scene.doors.push(topvnav_sim::scene::Door { center: p(4.0, 1.0), width: 0.9, height: 2.1 });
    scene.validate().unwrap();
    let world = World::new(scene);
    let grid = NavGrid::build(&world, 0.18, 0.88, 0.05);
    let (s, t) = (p(2.025, 3.025), p(6.025, 3.025));
    let field = grid.distance_field(&[grid.cell_of(t).unwrap()]);
    let got = f64::from(field.at_point(&grid, s));
    // Through the door: down to (4, ~1.2) and back up: at least 2 × hypot(2, 1.8) = 5.38 m.
    let floor = 2.0 * 2.0f64.hypot(3.025 - 1.0 - 0.45 + 0.185);
    assert!(got > floor - 0.1 && got < floor * 1.03, "{got} vs ≈{floor}");
}

#[test]
fn a_bed_whose_nearest_corner_hides_behind_a_wall_end_is_still_in_view() {
    // A 6 m × 4 m room with a wall piece along x = 3 from y = 0 to 2.3 (material
    // x ∈ [2.95, 3.05]); a bed west of it, x ∈ [1.0, 2.9], y ∈ [0.8, 2.2].
    let mut scene = closed_room(&[(0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0)], vec![]);
    scene.walls.push(topvnav_sim::scene::Wall { from: p(3.0, 0.0), to: p(3.0, 2.3), thickness: None });
    scene.objects.push(block(1, topvnav_core::Category::Bed, (1.95, 1.5), [1.9, 1.4, 0.5]));
    let world = World::new(scene);
    let (reach, eye) = (1.0, 0.88);
    // Standing just past the wall's end at (3.1, 2.5): the bed's nearest corner (2.9, 2.2),
    // 0.36 m away, is behind the wall's end (the line crosses x = 3 at y = 2.23 < 2.3)...
    let at = p(3.1, 2.5);
    assert!((world.object_distance(0, at) - 0.13f64.sqrt()).abs() < 1e-9);
    assert!(world.wall_between(at, world.object_nearest_point(0, at), eye));
    // ...but its edge at (2.5, 2.2), 0.67 m away, is in plain view (the line crosses
    // x = 3 at y = 2.45, past the wall's end): the bed is within 1 m and in view.
    assert!(!world.wall_between(at, p(2.5, 2.2), eye));
    assert!(world.object_in_view(0, at, reach, eye));
    // Within 0.37 m lies only the corner's hidden end of the edge, x ≥ 2.883 (its lines
    // cross y = 2.3 at x ≥ 2.955, inside the wall's end).
    assert!(!world.object_in_view(0, at, 0.37, eye));
    // On the far side of the wall, 0.6 m from the bed, every line to it crosses the wall.
    assert!(!world.object_in_view(0, p(3.5, 1.0), reach, eye));
}
