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

use crate::canvas::{Canvas, Colour, LabelStyle};
use crate::category::Category;
use crate::geometry::WorldPoint;
use crate::key_area::KeyArea;
use crate::map::{Cell, MapGeometry, TopViewMap};
use crate::observation::RgbImage;
use crate::perception::Snapshot;
use serde::{Deserialize, Serialize};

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
    use crate::canvas::Colour;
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

/// One object text box as drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextBox {
    /// The object instance's id.
    pub object_id: u32,
    /// Its category (the text).
    pub category: Category,
    /// The box in pixels: `[x0, y0, x1, y1]`.
    pub rect: [f64; 4],
    /// The object's centroid, world metres.
    pub world: WorldPoint,
}

impl TextBox {
    /// Centre of the box, pixels.
    pub fn center(&self) -> (f64, f64) {
        ((self.rect[0] + self.rect[2]) / 2.0, (self.rect[1] + self.rect[3]) / 2.0)
    }
}

/// One key-area marker as drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarkerLayout {
    /// Its number.
    pub id: u32,
    /// Centre of the disc as drawn, pixels.
    pub pixel: (f64, f64),
    /// The key area's centre, world metres.
    pub world: WorldPoint,
    /// The key area's centre, pixels: where the disc would be had it covered no label
    /// (a leader line joins the two when they differ).
    #[serde(default)]
    pub anchor: (f64, f64),
}

/// Everything later stages need to interpret a map image: the pixel ↔ world transform,
/// every text box and marker, the grid spacing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    /// The world rectangle drawn.
    pub view: View,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Pixels per metre.
    pub scale: f64,
    /// The map's cell geometry (its origin defines the map coordinates the model sees).
    pub map: MapGeometry,
    /// Grid line spacing, metres (0 when the grid is off).
    pub grid_spacing: f64,
    /// The object text boxes.
    pub text_boxes: Vec<TextBox>,
    /// The key-area markers.
    pub markers: Vec<MarkerLayout>,
    /// The agent's pixel position.
    pub agent: (f64, f64),
    /// The options it was drawn with: which elements the image shows.
    #[serde(default)]
    pub drawn: AvpgOptions,
}

impl Layout {
    /// Whether a pixel position lies inside the image.
    pub fn in_image(&self, (x, y): (f64, f64)) -> bool {
        x >= 0.0 && y >= 0.0 && x < f64::from(self.width) && y < f64::from(self.height)
    }

    /// The markers whose centre the image shows (a zoomed view leaves some outside).
    pub fn visible_markers(&self) -> impl Iterator<Item = &MarkerLayout> {
        self.markers.iter().filter(|m| self.in_image(m.pixel))
    }

    /// Pixel position of a world point.
    #[inline]
    pub fn world_to_pixel(&self, p: WorldPoint) -> (f64, f64) {
        ((p.x - self.view.min.x) * self.scale, (self.view.max.y - p.y) * self.scale)
    }

    /// World point at a pixel position.
    #[inline]
    pub fn pixel_to_world(&self, (x, y): (f64, f64)) -> WorldPoint {
        WorldPoint::new(self.view.min.x + x / self.scale, self.view.max.y - y / self.scale)
    }

