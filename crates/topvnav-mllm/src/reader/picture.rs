//! Reading an AVPG picture from its pixels alone: the object labels (by matching the bundled
//! font's rendering of every category name), the numbered marker discs (by matching the
//! rendering of their numbers), the grid's coordinate labels, the frontier and path pixels
//! and the robot's dot.
//!
//! A label or number is read only where its pixels are all there: one half covered by
//! another label, a marker or the robot does not match any rendering and stays unread, as
//! it would for a careful human reader. Only the drawing conventions are known (the palette,
//! the label styles, the marker size): never the layout record.

use topvnav_core::prompting::avpg::{palette, text_box_style, AvpgOptions, GRID_LABEL, MARKER_FONT_PX, MARKER_RADIUS};
use topvnav_core::prompting::canvas::{Canvas, Colour, LabelStyle};
use topvnav_core::{Category, RgbImage};

/// An object label read off the picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadLabel {
    /// The category its text names.
    pub category: Category,
    /// The box, pixels `[x0, y0, x1, y1]`.
    pub rect: [f64; 4],
}

impl ReadLabel {
    /// The box's centre, where the object is, pixels.
    pub fn center(&self) -> (f64, f64) {
        ((self.rect[0] + self.rect[2]) / 2.0, (self.rect[1] + self.rect[3]) / 2.0)
    }
}

/// A marker disc seen on the picture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadMarker {
    /// Its number, when it could be read.
    pub id: Option<u32>,
    /// The disc's centre, pixels.
    pub pixel: (f64, f64),
    /// Where its key area is: the far end of its leader line, or the disc itself.
    pub anchor: (f64, f64),
}

/// The pixel → map-metre transform read off the grid labels: `x = x0 + px / scale`,
/// `y = y0 − py / scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Axes {
    /// Map metres at the image's left edge.
    pub x0: f64,
    /// Map metres at the image's top edge.
    pub y0: f64,
    /// Pixels per metre.
    pub scale: f64,
}

impl Axes {
    /// A pixel position in map metres.
    pub fn to_metres(&self, (px, py): (f64, f64)) -> (f64, f64) {
        (self.x0 + px / self.scale, self.y0 - py / self.scale)
    }
}

/// A patch of text-box fill: one box, or several that overlap (clutter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Its bounding box, pixels `[x0, y0, x1, y1]`.
    pub rect: [f64; 4],
    /// Pixels of fill.
    pub pixels: usize,
}

/// The 4 × 4 px cells of a picture that show obstacle pixels (walls and furniture, the map's
/// obstacle colour), as a reader sees where things stand in the way. Other cells (free,
/// unknown, or drawn over by labels, markers and lines) are open.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Walls {
    cols: u32,
    rows: u32,
    blocked: Vec<bool>,
}

/// Path distances from one place through the open cells of [`Walls`], pixels.
pub struct Reach<'a> {
    walls: &'a Walls,
    dist: Vec<f32>,
}

