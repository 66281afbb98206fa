//! The ground-truth top-down plan of a house: rooms coloured and labelled by type, walls,
//! doors, objects labelled by category, and optionally a start pose, the goal's instances
//! and a trajectory. It is for people (and reports), never for the agent.

use crate::render::{category_colour, room_colour};
use crate::world::{Surface, World};
use topvnav_core::prompting::canvas::{Canvas, Colour, LabelStyle};
use topvnav_core::{Category, Pose, WorldPoint};

/// The transform from world metres to plan pixels (north up).
#[derive(Debug, Clone, Copy)]
pub struct PlanView {
    min: WorldPoint,
    max_y: f64,
    scale: f64,
    margin: f64,
}

impl PlanView {
    /// Pixel position of a world point.
    pub fn px(&self, p: WorldPoint) -> (f64, f64) {
        (self.margin + (p.x - self.min.x) * self.scale, self.margin + (self.max_y - p.y) * self.scale)
    }

    /// Pixels per metre.
    pub fn scale(&self) -> f64 {
        self.scale
    }
}

/// What to mark on a plan besides the house itself.
#[derive(Debug, Clone, Default)]
pub struct PlanMarks {
    /// The start pose (a green disc with a heading arrow).
    pub start: Option<Pose>,
    /// The goal category: its instances get a red outline.
    pub goal: Option<Category>,
    /// A walked path (a blue line), with its end marked.
    pub trajectory: Vec<WorldPoint>,
}

/// Draws the plan of `world` at `px_per_m` pixels per metre.
pub fn draw_plan(world: &World, px_per_m: f64, marks: &PlanMarks) -> (Canvas, PlanView) {
    let margin = 20.0;
    let b = world.bounds;
    let view = PlanView { min: b.min, max_y: b.max.y, scale: px_per_m, margin };
    let w = (b.size().x * px_per_m + 2.0 * margin).ceil() as u32;
    let h = (b.size().y * px_per_m + 2.0 * margin).ceil() as u32;
    let mut c = Canvas::new(w, h, [250, 250, 250]);
    let poly = |pts: &[WorldPoint]| pts.iter().map(|p| view.px(*p)).collect::<Vec<_>>();
    for room in &world.scene.rooms {
        let f = room_colour(room.room_type);
        c.fill_polygon(&poly(&room.polygon), [f[0] as u8, f[1] as u8, f[2] as u8], 1.0);
    }
    for pr in &world.prisms {
        let colour: Colour = match pr.surface {
            Surface::Wall if pr.z0 > 0.0 => continue, // lintels: the door shows as a gap
            Surface::Wall => [60, 60, 60],
            Surface::Object(_) => continue,
        };
        c.fill_polygon(&poly(&pr.rect.corners()), colour, 1.0);
    }
    // Objects, lowest first so that a cushion shows on its sofa.
    let mut boxes: Vec<(f64, usize, &crate::scene::ObjectBox)> = world
        .scene
        .objects
        .iter()
        .enumerate()
        .flat_map(|(oi, o)| o.boxes.iter().map(move |b| (b.elevation, oi, b)))
        .collect();
    boxes.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (_, oi, bx) in &boxes {
        let cat = world.scene.objects[*oi].category;
        let pts = poly(&bx.footprint().corners());
        c.fill_polygon(&pts, category_colour(cat), 1.0);
        if marks.goal == Some(cat) {
            for k in 0..4 {
                let (a, q) = (pts[k], pts[(k + 1) % 4]);
                c.line(a.0, a.1, q.0, q.1, 3.0, [220, 20, 20]);
            }
        }
    }
    for room in &world.scene.rooms {
        let (x, y) = view.px(crate::geom2d::polygon_centroid(&room.polygon));
        let name = room.room_type.name().replace('_', " ");
        let (tw, th) = Canvas::text_size(&name, 14.0);
        c.text(x - tw / 2.0, y - th / 2.0, &name, 14.0, [40, 40, 40]);
    }
    for o in &world.scene.objects {
        let (x, y) = view.px(o.boxes[0].center);
        let (tw, _) = Canvas::text_size(o.category.name(), 12.0);
        let fg = if marks.goal == Some(o.category) { [200, 0, 0] } else { [20, 20, 20] };
        let style =
            LabelStyle { px: 12.0, text: fg, background: [255, 255, 255], border: [150, 150, 150], padding: 3.0 };
        c.label(x - tw / 2.0 - 3.0, y + 4.0, o.category.name(), &style);
    }
    for seg in marks.trajectory.windows(2) {
        let (a, b) = (view.px(seg[0]), view.px(seg[1]));
        c.line(a.0, a.1, b.0, b.1, 3.0, [30, 90, 230]);
    }
    if let Some(end) = marks.trajectory.last() {
        let (x, y) = view.px(*end);
        c.ring(x, y, 7.0, 3.0, [30, 90, 230]);
    }
    if let Some(start) = marks.start {
        let (x, y) = view.px(start.position);
        let tip = view.px(start.position + start.forward() * 0.5);
        c.disc(x, y, 7.0, [20, 160, 60]);
        c.line(x, y, tip.0, tip.1, 3.0, [20, 160, 60]);
    }
    (c, view)
}
