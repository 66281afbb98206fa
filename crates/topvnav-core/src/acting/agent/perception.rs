//! Perception: the map frame turned to the house's walls (Manhattan alignment), the
//! top-view map and the objects from each frame, and collisions noted from forward steps
//! that did not move.

use super::Agent;
use crate::acting::policy::step_is_clear;
use crate::action::Action;
use crate::geometry::{wrap_angle, Pose, WorldPoint};
use crate::perception::alignment::wall_direction;
use crate::perception::map::{cell_flags, TopViewMap};
use crate::perception::observation::{CameraPose, Observation};

impl Agent {
    /// Initialise: until the map frame is aligned to a wall, frames wait and the agent
    /// turns (`Some(TurnLeft)`); once it is, the waiting frames are perceived in order.
    pub(super) fn align(&mut self, obs: &Observation) -> Option<Action> {
        let cfg = self.config;
        if self.alignment.is_none() {
            let found =
                if cfg.manhattan_alignment { wall_direction(obs, obs.camera.pose, &cfg.alignment) } else { Some(0.0) };
            match found {
                Some(a) => self.alignment = Some(a),
                // No wall in sight yet: keep the frame and turn on, as the initial turns would.
                None if self.step + 1
                    < cfg.initial_turns.min(u32::try_from(self.body.max_steps).unwrap_or(u32::MAX)) =>
                {
                    self.unaligned.push((obs.clone().into_owned(), self.step));
                    self.step += 1;
                    self.last_action = Some(Action::TurnLeft);
                    return Some(Action::TurnLeft);
                }
                None => self.alignment = Some(0.0),
            }
            for (past, step) in std::mem::take(&mut self.unaligned) {
                let camera = self.to_map(past.camera);
                self.perceive(&past, camera, step);
            }
        }
        None
    }

    /// A camera pose of the observations' frame in the map's frame.
    pub(super) fn to_map(&self, camera: CameraPose) -> CameraPose {
        let a = self.alignment.unwrap_or(0.0);
        let pose = Pose::new(rotate(camera.pose.position, -a), wrap_angle(camera.pose.heading - a));
        CameraPose { pose, ..camera }
    }

    /// After a forward step: one that barely moved hit something, on the body's front half.
    /// Where the map said the step would touch an obstacle it shows there (within the
    /// body's radius and a cell), the contact was with it, and the map has it a little too
    /// far: the cell between it and the body is marked blocked. Where the map said the step
    /// was clear, the thing hit is one the map lacks, just ahead: the cells there are marked. Marks stay for the episode ([`cell_flags::BLOCKED`]).
    /// Three blocked steps in a row queue an escape that leaves the spot: turn about, step
    /// away, plan again.
    pub(super) fn note_forward_step(&mut self, pose: Pose) {
        let cfg = self.config;
        let (Some(map), Some(prev)) = (self.map.as_mut(), self.history.last()) else { return };
        if prev.distance(pose.position) >= cfg.collision_move {
            self.blocked_in_a_row = 0;
            return;
        }
        self.collisions += 1;
        self.blocked_in_a_row += 1;
        self.bumps.push(pose.position);
        let here = self.bumps.iter().filter(|b| b.distance(pose.position) <= super::CLUSTER_RADIUS).count();
        self.navigation.collision_cluster = self.navigation.collision_cluster.max(here as u32);
        let r = self.body.radius;
        if self.blocked_in_a_row >= 3 {
            // Popped from the end: turn about, then step away.
            self.blocked_in_a_row = 0;
            let about = (std::f64::consts::PI / self.policy.turn).round().max(1.0) as usize;
            self.pending = vec![Action::MoveForward];
            self.pending.extend(std::iter::repeat_n(Action::TurnLeft, about));
        }
        let cell = map.geometry.cell_size();
        // A step the map said was clear hit something the map lacks, ahead; one it said was
        // not hit the obstacle it shows, a little nearer than the map has it.
        let said_clear = step_is_clear(map, *prev, pose.heading, self.body.forward_step, r);
        let (dir, sides): (WorldPoint, &[f64]) = match obstacle_in_front(map, pose, r + cell) {
            Some(d) if !said_clear => (d, &[0.0]),
            _ => (pose.forward(), &[-1.0, 0.0, 1.0]),
        };
        let at = pose.position + dir * (r + 0.5 * cell);
        for side in sides {
            if let Some(c) = map.geometry.cell_of(at + dir.perp() * (side * cell)) {
                map.mark(c, cell_flags::BLOCKED | cell_flags::EXPLORED);
            }
        }
        self.current = None;
    }

    /// Maps one frame seen from `camera` (map frame) at `step`: occupancy, detections,
    /// objects, the path walked.
    pub(super) fn perceive(&mut self, obs: &Observation, camera: CameraPose, step: u32) {
        let cfg = self.config;
        let map = self.map.get_or_insert_with(|| TopViewMap::new(cfg.map, camera.pose.position));
        map.integrate_from(obs, &camera);
        self.seen_now.clear();
        self.detector_frames += 1;
        match self.detector.detect(obs, &[]) {
            Ok(dets) => {
                let ids = self.objects.integrate_from(obs, &camera, &dets, &cfg.objects, step);
                for (d, id) in dets.iter().zip(ids) {
                    if d.category == self.goal {
                        self.seen_now.push(id);
                        self.navigation.goal_detected_step.get_or_insert(step);
                    }
                }
                let c = cfg.confirm;
                let gone = self.objects.note_misses(obs, &camera, &self.seen_now, self.goal, &c.misses());
                self.forgotten += gone.len() as u32;
            }
            Err(e) => {
                self.detector_failed_frames += 1;
                *self.detector_failures.entry(e.cause().to_string()).or_default() += 1;
            }
        }
        for note in self.detector.take_notes() {
            *self.detector_failures.entry(note.to_string()).or_default() += 1;
        }
        self.pitch = camera.pitch;
        self.history.push(camera.pose.position);
        self.pose = Some(camera.pose);
    }
}

/// `p` turned counter-clockwise by `angle` about the origin.
pub(super) fn rotate(p: WorldPoint, angle: f64) -> WorldPoint {
    let (s, c) = angle.sin_cos();
    WorldPoint::new(c * p.x - s * p.y, s * p.x + c * p.y)
}

/// The direction (a unit vector) to the nearest obstacle or collision mark of the map on
/// the front half of a body at `pose`, within `reach` of its centre (the nearest point of
/// the cell): what a forward step that did not move most likely hit. None when the map
/// shows nothing there.
fn obstacle_in_front(map: &TopViewMap, pose: Pose, reach: f64) -> Option<WorldPoint> {
    let g = map.geometry;
    let c = g.cell_of(pose.position)?;
    let n = (reach * g.cells_per_meter).ceil() as i32 + 1;
    let f = pose.forward();
    let mut best: Option<(f64, WorldPoint)> = None;
    for dr in -n..=n {
        for dc in -n..=n {
            let cell = crate::perception::map::Cell::new(c.row + dr, c.col + dc);
            if !map.is_obstacle(cell) {
                continue;
            }
            let d = g.center(cell) - pose.position;
            let dist = (d.norm() - 0.5 * g.cell_size()).max(0.0);
            if d.dot(f) > 0.0 && dist <= reach && best.is_none_or(|(b, _)| dist < b) {
                best = Some((dist, d * (1.0 / d.norm().max(1e-9))));
            }
        }
    }
    best.map(|(_, d)| d)
}