impl Walls {
    /// The obstacle cells of `img` outside `skip` (the legend; inclusive bounds).
    fn of(img: &RgbImage, skip: Option<[u32; 4]>) -> Self {
        let (cols, rows) = (img.width.div_ceil(CELL), img.height.div_ceil(CELL));
        let mut blocked = vec![false; (cols * rows) as usize];
        for (i, px) in img.data.chunks_exact(3).enumerate() {
            if px == palette::OBSTACLE {
                let (x, y) = (i as u32 % img.width, i as u32 / img.width);
                if !skip.is_some_and(|r| x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3]) {
                    blocked[((y / CELL) * cols + x / CELL) as usize] = true;
                }
            }
        }
        Self { cols, rows, blocked }
    }

    /// True when the picture draws no obstacle at all (AVPG without obstacles).
    pub fn is_empty(&self) -> bool {
        !self.blocked.contains(&true)
    }

    fn cell(&self, (x, y): (f64, f64)) -> Option<usize> {
        let (cx, cy) = ((x / f64::from(CELL)).floor(), (y / f64::from(CELL)).floor());
        (cx >= 0.0 && cy >= 0.0 && cx < f64::from(self.cols) && cy < f64::from(self.rows))
            .then(|| cy as usize * self.cols as usize + cx as usize)
    }

    fn centre(&self, i: usize) -> (f64, f64) {
        let half = f64::from(CELL) / 2.0;
        let (cx, cy) = (i % self.cols as usize, i / self.cols as usize);
        (cx as f64 * f64::from(CELL) + half, cy as f64 * f64::from(CELL) + half)
    }

    /// True when `p` (pixels) lies in an obstacle cell.
    pub fn blocks(&self, p: (f64, f64)) -> bool {
        self.cell(p).is_some_and(|i| self.blocked[i])
    }

    /// Distances from `from` through open cells (steps between cell centres, 8 neighbours),
    /// out to `max` pixels. An obstacle cell is reached but never crossed, so a label drawn
    /// on the furniture it names is within reach while the room behind a wall is not.
    pub fn reach(&self, from: (f64, f64), max: f64) -> Reach<'_> {
        use std::cmp::Reverse;
        let mut dist = vec![f32::INFINITY; self.blocked.len()];
        let Some(start) = self.cell(from) else { return Reach { walls: self, dist } };
        let (cols, rows) = (self.cols as i64, self.rows as i64);
        let step = f64::from(CELL) as f32;
        let mut heap = std::collections::BinaryHeap::new();
        dist[start] = 0.0;
        heap.push(Reverse((0u32, start)));
        while let Some(Reverse((d_key, i))) = heap.pop() {
            let d = f32::from_bits(d_key);
            if d > dist[i] || (i != start && self.blocked[i]) {
                continue;
            }
            let (x, y) = ((i as i64) % cols, (i as i64) / cols);
            for (dx, dy) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= cols || ny >= rows {
                    continue;
                }
                let j = (ny * cols + nx) as usize;
                // A diagonal step may not cut the corner between two obstacle cells.
                if dx != 0 && dy != 0 {
                    let (a, b) = ((y * cols + nx) as usize, (ny * cols + x) as usize);
                    if self.blocked[a] && self.blocked[b] {
                        continue;
                    }
                }
                let nd = d + if dx != 0 && dy != 0 { step * std::f32::consts::SQRT_2 } else { step };
                if nd < dist[j] && f64::from(nd) <= max {
                    dist[j] = nd;
                    // Non-negative floats order as their bits do.
                    heap.push(Reverse((nd.to_bits(), j)));
                }
            }
        }
        Reach { walls: self, dist }
    }

    /// The centre of the open cell nearest `p` (pixels), or `p` itself when it is open or
    /// nothing is.
    pub fn nearest_open(&self, p: (f64, f64)) -> (f64, f64) {
        if !self.blocks(p) {
            return p;
        }
        (0..self.blocked.len())
            .filter(|&i| !self.blocked[i])
            .map(|i| self.centre(i))
            .min_by(|a, b| (a.0 - p.0).hypot(a.1 - p.1).total_cmp(&(b.0 - p.0).hypot(b.1 - p.1)))
            .unwrap_or(p)
    }
}

impl Reach<'_> {
    /// The path distance to `p`, pixels, or None when no path within the limit leads there.
    pub fn to(&self, p: (f64, f64)) -> Option<f64> {
        let d = self.dist[self.walls.cell(p)?];
        d.is_finite().then_some(f64::from(d))
    }
}

/// Everything read off one picture.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Picture {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// The labels read.
    pub labels: Vec<ReadLabel>,
    /// Text-box patches, read or not (where labels crowd).
    pub blobs: Vec<Blob>,
    /// The marker discs.
    pub markers: Vec<ReadMarker>,
    /// Centres of 4 × 4 px cells holding frontier pixels.
    pub frontier: Vec<(f64, f64)>,
    /// Centres of 4 × 4 px cells holding path pixels.
    pub path: Vec<(f64, f64)>,
    /// The robot's position, pixels.
    pub agent: Option<(f64, f64)>,
    /// The grid's transform, when at least two labels were read on each axis.
    pub axes: Option<Axes>,
    /// Where obstacles are drawn.
    pub walls: Walls,
}

/// The rendered look of one label, for matching.
struct Template {
    text: String,
    w: u32,
    h: u32,
    pixels: Vec<u8>,
}

impl Template {
    fn new(text: &str, style: &LabelStyle) -> Self {
        let (x0, y0, x1, y1) = style.rect(0.0, 0.0, text);
        let (w, h) = ((x1 - x0) as u32, (y1 - y0) as u32);
        let mut c = Canvas::new(w.max(1), h.max(1), [0, 0, 0]);
        c.label(0.0, 0.0, text, style);
        Self { text: text.to_string(), w, h, pixels: c.image.data }
    }

