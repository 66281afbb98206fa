//! Adaptive Visual Prompt Generation (paper, Sec. "Adaptive Visual Prompt Generation"): the
//! top-view map M_t drawn as an image a multimodal LLM can read, with the [`Layout`] record
//! that turns the model's answers back into world coordinates.
//!
//! The image shows unknown, navigable and obstacle areas in distinct colours, frontiers,
//! the traversed path, the agent's position and heading, a text box with the category
//! name at each object, the numbered key-area markers, a coordinate grid labelled in map
//! metres and a legend. Any world rectangle can be drawn at any size: a zoomed view (DMS)
//! is a real re-render in which cells grow but text boxes keep their pixel size, so boxes
//! that overlapped come apart.

use crate::geometry::WorldPoint;
use crate::perception::observation::RgbImage;
use crate::perception::Snapshot;
use crate::prompting::canvas::{Canvas, LabelStyle};
use crate::prompting::key_area::KeyArea;
use serde::{Deserialize, Serialize};

mod draw;
mod layout;
mod markers;

use draw::{draw_cells, draw_grid_labels, draw_grid_lines, draw_legend};
pub use layout::{cell_at_pixel, iou, Layout, MarkerLayout, TextBox};
pub use markers::{disc_covers, place_disc, MARKER_RADIUS};

/// Which visual prompts to draw and how big the image is; every element can be switched
/// off for the paper's ablations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AvpgOptions {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Which part of the map the image shows before DMS zooms: the explored area (the
    /// default) or the whole map (the paper).
    pub view: ViewExtent,
    /// Margin around the explored area in the `explored` view, metres.
    pub margin: f64,
    /// Draw the traversed path.
    pub history: bool,
    /// Draw obstacles (off: obstacle cells look like navigable floor).
    pub obstacles: bool,
    /// Draw a text box with the category at each object.
    pub text_boxes: bool,
    /// Draw the coordinate grid with its labels.
    pub grid: bool,
    /// Draw the numbered key-area markers.
    pub markers: bool,
    /// Draw frontier cells.
    pub frontiers: bool,
    /// Draw the legend.
    pub legend: bool,
    /// Font size of text boxes, pixels (at least 12 keeps them legible).
    pub font_px: f32,
}

impl Default for AvpgOptions {
    fn default() -> Self {
        Self {
            width: 1000,
            height: 1000,
            view: ViewExtent::Explored,
            margin: 1.5,
            history: true,
            obstacles: true,
            text_boxes: true,
            grid: true,
            markers: true,
            frontiers: true,
            legend: true,
            font_px: 14.0,
        }
    }
}

/// The world rectangle of the map image before any zoom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ViewExtent {
    /// The explored bounds and the agent, plus the margin: the image spends its pixels on
    /// what is known (a small explored area is drawn at up to ~75 px/m). Not the paper's.
    Explored,
    /// The whole top-view map, origin to origin + size: with the default 1000-cell map at
    /// 20 cells/m on a 1000 × 1000 image, 20 px/m, as the paper shows the model M_t.
    Full,
}

/// The colours of the map image, as the prompts describe them.
pub mod palette {
    use crate::prompting::canvas::Colour;
    /// Never seen.
    pub const UNKNOWN: Colour = [200, 200, 200];
    /// Seen, navigable floor.
    pub const FREE: Colour = [255, 255, 255];
    /// Walls and furniture.
    pub const OBSTACLE: Colour = [70, 70, 70];
    /// Frontier cells between explored and unknown.
    pub const FRONTIER: Colour = [0, 150, 255];
    /// The traversed path.
    pub const HISTORY: Colour = [40, 180, 70];
    /// The agent.
    pub const AGENT: Colour = [230, 30, 30];
    /// Key-area markers.
    pub const MARKER: Colour = [255, 130, 0];
    /// Object text boxes.
    pub const TEXT_BOX: Colour = [255, 240, 150];
    /// Text box border.
    pub const TEXT_BOX_BORDER: Colour = [150, 110, 0];
    /// Grid lines.
    pub const GRID: Colour = [150, 170, 215];
    /// The legend box's border.
    pub const LEGEND_BORDER: Colour = [120, 120, 120];
}

