use super::*;
use crate::body::BodyConfig;
use crate::perception::detection::GroundTruthDetector;
use crate::perception::map::{cell_flags, walled_area};
use crate::perception::observation::CameraPose;
use crate::perception::observation::{DepthImage, Intrinsics, RgbImage};
use crate::reasoning::decision::DecisionContext;

/// Names a place far outside any map.
struct Unreachable;

impl GoalSelector for Unreachable {
    fn select(&mut self, _: &DecisionContext) -> Option<Decision> {
        Some(Decision { goal: WorldPoint::new(400.0, 400.0), tolerance: 0.3 })
    }
    fn name(&self) -> &'static str {
        "unreachable"
    }
}

/// A frame that sees nothing (every depth at the sensor's range), at `p`.
fn blank(p: WorldPoint) -> Observation<'static> {
    let k = Intrinsics { width: 64, height: 48, hfov: 79f64.to_radians() };
    Observation {
        rgb: RgbImage::new(k.width, k.height),
        depth: DepthImage { width: k.width, height: k.height, data: vec![5.0; 64 * 48].into(), min: 0.5, max: 5.0 },
        semantic: None,
        camera: CameraPose { pose: Pose::new(p, 0.0), height: 0.88, pitch: 0.0 },
        intrinsics: k,
    }
}

/// `blank` with a 20 × 20-pixel toilet (instance 7) in the middle of the frame at `depth`.
fn toilet_ahead(p: WorldPoint, depth: f32) -> Observation<'static> {
    let mut obs = blank(p);
    let (w, h) = (obs.depth.width, obs.depth.height);
    let mut ids = vec![0; (w * h) as usize];
    for v in 14..34 {
        for u in 22..42 {
            let i = (v * w + u) as usize;
            ids[i] = 7;
            obs.depth.data.to_mut()[i] = depth;
        }
    }
    obs.semantic = Some(crate::perception::observation::SemanticImage {
        width: w,
        height: h,
        ids: ids.into(),
        categories: vec![(7, Category::Toilet)],
    });
    obs
}

#[test]
fn the_agent_stops_only_when_the_frame_shows_the_goal_within_reach() {
    let cfg = AgentConfig { initial_turns: 0, manhattan_alignment: false, ..AgentConfig::default() };
    // The map believes the toilet reaches from x = 1.3 to 2.6 (points seen through a
    // doorway stretched it): 0.3 m from the agent at (1, 1), facing east.
    let agent_with_toilet = || {
        let mut a = Agent::new(
            cfg,
            BodyConfig::default(),
            Category::Toilet,
            Box::new(Unreachable),
            Box::new(GroundTruthDetector::default()),
        );
        a.map = Some(walled_area(|_| false));
        let mut o = ObjectInstance::at_point(1, Category::Toilet, WorldPoint::new(1.95, 1.0));
        (o.min, o.max) = (WorldPoint::new(1.3, 0.9), WorldPoint::new(2.6, 1.1));
        a.objects.instances.push(o);
        a
    };
    let at = WorldPoint::new(1.0, 1.0);
    // The frame shows it 1.5 m away: not within reach (0.95 m), one step closer first.
    let mut far = agent_with_toilet();
    assert_eq!(far.act(&toilet_ahead(at, 1.5)), Action::MoveForward);
    let r = far.objects()[0].last_range;
    assert!((1.5..1.52).contains(&r), "range {r}");
    // 0.8 m away: stop.
    let mut near = agent_with_toilet();
    assert_eq!(near.act(&toilet_ahead(at, 0.8)), Action::Stop);
    assert!((0.8..0.82).contains(&near.objects()[0].last_range));
}

#[test]
fn facing_a_goal_detected_two_steps_ago_the_agent_stops_and_one_seen_long_ago_it_does_not() {
    let cfg = AgentConfig { initial_turns: 0, manhattan_alignment: false, ..AgentConfig::default() };
    let run = |last_seen: u32, memory: u32| {
        let confirm = GoalCheck { stop_memory: memory, ..GoalCheck::default() };
        let mut agent = Agent::new(
            AgentConfig { confirm, ..cfg },
            BodyConfig::default(),
            Category::Toilet,
            Box::new(Unreachable),
            Box::new(GroundTruthDetector::default()),
        );
        agent.map = Some(walled_area(|_| false));
        agent.step = 20;
        let mut o = ObjectInstance::at_point(1, Category::Toilet, WorldPoint::new(1.4, 1.0));
        o.last_seen = last_seen;
        o.last_range = 0.4;
        agent.objects.instances.push(o);
        // This frame does not show it (a detector's miss).
        agent.act(&blank(WorldPoint::new(1.0, 1.0)))
    };
    // Last detected at step 18, this is step 20: within a memory of 3 steps.
    assert_eq!(run(18, 3), Action::Stop);
    // Detected at step 10: too long ago; the agent searches by tilting.
    assert_eq!(run(10, 3), Action::LookUp);
    // No memory: only this frame counts.
    assert_eq!(run(18, 1), Action::LookUp);
}