    /// How well the template matches the picture with its top-left at (x, y): the share of
    /// inked pixels (text or border, in either) that are equal; 0 where it does not fit.
    fn score(&self, img: &RgbImage, x: u32, y: u32, background: Colour) -> f64 {
        if x + self.w > img.width || y + self.h > img.height || self.w < 2 || self.h < 2 {
            return 0.0;
        }
        let (mut ink, mut bad) = (0u32, 0u32);
        // More mismatches than this and the score is below the threshold whatever the ink.
        let hopeless = ((1.0 - READ_THRESHOLD) * f64::from(self.w * self.h)) as u32;
        for ty in 0..self.h {
            if bad > hopeless {
                return 0.0;
            }
            let row = ((y + ty) * img.width + x) as usize * 3;
            for tx in 0..self.w {
                let t = &self.pixels[(ty * self.w + tx) as usize * 3..][..3];
                let i = &img.data[row + tx as usize * 3..][..3];
                let inked = t != background || i != background;
                ink += u32::from(inked);
                bad += u32::from(inked && t != i);
            }
        }
        1.0 - f64::from(bad) / f64::from(ink.max(1))
    }
}

/// The least share of a label's inked pixels that must match for it to be read.
pub const READ_THRESHOLD: f64 = 0.9;

/// The matcher for one label style and its possible texts.
pub struct LabelReader {
    style: LabelStyle,
    templates: Vec<Template>,
}

impl LabelReader {
    /// Reads labels of `style` whose text is one of `texts`.
    pub fn new(style: LabelStyle, texts: impl IntoIterator<Item = String>) -> Self {
        let templates = texts.into_iter().map(|t| Template::new(&t, &style)).collect();
        Self { style, templates }
    }

    /// The object text boxes at the default font size, for every category.
    pub fn objects() -> Self {
        Self::new(text_box_style(AvpgOptions::default().font_px), Category::ALL.iter().map(|c| c.name().to_string()))
    }

    /// The grid's coordinate labels: whole metres from −10 to 60 and half metres from −10
    /// to 60 (written with one decimal).
    pub fn grid() -> Self {
        let whole = (-10..=60).map(|v| format!("{v}"));
        let halves = (-20..=120).map(|k| format!("{:.1}", f64::from(k) * 0.5));
        Self::new(GRID_LABEL, whole.chain(halves))
    }

    /// Every label of this style on `img` (classified as `cls`) that matches one text:
    /// `(text, rect)`.
    pub fn read(&self, img: &RgbImage, cls: &Classes) -> Vec<(String, [f64; 4])> {
        let (border, fill) = (Classes::id(self.style.border), Classes::id(self.style.background));
        let mut out = Vec::new();
        if img.width < 2 || img.height < 2 || border == 0 || fill == 0 {
            return out;
        }
        for y in 0..img.height - 1 {
            let row = &cls.class[(y * img.width) as usize..((y + 1) * img.width - 1) as usize];
            for x in row.iter().enumerate().filter(|(_, c)| **c == border).map(|(x, _)| x as u32) {
                // A top-left corner: border to the right and below, fill diagonally inside.
                if cls.at(x + 1, y) != border || cls.at(x, y + 1) != border || cls.at(x + 1, y + 1) != fill {
                    continue;
                }
                let best = self
                    .templates
                    .iter()
                    .filter(|t| {
                        // Cheap test first: the other three corners are border too.
                        x + t.w <= img.width
                            && y + t.h <= img.height
                            && cls.at(x + t.w - 1, y) == border
                            && cls.at(x, y + t.h - 1) == border
                            && cls.at(x + t.w - 1, y + t.h - 1) == border
                    })
                    .map(|t| (t.score(img, x, y, self.style.background), t))
                    .max_by(|a, b| a.0.total_cmp(&b.0));
                if let Some((_, t)) = best.filter(|(s, _)| *s >= READ_THRESHOLD) {
                    let (x0, y0) = (f64::from(x), f64::from(y));
                    out.push((t.text.clone(), [x0, y0, x0 + f64::from(t.w), y0 + f64::from(t.h)]));
                }
            }
        }
        out
    }
}

/// Cell size of the frontier and path point sets, pixels.
const CELL: u32 = 4;

/// The colours the reader looks for, one class each (0: anything else).
const CLASSES: [Colour; 9] = [
    palette::TEXT_BOX,
    palette::TEXT_BOX_BORDER,
    GRID_LABEL.background,
    palette::GRID,
    palette::MARKER,
    palette::AGENT,
    palette::FRONTIER,
    palette::HISTORY,
    palette::LEGEND_BORDER,
];

