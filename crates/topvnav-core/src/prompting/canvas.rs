//! A small raster canvas for the pictures topvnav draws: the AVPG map image the MLLM
//! reads, ground-truth plans and trajectory plots.
//!
//! Text uses DejaVu Sans, embedded in the binary (no system fonts), rasterised with
//! ab_glyph and alpha-blended, so labels are crisp at 12 px and up.

use crate::perception::observation::RgbImage;
use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use std::sync::OnceLock;

/// An sRGB colour.
pub type Colour = [u8; 3];

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| {
        // The bytes are DejaVu Sans Bold shipped by the `dejavu` crate; parsing them cannot
        // fail unless the crate ships a corrupt font, which its own tests rule out.
        FontRef::try_from_slice(dejavu::sans::bold()).expect("embedded DejaVu Sans is a valid font")
    })
}

/// An RGB image being drawn on, with coordinates in pixels (x right, y down).
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    /// The pixels.
    pub image: RgbImage,
}

impl Canvas {
    /// A canvas filled with one colour.
    pub fn new(width: u32, height: u32, fill: Colour) -> Self {
        let mut image = RgbImage::new(width, height);
        for px in image.data.chunks_exact_mut(3) {
            px.copy_from_slice(&fill);
        }
        Self { image }
    }

    /// Width in pixels.
    pub fn width(&self) -> u32 {
        self.image.width
    }

    /// Height in pixels.
    pub fn height(&self) -> u32 {
        self.image.height
    }

    /// Blends `colour` into pixel (x, y) with opacity `alpha` ∈ [0, 1]; outside is ignored.
    #[inline]
    pub fn blend(&mut self, x: i64, y: i64, colour: Colour, alpha: f32) {
        if x < 0 || y < 0 || x >= i64::from(self.image.width) || y >= i64::from(self.image.height) || alpha <= 0.0 {
            return;
        }
        let i = (y as usize * self.image.width as usize + x as usize) * 3;
        let a = alpha.min(1.0);
        for (dst, src) in self.image.data[i..i + 3].iter_mut().zip(colour) {
            let old = f32::from(*dst);
            *dst = (old + (f32::from(src) - old) * a).round() as u8;
        }
    }

    /// Sets pixel (x, y); outside is ignored.
    #[inline]
    pub fn put(&mut self, x: i64, y: i64, colour: Colour) {
        if x >= 0 && y >= 0 && x < i64::from(self.image.width) && y < i64::from(self.image.height) {
            let i = (y as usize * self.image.width as usize + x as usize) * 3;
            self.image.data[i..i + 3].copy_from_slice(&colour);
        }
    }

    /// The pixel at (x, y).
    pub fn get(&self, x: u32, y: u32) -> Colour {
        self.image.get(x, y)
    }

