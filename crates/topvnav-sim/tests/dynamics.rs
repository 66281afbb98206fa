//! Agent dynamics: step length, turns, tilt limits, walls.

mod common;
use common::*;
use topvnav_core::{Action, Category, Pose};
use topvnav_sim::dynamics::{apply, AgentState, BodyConfig};
use topvnav_sim::World;

fn room() -> World {
    World::new(closed_room(
        &[(0.0, 0.0), (7.05, 0.0), (7.05, 10.0), (0.0, 10.0)],
        vec![block(1, Category::Cabinet, (3.0, 8.0), [1.0, 1.0, 0.9])],
    ))
}

fn state(x: f64, y: f64, heading_deg: f64) -> AgentState {
    AgentState { pose: Pose::new(p(x, y), heading_deg.to_radians()), pitch: 0.0 }
}

#[test]
fn a_step_forward_moves_a_quarter_metre_along_the_heading() {
    let world = room();
    let cfg = BodyConfig::default();
    let mut s = state(2.0, 2.0, 30.0);
    let out = apply(&world, &cfg, &mut s, Action::MoveForward);
    assert!((out.moved - 0.25).abs() < 1e-12 && !out.collided);
    assert!((s.pose.position.x - (2.0 + 0.25 * 30f64.to_radians().cos())).abs() < 1e-12);
    assert!((s.pose.position.y - (2.0 + 0.25 * 30f64.to_radians().sin())).abs() < 1e-12);
}

#[test]
fn twelve_turns_come_back_to_the_start_heading() {
    let world = room();
    let cfg = BodyConfig::default();
    for turn in [Action::TurnLeft, Action::TurnRight] {
        let mut s = state(2.0, 2.0, 75.0);
        for k in 1..=12 {
            apply(&world, &cfg, &mut s, turn);
            if k == 3 {
                let want = if turn == Action::TurnLeft { 165.0 } else { -15.0 };
                assert!((s.pose.heading.to_degrees() - want).abs() < 1e-9);
            }
        }
        assert!((s.pose.heading.to_degrees() - 75.0).abs() < 1e-9, "{}", s.pose.heading.to_degrees());
        assert_eq!(s.pose.position, p(2.0, 2.0));
    }
}

#[test]
fn walking_into_a_wall_stops_at_the_wall_and_never_crosses() {
    let world = room();
    let cfg = BodyConfig::default();
    let mut s = state(5.0, 5.0, 0.0);
    let mut collided = 0;
    for _ in 0..20 {
        let out = apply(&world, &cfg, &mut s, Action::MoveForward);
        collided += usize::from(out.collided);
        // The wall's face is at x = 7.0; the body's edge never passes it.
        assert!(s.pose.position.x + cfg.radius <= 7.0 + 1e-9);
    }
    // It got within a centimetre of touching.
    assert!(s.pose.position.x > 7.0 - cfg.radius - 0.011, "{}", s.pose.position.x);
    assert!(collided >= 12);
    // Diagonal approaches and furniture stop it too.
    let mut s = state(3.0, 6.0, 90.0);
    for _ in 0..20 {
        apply(&world, &cfg, &mut s, Action::MoveForward);
    }
    // The cabinet's south face is at y = 7.5.
    assert!(s.pose.position.y + cfg.radius <= 7.5 + 1e-9 && s.pose.position.y > 7.5 - cfg.radius - 0.011);
}

#[test]
fn sliding_when_enabled_moves_along_the_wall() {
    let world = room();
    let cfg = BodyConfig { allow_sliding: true, ..BodyConfig::default() };
    let mut s = state(6.8, 5.0, 45.0);
    let out = apply(&world, &cfg, &mut s, Action::MoveForward);
    assert!(out.collided);
    assert!(s.pose.position.y > 5.1, "slid to {:?}", s.pose.position);
    assert!(s.pose.position.x + cfg.radius <= 7.0 + 1e-9);
    // Without sliding the same step barely moves.
    let mut s = state(6.8, 5.0, 45.0);
    apply(&world, &BodyConfig::default(), &mut s, Action::MoveForward);
    assert!(s.pose.position.y < 5.03);
}

#[test]
fn tilt_is_clamped_to_sixty_degrees() {
    let world = room();
    let cfg = BodyConfig::default();
    let mut s = state(2.0, 2.0, 0.0);
    for _ in 0..5 {
        apply(&world, &cfg, &mut s, Action::LookDown);
    }
    assert!((s.pitch.to_degrees() + 60.0).abs() < 1e-9);
    apply(&world, &cfg, &mut s, Action::LookUp);
    assert!((s.pitch.to_degrees() + 30.0).abs() < 1e-9);
}