    /// The view in map coordinates (what the prompt states as the image's range).
    pub fn map_range(&self) -> (WorldPoint, WorldPoint) {
        (self.map.to_map_coords(self.view.min), self.map.to_map_coords(self.view.max))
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

/// Radius of a key-area marker's disc, pixels (its white ring reaches 1 px further).
pub const MARKER_RADIUS: f64 = 13.0;

/// Space kept between a marker's disc and a text box or another disc, pixels.
const MARKER_GAP: f64 = 2.0;

/// Whether a marker disc centred at `p` covers the box `r` (`[x0, y0, x1, y1]`) or comes
/// within `MARKER_GAP` (2 px) of it.
pub fn disc_covers(p: (f64, f64), r: &[f64; 4]) -> bool {
    let dx = p.0 - p.0.clamp(r[0], r[2]);
    let dy = p.1 - p.1.clamp(r[1], r[3]);
    (dx * dx + dy * dy).sqrt() < MARKER_RADIUS + 1.0 + MARKER_GAP
}

/// Where a marker disc of a key area at pixel `anchor` is drawn: at `anchor` when it
/// covers no text box of `boxes` and no disc of `discs` (centres), else at the nearest
/// spot that does neither and lies inside the image, searched on rings 3 px apart (16
/// directions each, up to 150 px out); at `anchor` when no such spot exists.
pub fn place_disc(anchor: (f64, f64), boxes: &[[f64; 4]], discs: &[(f64, f64)], (w, h): (u32, u32)) -> (f64, f64) {
    let reach = MARKER_RADIUS + 1.0;
    let free = |p: (f64, f64)| {
        !boxes.iter().any(|r| disc_covers(p, r))
            && !discs.iter().any(|d| ((p.0 - d.0).powi(2) + (p.1 - d.1).powi(2)).sqrt() < 2.0 * reach + MARKER_GAP)
    };
    let inside =
        |p: (f64, f64)| p.0 >= reach && p.1 >= reach && p.0 <= f64::from(w) - reach && p.1 <= f64::from(h) - reach;
    // A key area outside the image (a zoomed view) keeps its place: moving its disc in would
    // show a marker the view does not hold.
    if free(anchor) || !inside(anchor) {
        return anchor;
    }
    for ring in 1..=50 {
        let d = 3.0 * f64::from(ring);
        for k in 0..16 {
            let a = f64::from(k) * std::f64::consts::PI / 8.0;
            let p = (anchor.0 + d * a.cos(), anchor.1 + d * a.sin());
            if inside(p) && free(p) {
                return p;
            }
        }
    }
    anchor
}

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
    let style = LabelStyle {
        px: opts.font_px,
        text: [0, 0, 0],
        background: palette::TEXT_BOX,
        border: palette::TEXT_BOX_BORDER,
        padding: 3.0,
    };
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
        let (tw, th) = Canvas::text_size(&label, 15.0);
        c.text(x - tw / 2.0, y - th / 2.0, &label, 15.0, [255, 255, 255]);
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

/// Fills every pixel with the colour of the map cell under its centre.
fn draw_cells(c: &mut Canvas, map: &TopViewMap, layout: &Layout, opts: &AvpgOptions) {
    let g = map.geometry;
    let (w, h) = (layout.width as usize, layout.height as usize);
    let flags = map.raw();
    // Column of each pixel column, row of each pixel row (or -1 off the map).
    let cols: Vec<i64> = (0..w)
        .map(|x| {
            let wx = layout.view.min.x + (x as f64 + 0.5) / layout.scale;
            let col = ((wx - g.origin.x) * g.cells_per_meter).floor();
            if col >= 0.0 && col < f64::from(g.size) {
                col as i64
            } else {
                -1
            }
        })
        .collect();
    for y in 0..h {
        let wy = layout.view.max.y - (y as f64 + 0.5) / layout.scale;
        let row = ((wy - g.origin.y) * g.cells_per_meter).floor();
        if row < 0.0 || row >= f64::from(g.size) {
            continue;
        }
        let base = row as usize * g.size as usize;
        let line = &mut c.image.data[y * w * 3..(y + 1) * w * 3];
        for (x, &col) in cols.iter().enumerate() {
            if col < 0 {
                continue;
            }
            let f = flags[base + col as usize];
            let colour = cell_colour(f, opts.obstacles);
            line[x * 3..x * 3 + 3].copy_from_slice(&colour);
        }
    }
}

#[inline]
fn cell_colour(f: u8, obstacles: bool) -> Colour {
    use crate::map::cell_flags::*;
    if f & (OBSTACLE | BLOCKED) != 0 {
        if obstacles {
            palette::OBSTACLE
        } else {
            palette::FREE
        }
    } else if f & (FREE | EXPLORED) != 0 {
        palette::FREE
    } else {
        palette::UNKNOWN
    }
}

fn grid_values(lo: f64, hi: f64, spacing: f64) -> impl Iterator<Item = f64> {
    let start = (lo / spacing).ceil() as i64;
    let end = (hi / spacing).floor() as i64;
    (start..=end).map(move |k| k as f64 * spacing)
}

fn draw_grid_lines(c: &mut Canvas, l: &Layout) {
    let (lo, hi) = l.map_range();
    for mx in grid_values(lo.x, hi.x, l.grid_spacing) {
        let (x, _) = l.world_to_pixel(l.map.from_map_coords(WorldPoint::new(mx, 0.0)));
        c.fill_rect(x - 0.5, 0.0, x + 0.5, f64::from(l.height), palette::GRID, 0.8);
    }
    for my in grid_values(lo.y, hi.y, l.grid_spacing) {
        let (_, y) = l.world_to_pixel(l.map.from_map_coords(WorldPoint::new(0.0, my)));
        c.fill_rect(0.0, y - 0.5, f64::from(l.width), y + 0.5, palette::GRID, 0.8);
    }
}

fn draw_grid_labels(c: &mut Canvas, l: &Layout) {
    let style =
        LabelStyle { px: 12.0, text: [30, 40, 90], background: [240, 244, 255], border: palette::GRID, padding: 2.0 };
    let (lo, hi) = l.map_range();
    let fmt = |v: f64| if l.grid_spacing < 1.0 { format!("{v:.1}") } else { format!("{v:.0}") };
    for mx in grid_values(lo.x, hi.x, l.grid_spacing) {
        let (x, _) = l.world_to_pixel(l.map.from_map_coords(WorldPoint::new(mx, 0.0)));
        let text = fmt(mx);
        let (w, h) = style.size(&text);
        c.label(x - w / 2.0, f64::from(l.height) - h - 1.0, &text, &style);
    }
    for my in grid_values(lo.y, hi.y, l.grid_spacing) {
        let (_, y) = l.world_to_pixel(l.map.from_map_coords(WorldPoint::new(0.0, my)));
        let text = fmt(my);
        let (_, h) = style.size(&text);
        c.label(1.0, y - h / 2.0, &text, &style);
    }
}

fn draw_legend(c: &mut Canvas, opts: &AvpgOptions) {
    let items: [(&str, Colour); 7] = [
        ("unknown", palette::UNKNOWN),
        ("navigable", palette::FREE),
        ("obstacle", palette::OBSTACLE),
        ("frontier", palette::FRONTIER),
        ("path", palette::HISTORY),
        ("agent", palette::AGENT),
        ("marker", palette::MARKER),
    ];
    let px = 12.0;
    let row = 17.0;
    let w = 100.0;
    let h = row * items.len() as f64 + 8.0;
    let x0 = f64::from(opts.width) - w - 6.0;
    let y0 = 6.0;
    c.fill_rect(x0, y0, x0 + w, y0 + h, [255, 255, 255], 0.92);
    c.stroke_rect(x0, y0, x0 + w, y0 + h, 1.0, [120, 120, 120]);
    for (k, (name, colour)) in items.iter().enumerate() {
        let y = y0 + 4.0 + row * k as f64;
        c.fill_rect(x0 + 5.0, y + 2.0, x0 + 18.0, y + 15.0, *colour, 1.0);
        c.stroke_rect(x0 + 5.0, y + 2.0, x0 + 18.0, y + 15.0, 1.0, [90, 90, 90]);
        c.text(x0 + 23.0, y + 1.0, name, px, [20, 20, 20]);
    }
}

/// Intersection over union of two pixel rectangles `[x0, y0, x1, y1]` (the DMS scaling
/// factor is computed from these).
pub fn iou(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let ix = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let iy = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = ix * iy;
    let area = |r: &[f64; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let union = area(a) + area(b) - inter;
    if union <= 0.0 {
        0.0
    } else {
        inter / union
    }
}

/// The map cell under a pixel of a layout, if on the map.
pub fn cell_at_pixel(layout: &Layout, px: (f64, f64)) -> Option<Cell> {
    layout.map.cell_of(layout.pixel_to_world(px))
}