/// A world rectangle to draw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct View {
    /// Lower-left corner, world metres.
    pub min: WorldPoint,
    /// Upper-right corner, world metres.
    pub max: WorldPoint,
}

impl View {
    /// A view centred on `center`, `w` × `h` metres.
    pub fn centered(center: WorldPoint, w: f64, h: f64) -> Self {
        let half = WorldPoint::new(w / 2.0, h / 2.0);
        Self { min: center - half, max: center + half }
    }

    /// Width in metres.
    pub fn width(&self) -> f64 {
        self.max.x - self.min.x
    }

    /// Height in metres.
    pub fn height(&self) -> f64 {
        self.max.y - self.min.y
    }

    /// Centre.
    pub fn center(&self) -> WorldPoint {
        (self.min + self.max) * 0.5
    }

    /// This view grown around its centre to the aspect ratio `w / h` of an image.
    pub fn fit_aspect(&self, w: u32, h: u32) -> Self {
        let aspect = f64::from(w) / f64::from(h);
        let (vw, vh) = (self.width().max(1e-6), self.height().max(1e-6));
        if vw / vh > aspect {
            Self::centered(self.center(), vw, vw / aspect)
        } else {
            Self::centered(self.center(), vh * aspect, vh)
        }
    }
}

/// What the AVPG draws.
#[derive(Debug, Clone, Copy)]
pub struct Scene<'a> {
    /// What the agent knows now: map, objects, frontiers, pose, path.
    pub now: Snapshot<'a>,
    /// Key areas, numbered.
    pub markers: &'a [KeyArea],
}

/// The view before any zoom, as `opts.view` asks: the explored bounds (and the agent)
/// plus the margin, or the whole map; fitted to the image's aspect ratio.
pub fn default_view(scene: &Scene, opts: &AvpgOptions) -> View {
    if opts.view == ViewExtent::Full {
        let g = scene.now.map.geometry;
        let side = g.extent();
        return View { min: g.origin, max: g.origin + WorldPoint::new(side, side) }.fit_aspect(opts.width, opts.height);
    }
    let (lo, hi) = scene.now.map.explored_bounds().unwrap_or((scene.now.pose.position, scene.now.pose.position));
    let p = scene.now.pose.position;
    let m = opts.margin;
    let lo = WorldPoint::new(lo.x.min(p.x) - m, lo.y.min(p.y) - m);
    let hi = WorldPoint::new(hi.x.max(p.x) + m, hi.y.max(p.y) + m);
    View { min: lo, max: hi }.fit_aspect(opts.width, opts.height)
}

/// How an object's text box looks: black text of `font_px` on [`palette::TEXT_BOX`] with a
/// [`palette::TEXT_BOX_BORDER`] border.
pub fn text_box_style(font_px: f32) -> LabelStyle {
    LabelStyle {
        px: font_px,
        text: [0, 0, 0],
        background: palette::TEXT_BOX,
        border: palette::TEXT_BOX_BORDER,
        padding: 3.0,
    }
}

/// How a grid coordinate label looks (on the bottom and left edges).
pub const GRID_LABEL: LabelStyle =
    LabelStyle { px: 12.0, text: [30, 40, 90], background: [240, 244, 255], border: palette::GRID, padding: 2.0 };

/// Font size of a marker's number, pixels per em (white, centred on the disc).
pub const MARKER_FONT_PX: f32 = 15.0;

/// Grid spacing in metres: the smallest of 0.5, 1, 2, 5, 10, 20 m that puts lines at
/// least 60 px apart.
fn grid_spacing(scale: f64) -> f64 {
    [0.5, 1.0, 2.0, 5.0, 10.0, 20.0].into_iter().find(|s| s * scale >= 60.0).unwrap_or(50.0)
}

