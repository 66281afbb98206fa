//! Perception: the map frame turned to the house's walls (Manhattan alignment), the
//! top-view map and the objects from each frame, and collisions noted from forward steps
//! that did not move.

use super::Agent;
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

    /// After a forward step: one that barely moved hit something, so the cells in front
    /// are blocked; three in a row queue an escape manoeuvre.
    pub(super) fn note_forward_step(&mut self, pose: Pose) {
        let cfg = self.config;
        let (Some(map), Some(prev)) = (self.map.as_mut(), self.history.last()) else { return };
        if prev.distance(pose.position) >= cfg.collision_move {
            self.blocked_in_a_row = 0;
            return;
        }
        self.collisions += 1;
        self.blocked_in_a_row += 1;
        // Pinned against something the map does not show: turn away and step out before
        // planning again (a queued manoeuvre, popped from the end).
        if self.blocked_in_a_row >= 3 {
            self.blocked_in_a_row = 0;
            self.pending = vec![Action::MoveForward, Action::TurnLeft, Action::TurnLeft, Action::TurnLeft];
        }
        let ahead = pose.position + pose.forward() * (self.planner.radius + 0.05);
        for side in [-0.1, 0.0, 0.1] {
            let q = ahead + pose.forward().perp() * side;
            if let Some(c) = map.geometry.cell_of(q) {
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