    /// Fills the pixels whose centres lie in `[x0, x1) × [y0, y1)`, blended with `alpha`.
    pub fn fill_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, colour: Colour, alpha: f32) {
        let (xa, xb) = (x0.min(x1), x0.max(x1));
        let (ya, yb) = (y0.min(y1), y0.max(y1));
        let (w, h) = (f64::from(self.image.width), f64::from(self.image.height));
        let (xs, xe) = ((xa - 0.5).ceil().max(0.0) as i64, (xb - 0.5).ceil().min(w) as i64);
        let (ys, ye) = ((ya - 0.5).ceil().max(0.0) as i64, (yb - 0.5).ceil().min(h) as i64);
        for y in ys..ye {
            for x in xs..xe {
                if alpha >= 1.0 {
                    self.put(x, y, colour);
                } else {
                    self.blend(x, y, colour, alpha);
                }
            }
        }
    }

    /// The outline of a rectangle, `width` pixels thick, inside its edges.
    pub fn stroke_rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, width: f64, colour: Colour) {
        self.fill_rect(x0, y0, x1, y0 + width, colour, 1.0);
        self.fill_rect(x0, y1 - width, x1, y1, colour, 1.0);
        self.fill_rect(x0, y0, x0 + width, y1, colour, 1.0);
        self.fill_rect(x1 - width, y0, x1, y1, colour, 1.0);
    }

    /// An anti-aliased line segment `width` pixels wide with round caps.
    pub fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, width: f64, colour: Colour) {
        let r = width / 2.0;
        let (dx, dy) = (x1 - x0, y1 - y0);
        let len2 = dx * dx + dy * dy;
        let xs = (x0.min(x1) - r - 1.0).floor() as i64;
        let xe = (x0.max(x1) + r + 1.0).ceil() as i64;
        let ys = (y0.min(y1) - r - 1.0).floor() as i64;
        let ye = (y0.max(y1) + r + 1.0).ceil() as i64;
        for y in ys.max(0)..=ye.min(i64::from(self.image.height) - 1) {
            for x in xs.max(0)..=xe.min(i64::from(self.image.width) - 1) {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = if len2 > 0.0 { (((px - x0) * dx + (py - y0) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
                let (ex, ey) = (px - (x0 + t * dx), py - (y0 + t * dy));
                let d = (ex * ex + ey * ey).sqrt();
                let cover = (r + 0.5 - d).clamp(0.0, 1.0) as f32;
                self.blend(x, y, colour, cover);
            }
        }
    }

    /// A filled, anti-aliased disc.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, colour: Colour) {
        self.line(cx, cy, cx, cy, 2.0 * r, colour);
    }

    /// A ring (circle outline) `width` pixels wide.
    pub fn ring(&mut self, cx: f64, cy: f64, r: f64, width: f64, colour: Colour) {
        let xs = (cx - r - width).floor() as i64;
        let xe = (cx + r + width).ceil() as i64;
        let ys = (cy - r - width).floor() as i64;
        let ye = (cy + r + width).ceil() as i64;
        for y in ys..=ye {
            for x in xs..=xe {
                let (ex, ey) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                let d = (ex * ex + ey * ey).sqrt();
                let cover = (width / 2.0 + 0.5 - (d - r).abs()).clamp(0.0, 1.0) as f32;
                self.blend(x, y, colour, cover);
            }
        }
    }

    /// Fills a polygon (even–odd rule) given in pixel coordinates, blended with `alpha`.
    pub fn fill_polygon(&mut self, points: &[(f64, f64)], colour: Colour, alpha: f32) {
        if points.len() < 3 {
            return;
        }
        let ymin = points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min).max(0.0).floor() as i64;
        let ymax = points.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max).min(f64::from(self.image.height)).ceil()
            as i64;
        let mut xs = Vec::new();
        for y in ymin..ymax {
            let sy = y as f64 + 0.5;
            xs.clear();
            for i in 0..points.len() {
                let (a, b) = (points[i], points[(i + 1) % points.len()]);
                if (a.1 <= sy) != (b.1 <= sy) {
                    xs.push(a.0 + (sy - a.1) / (b.1 - a.1) * (b.0 - a.0));
                }
            }
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks_exact(2) {
                let (xa, xb) = ((pair[0] - 0.5).ceil() as i64, (pair[1] - 0.5).ceil() as i64);
                for x in xa.max(0)..xb.min(i64::from(self.image.width)) {
                    self.blend(x, y, colour, alpha);
                }
            }
        }
    }

    /// Width and height in pixels of `text` at `px` pixels per em.
    pub fn text_size(text: &str, px: f32) -> (f64, f64) {
        let f = font().as_scaled(PxScale::from(px));
        let mut w = 0.0f32;
        let mut prev = None;
        for c in text.chars() {
            let g = f.glyph_id(c);
            if let Some(p) = prev {
                w += f.kern(p, g);
            }
            w += f.h_advance(g);
            prev = Some(g);
        }
        (f64::from(w), f64::from(f.ascent() - f.descent()))
    }

    /// Draws `text` with its top-left corner at (x, y), `px` pixels per em.
    pub fn text(&mut self, x: f64, y: f64, text: &str, px: f32, colour: Colour) {
        let f = font();
        let scaled = f.as_scaled(PxScale::from(px));
        let baseline = y as f32 + scaled.ascent();
        let mut pen = x as f32;
        let mut prev = None;
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            if let Some(p) = prev {
                pen += scaled.kern(p, id);
            }
            let glyph = id.with_scale_and_position(PxScale::from(px), ab_glyph::point(pen, baseline));
            pen += scaled.h_advance(id);
            prev = Some(id);
            if let Some(outlined) = f.outline_glyph(glyph) {
                let b = outlined.px_bounds();
                outlined.draw(|gx, gy, cover| {
                    self.blend(b.min.x as i64 + i64::from(gx), b.min.y as i64 + i64::from(gy), colour, cover);
                });
            }
        }
    }

    /// A text label on a filled box with a one-pixel border, top-left at (x, y) rounded to
    /// whole pixels (so a label looks the same wherever it is drawn); returns the box as
    /// `(x0, y0, x1, y1)`.
    pub fn label(&mut self, x: f64, y: f64, text: &str, style: &LabelStyle) -> (f64, f64, f64, f64) {
        let rect = style.rect(x, y, text);
        let pad = style.padding;
        self.fill_rect(rect.0, rect.1, rect.2, rect.3, style.background, 1.0);
        self.stroke_rect(rect.0, rect.1, rect.2, rect.3, 1.0, style.border);
        self.text(rect.0 + pad, rect.1 + pad, text, style.px, style.text);
        rect
    }
}