/// Each pixel's class: 1 + its index in [`CLASSES`], or 0. One pass over the image, after
/// which every search looks at one byte per pixel.
pub struct Classes {
    width: u32,
    height: u32,
    class: Vec<u8>,
}

impl Classes {
    /// Classifies `img`.
    pub fn of(img: &RgbImage) -> Self {
        let key = |c: &[u8]| u32::from(c[0]) << 16 | u32::from(c[1]) << 8 | u32::from(c[2]);
        let mut keys = [0u32; CLASSES.len()];
        for (k, c) in keys.iter_mut().zip(CLASSES) {
            *k = key(&c);
        }
        // The map's own colours (most of the image) are none of the classes.
        let plain = [palette::FREE, palette::UNKNOWN, palette::OBSTACLE].map(|c| key(&c));
        let class = img
            .data
            .chunks_exact(3)
            .map(|px| {
                let k = key(px);
                if plain.contains(&k) {
                    return 0;
                }
                keys.iter().position(|&c| c == k).map_or(0, |i| i as u8 + 1)
            })
            .collect();
        Self { width: img.width, height: img.height, class }
    }

    /// The class of a colour of [`CLASSES`].
    fn id(colour: Colour) -> u8 {
        CLASSES.iter().position(|c| *c == colour).map_or(0, |i| i as u8 + 1)
    }

    #[inline]
    fn at(&self, x: u32, y: u32) -> u8 {
        self.class[(y * self.width + x) as usize]
    }
}

/// Connected components (8-neighbours) of the pixels of each class of `classes` outside
/// `skip` (inclusive bounds), in one pass: per class, each component as its pixels.
fn components(cls: &Classes, classes: &[u8], skip: Option<[u32; 4]>) -> Vec<Vec<Vec<(u32, u32)>>> {
    const DONE: u8 = u8::MAX;
    let (w, h) = (cls.width as usize, cls.height as usize);
    let mut class = cls.class.clone();
    if let Some(r) = skip {
        for y in r[1] as usize..=(r[3] as usize).min(h.saturating_sub(1)) {
            for x in r[0] as usize..=(r[2] as usize).min(w.saturating_sub(1)) {
                class[y * w + x] = DONE;
            }
        }
    }
    let mut out = vec![Vec::new(); classes.len()];
    let mut stack = Vec::new();
    for start in 0..w * h {
        let c = class[start];
        let Some(k) = (c != 0 && c != DONE).then(|| classes.iter().position(|&x| x == c)).flatten() else {
            continue;
        };
        class[start] = DONE;
        let mut comp = Vec::new();
        stack.push(start);
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            comp.push((x as u32, y as u32));
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = ny as usize * w + nx as usize;
                    if class[j] == c {
                        class[j] = DONE;
                        stack.push(j);
                    }
                }
            }
        }
        out[k].push(comp);
    }
    out
}

fn bbox(c: &[(u32, u32)]) -> [u32; 4] {
    c.iter().fold([u32::MAX, u32::MAX, 0, 0], |b, &(x, y)| [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)])
}

/// The legend's box (inclusive pixel bounds), found by its border colour.
fn legend_box(cls: &Classes) -> Option<[u32; 4]> {
    let id = Classes::id(palette::LEGEND_BORDER);
    let mut b: Option<[u32; 4]> = None;
    for (i, _) in cls.class.iter().enumerate().filter(|(_, c)| **c == id) {
        let (x, y) = (i as u32 % cls.width, i as u32 / cls.width);
        let r = b.get_or_insert([x, y, x, y]);
        *r = [r[0].min(x), r[1].min(y), r[2].max(x), r[3].max(y)];
    }
    b
}

/// Centres of the `CELL`-sized cells holding a pixel of `colour` (outside `skip`).
fn cells_of(cls: &Classes, colour: Colour, skip: Option<[u32; 4]>) -> Vec<(f64, f64)> {
    let id = Classes::id(colour);
    let (cw, ch) = (cls.width.div_ceil(CELL), cls.height.div_ceil(CELL));
    let mut hit = vec![false; (cw * ch) as usize];
    for (i, _) in cls.class.iter().enumerate().filter(|(_, c)| **c == id) {
        let (x, y) = (i as u32 % cls.width, i as u32 / cls.width);
        if !skip.is_some_and(|r| x >= r[0] && x <= r[2] && y >= r[1] && y <= r[3]) {
            hit[((y / CELL) * cw + x / CELL) as usize] = true;
        }
    }
    let half = f64::from(CELL) / 2.0;
    (0..cw * ch)
        .filter(|i| hit[*i as usize])
        .map(|i| (f64::from((i % cw) * CELL) + half, f64::from((i / cw) * CELL) + half))
        .collect()
}