/// Draws `scene` in `view` (fitted to the image's aspect) and returns the image with its
/// layout record.
pub fn render(scene: &Scene, view: View, opts: &AvpgOptions) -> (RgbImage, Layout) {
    let view = view.fit_aspect(opts.width, opts.height);
    let scale = f64::from(opts.width) / view.width();
    let g = scene.now.map.geometry;
    let mut layout = Layout {
        view,
        width: opts.width,
        height: opts.height,
        scale,
        map: g,
        grid_spacing: 0.0,
        text_boxes: Vec::new(),
        markers: Vec::new(),
        agent: (0.0, 0.0),
        drawn: *opts,
    };
    let mut c = Canvas::new(opts.width, opts.height, palette::UNKNOWN);
    draw_cells(&mut c, scene.now.map, &layout, opts);
    if opts.grid {
        layout.grid_spacing = grid_spacing(scale);
        draw_grid_lines(&mut c, &layout);
    }
    if opts.frontiers {
        let cell_px = scale / g.cells_per_meter;
        for f in scene.now.frontiers {
            for cell in &f.cells {
                let (x, y) = layout.world_to_pixel(g.center(*cell));
                let r = (cell_px / 2.0).max(1.5);
                c.fill_rect(x - r, y - r, x + r, y + r, palette::FRONTIER, 1.0);
            }
        }
    }
    if opts.history {
        for seg in scene.now.history.windows(2) {
            let (a, b) = (layout.world_to_pixel(seg[0]), layout.world_to_pixel(seg[1]));
            c.line(a.0, a.1, b.0, b.1, 3.0, palette::HISTORY);
        }
    }
    // Text boxes and marker discs are placed before either is drawn, so that no disc covers
    // a label: a disc that would is moved to the nearest free spot, with a leader line back
    // to its key area.
    let style = text_box_style(opts.font_px);
    if opts.text_boxes {
        for o in scene.now.objects {
            let (x, y) = layout.world_to_pixel(o.centroid);
            let (w, h) = style.size(o.category.name());
            let r = style.rect(x - w / 2.0, y - h / 2.0, o.category.name());
            layout.text_boxes.push(TextBox {
                object_id: o.id,
                category: o.category,
                rect: [r.0, r.1, r.2, r.3],
                world: o.centroid,
            });
        }
    }
    if opts.markers {
        let rects: Vec<[f64; 4]> = layout.text_boxes.iter().map(|b| b.rect).collect();
        let mut discs = Vec::new();
        for m in scene.markers {
            let anchor = layout.world_to_pixel(m.centroid);
            let pixel = place_disc(anchor, &rects, &discs, (opts.width, opts.height));
            discs.push(pixel);
            layout.markers.push(MarkerLayout { id: m.id, pixel, world: m.centroid, anchor });
        }
        for m in layout.markers.iter().filter(|m| m.pixel != m.anchor) {
            let ((ax, ay), (px, py)) = (m.anchor, m.pixel);
            c.line(ax, ay, px, py, 2.0, palette::MARKER);
            c.disc(ax, ay, 3.5, palette::MARKER);
        }
    }
    for b in &layout.text_boxes {
        c.label(b.rect[0], b.rect[1], b.category.name(), &style);
    }
    for m in &layout.markers {
        let (x, y) = m.pixel;
        c.disc(x, y, MARKER_RADIUS, palette::MARKER);
        c.ring(x, y, MARKER_RADIUS, 2.0, [255, 255, 255]);
        let label = m.id.to_string();
        let (tw, th) = Canvas::text_size(&label, MARKER_FONT_PX);
        c.text(x - tw / 2.0, y - th / 2.0, &label, MARKER_FONT_PX, [255, 255, 255]);
    }
    let (ax, ay) = layout.world_to_pixel(scene.now.pose.position);
    let tip = layout.world_to_pixel(scene.now.pose.position + scene.now.pose.forward() * (22.0 / scale));
    c.disc(ax, ay, 9.0, palette::AGENT);
    c.line(ax, ay, tip.0, tip.1, 4.0, palette::AGENT);
    layout.agent = (ax, ay);
    if opts.grid {
        draw_grid_labels(&mut c, &layout);
    }
    if opts.legend {
        draw_legend(&mut c, opts);
    }
    (c.image, layout)
}