/// How a [`Canvas::label`] looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelStyle {
    /// Font size, pixels per em.
    pub px: f32,
    /// Text colour.
    pub text: Colour,
    /// Fill colour of the box.
    pub background: Colour,
    /// Border colour of the box.
    pub border: Colour,
    /// Space between text and border, pixels.
    pub padding: f64,
}

impl LabelStyle {
    /// The size of a label box for `text`, without drawing it.
    pub fn size(&self, text: &str) -> (f64, f64) {
        let (w, h) = Canvas::text_size(text, self.px);
        (w + 2.0 * self.padding, h + 2.0 * self.padding)
    }

    /// The box `(x0, y0, x1, y1)` that [`Canvas::label`] draws for `text` at `(x, y)`,
    /// pixels: known before anything is drawn, so other elements can keep clear of it.
    pub fn rect(&self, x: f64, y: f64, text: &str) -> (f64, f64, f64, f64) {
        let (w, h) = self.size(text);
        (x.round(), y.round(), (x + w).round(), (y + h).round())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_drawn_where_measured() {
        let mut c = Canvas::new(200, 40, [255, 255, 255]);
        let (w, h) = Canvas::text_size("toilet", 14.0);
        assert!(w > 30.0 && w < 70.0 && h > 12.0 && h < 20.0, "{w} × {h}");
        c.text(10.0, 10.0, "toilet", 14.0, [0, 0, 0]);
        let dark = |x0: u32, x1: u32| {
            (x0..x1).flat_map(|x| (0..40).map(move |y| (x, y))).filter(|&(x, y)| c.get(x, y)[0] < 128).count()
        };
        assert!(dark(10, 10 + w as u32 + 1) > 40);
        assert_eq!(dark(0, 9), 0);
        assert_eq!(dark(10 + w as u32 + 2, 200), 0);
    }

    #[test]
    fn shapes_cover_what_they_should() {
        let mut c = Canvas::new(50, 50, [0, 0, 0]);
        c.fill_rect(10.0, 10.0, 20.0, 15.0, [255, 0, 0], 1.0);
        assert_eq!(c.get(10, 10), [255, 0, 0]);
        assert_eq!(c.get(19, 14), [255, 0, 0]);
        assert_eq!(c.get(20, 14), [0, 0, 0]);
        c.fill_polygon(&[(30.0, 30.0), (40.0, 30.0), (40.0, 40.0)], [0, 255, 0], 1.0);
        assert_eq!(c.get(38, 32), [0, 255, 0]);
        assert_eq!(c.get(31, 38), [0, 0, 0]);
        c.disc(5.0, 40.0, 3.0, [0, 0, 255]);
        assert_eq!(c.get(5, 40), [0, 0, 255]);
        assert_eq!(c.get(5, 45), [0, 0, 0]);
    }
}