#[test]
fn a_goal_in_reach_but_out_of_view_gets_one_tilt_search_then_is_set_aside() {
    // No stop memory: the last detection (step 0 for this hand-made instance) is not
    // taken for a recent one.
    let confirm = GoalCheck { stop_memory: 1, ..GoalCheck::default() };
    let cfg = AgentConfig { initial_turns: 0, manhattan_alignment: false, confirm, ..AgentConfig::default() };
    let mut agent = Agent::new(
        cfg,
        BodyConfig::default(),
        Category::Toilet,
        Box::new(Unreachable),
        Box::new(GroundTruthDetector::default()),
    );
    agent.map = Some(walled_area(|_| false));
    let mut o = ObjectInstance::at_point(1, Category::Toilet, WorldPoint::new(1.4, 1.0));
    o.observations = cfg.confirm_observations;
    agent.objects.instances.push(o);
    // The agent at (1, 1) faces the toilet 0.4 m east, but no frame shows it. Each frame
    // carries the tilt the previous actions left (30° a step, as in habitat).
    let mut pitch = 0.0;
    let mut actions = Vec::new();
    for _ in 0..9 {
        let mut obs = blank(WorldPoint::new(1.0, 1.0));
        obs.camera.pitch = pitch;
        let a = agent.act(&obs);
        pitch = crate::habitat::tilt_after(pitch, a, 30.0, 60.0);
        actions.push(a);
    }
    use Action::{LookDown as D, LookUp as U};
    // Up, level, down, down: one search, no see-saw between up and level (the bug
    // this guards against looked up again every time it came back to level)...
    assert_eq!(actions[..4], [U, D, D, D], "{actions:?}");
    // ...then back to level, without stopping, and the instance is set aside.
    assert_eq!(actions[4..6], [U, U], "{actions:?}");
    assert!(!actions.contains(&Action::Stop), "{actions:?}");
    assert_eq!(agent.set_aside, vec![(1, 5 + SET_ASIDE_STEPS)], "set aside at the fifth step");
    assert_eq!(agent.mode, Mode::Explore);
    assert!(actions[6..].iter().all(|a| !matches!(a, U | D)), "{actions:?}");
}

#[test]
fn the_agent_never_stops_because_the_budget_is_spent() {
    // A budget of 3 steps and 12 initial turns: past the budget the agent keeps turning
    // (the episode's forced stop is the environment's, not a claim of success).
    let cfg = AgentConfig { initial_turns: 12, manhattan_alignment: false, ..AgentConfig::default() };
    let body = BodyConfig { max_steps: 3, ..BodyConfig::default() };
    let mut agent =
        Agent::new(cfg, body, Category::Toilet, Box::new(Unreachable), Box::new(GroundTruthDetector::default()));
    let actions: Vec<Action> = (0..6).map(|_| agent.act(&blank(WorldPoint::new(1.0, 1.0)))).collect();
    assert_eq!(actions, vec![Action::TurnLeft; 6]);
}

#[test]
fn collision_marks_stay_when_the_squeeze_begins() {
    let cfg = AgentConfig { initial_turns: 0, manhattan_alignment: false, ..AgentConfig::default() };
    let mut agent = Agent::new(
        cfg,
        BodyConfig::default(),
        Category::Toilet,
        Box::new(Unreachable),
        Box::new(GroundTruthDetector::default()),
    );
    // A room with three collision marks in it (a bumped door, say).
    let mut map = walled_area(|_| false);
    for x in [2.0, 2.05, 2.1] {
        map.mark(map.geometry.cell_of(WorldPoint::new(x, 2.0)).unwrap(), cell_flags::BLOCKED);
    }
    agent.map = Some(map);
    let blocked = |a: &Agent| a.map().unwrap().raw().iter().filter(|f| **f & cell_flags::BLOCKED != 0).count();
    assert_eq!(blocked(&agent), 3);
    // The first step: nothing is reachable, so the squeeze begins; the marks stay (a gap
    // the body was stopped at is not planned through again).
    let a = agent.act(&blank(WorldPoint::new(1.0, 1.0)));
    assert_eq!((a, agent.squeezes), (Action::TurnLeft, 1));
    assert_eq!(blocked(&agent), 3);
    // Obstacles seen by the camera stay: the room's walls are still there.
    assert!(agent
        .map()
        .unwrap()
        .is_obstacle(agent.map().unwrap().geometry.cell_of(WorldPoint::new(-0.5, 2.0)).unwrap()));
}