/// How white a pixel is, for a marker's number: its blue channel (the disc's orange has
/// none).
fn whiteness(c: Colour) -> bool {
    c[2] >= 128 && c[0] >= 200
}

/// The number drawn on the disc at `centre`, among `ids`: the id whose rendering matches
/// the white pixels inside the disc best (intersection over union at least 0.5 and ahead
/// of the next by 0.1), else None.
fn read_number(img: &RgbImage, centre: (f64, f64), ids: &[u32]) -> Option<u32> {
    let r = MARKER_RADIUS - 2.0;
    let (ox, oy) = ((centre.0 - 16.0).floor(), (centre.1 - 16.0).floor());
    let inside = |x: u32, y: u32| {
        let (dx, dy) = (ox + f64::from(x) + 0.5 - centre.0, oy + f64::from(y) + 0.5 - centre.1);
        dx * dx + dy * dy <= r * r
    };
    let seen: Vec<bool> = (0..32 * 32)
        .map(|i| {
            let (x, y) = (i % 32, i / 32);
            let (ix, iy) = (ox + f64::from(x), oy + f64::from(y));
            inside(x, y)
                && ix >= 0.0
                && iy >= 0.0
                && ix < f64::from(img.width)
                && iy < f64::from(img.height)
                && whiteness(img.get(ix as u32, iy as u32))
        })
        .collect();
    let mut scored: Vec<(f64, u32)> = ids
        .iter()
        .map(|&id| {
            let mut c = Canvas::new(32, 32, palette::MARKER);
            let label = id.to_string();
            let (tw, th) = Canvas::text_size(&label, MARKER_FONT_PX);
            let (cx, cy) = (centre.0 - ox, centre.1 - oy);
            c.text(cx - tw / 2.0, cy - th / 2.0, &label, MARKER_FONT_PX, [255, 255, 255]);
            let (mut both, mut either) = (0u32, 0u32);
            for i in 0..32 * 32 {
                let (x, y) = (i % 32, i / 32);
                if !inside(x, y) {
                    continue;
                }
                let t = whiteness(c.get(x, y));
                let s = seen[i as usize];
                both += u32::from(t && s);
                either += u32::from(t || s);
            }
            (f64::from(both) / f64::from(either.max(1)), id)
        })
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let best = *scored.first()?;
    let next = scored.get(1).map_or(0.0, |s| s.0);
    (best.0 >= 0.5 && best.0 - next >= 0.1).then_some(best.1)
}

/// Reads a picture: labels with `objects`, grid labels with `grid`, marker numbers among
/// `ids` (the numbers the prompt lists, or 1 to the disc count + 5 when it lists none).
pub fn read(img: &RgbImage, objects: &LabelReader, grid: &LabelReader, ids: Option<&[u32]>) -> Picture {
    let cls = Classes::of(img);
    let legend = legend_box(&cls);
    let labels = objects
        .read(img, &cls)
        .into_iter()
        .filter_map(|(t, rect)| Some(ReadLabel { category: t.parse().ok()?, rect }))
        .collect();
    // Text-box patches, marker blobs and the robot's blobs; the legend's swatches are not
    // the map's.
    let [boxes, orange, red]: [Vec<Vec<(u32, u32)>>; 3] = components(
        &cls,
        &[Classes::id(palette::TEXT_BOX), Classes::id(palette::MARKER), Classes::id(palette::AGENT)],
        legend,
    )
    .try_into()
    .unwrap_or_default();
    let blobs = boxes
        .into_iter()
        .map(|c| {
            let b = bbox(&c);
            Blob { rect: [f64::from(b[0]), f64::from(b[1]), f64::from(b[2] + 1), f64::from(b[3] + 1)], pixels: c.len() }
        })
        .collect();
    // Marker discs: blobs of the marker's orange about a disc across; the rest are leader
    // lines (with the dot at their key area's end).
    let (discs, leaders): (Vec<_>, Vec<_>) = orange.into_iter().map(|c| (bbox(&c), c)).partition(|(b, c)| {
        let (w, h) = (b[2] - b[0] + 1, b[3] - b[1] + 1);
        (16..=28).contains(&w) && (16..=28).contains(&h) && c.len() >= 200
    });
    let found = discs.len() as u32;
    let default_ids: Vec<u32> = (1..=found + 5).collect();
    let ids = ids.unwrap_or(&default_ids);
    let mut markers: Vec<ReadMarker> = discs
        .iter()
        .map(|(b, _)| {
            let pixel = (f64::from(b[0] + b[2] + 1) / 2.0, f64::from(b[1] + b[3] + 1) / 2.0);
            ReadMarker { id: read_number(img, pixel, ids), pixel, anchor: pixel }
        })
        .collect();
    let reach = MARKER_RADIUS + 4.0;
    for (_, line) in &leaders {
        let near = |m: &ReadMarker| {
            line.iter()
                .map(|&(x, y)| (f64::from(x) + 0.5 - m.pixel.0).hypot(f64::from(y) + 0.5 - m.pixel.1))
                .fold(f64::INFINITY, f64::min)
        };
        let Some(m) = markers.iter_mut().filter(|m| near(m) <= reach).min_by(|a, b| near(a).total_cmp(&near(b))) else {
            continue;
        };
        let far = line.iter().map(|&(x, y)| (f64::from(x) + 0.5, f64::from(y) + 0.5)).max_by(|a, b| {
            (a.0 - m.pixel.0).hypot(a.1 - m.pixel.1).total_cmp(&(b.0 - m.pixel.0).hypot(b.1 - m.pixel.1))
        });
        if let Some(p) = far {
            m.anchor = p;
        }
    }
    Picture {
        width: img.width,
        height: img.height,
        labels,
        blobs,
        markers,
        frontier: cells_of(&cls, palette::FRONTIER, legend),
        path: cells_of(&cls, palette::HISTORY, legend),
        agent: agent_of(red),
        axes: axes_of(img, &cls, grid),
        walls: Walls::of(img, legend),
    }
}

/// The robot's dot: the largest of the `blobs` of its red (outside the legend), its centre found by
/// moving to the mean of the blob's pixels within the dot's radius (the heading line pulls
/// the plain mean off).
fn agent_of(blobs: Vec<Vec<(u32, u32)>>) -> Option<(f64, f64)> {
    let blob = blobs.into_iter().max_by_key(Vec::len)?;
    let pts: Vec<(f64, f64)> = blob.iter().map(|&(x, y)| (f64::from(x) + 0.5, f64::from(y) + 0.5)).collect();
    let mean = |p: &[(f64, f64)]| {
        let n = p.len().max(1) as f64;
        (p.iter().map(|q| q.0).sum::<f64>() / n, p.iter().map(|q| q.1).sum::<f64>() / n)
    };
    let mut c = mean(&pts);
    for _ in 0..5 {
        let near: Vec<(f64, f64)> = pts.iter().copied().filter(|p| (p.0 - c.0).hypot(p.1 - c.1) <= 9.0).collect();
        if near.is_empty() {
            break;
        }
        c = mean(&near);
    }
    Some(c)
}

/// The grid's transform from its labels: x values along the bottom edge, y values along
/// the left edge; the scale is fitted from the two farthest-apart labels of the x axis.
fn axes_of(img: &RgbImage, cls: &Classes, grid: &LabelReader) -> Option<Axes> {
    let read = grid.read(img, cls);
    let h = f64::from(img.height);
    let value = |t: &str| t.parse::<f64>().ok();
    let xs: Vec<(f64, f64)> = read
        .iter()
        .filter(|(_, r)| r[3] >= h - 2.0)
        .filter_map(|(t, r)| Some(((r[0] + r[2]) / 2.0, value(t)?)))
        .collect();
    let ys: Vec<(f64, f64)> = read
        .iter()
        .filter(|(_, r)| r[0] <= 2.0 && r[3] < h - 2.0)
        .filter_map(|(t, r)| Some(((r[1] + r[3]) / 2.0, value(t)?)))
        .collect();
    let span = |v: &[(f64, f64)]| {
        let lo = v.iter().min_by(|a, b| a.1.total_cmp(&b.1))?;
        let hi = v.iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
        (hi.1 > lo.1).then_some((*lo, *hi))
    };
    let ((px0, v0), (px1, v1)) = span(&xs)?;
    let scale = (px1 - px0) / (v1 - v0);
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let x0 = v0 - px0 / scale;
    let ((py0, w0), _) = span(&ys)?;
    let y0 = w0 + py0 / scale;
    Some(Axes { x0, y0, scale })
}
