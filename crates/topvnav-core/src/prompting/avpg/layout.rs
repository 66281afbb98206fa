//! The [`Layout`] record of an AVPG image: the pixel ↔ world transform and every text box
//! and marker as drawn, which turns a model's answers back into world coordinates.

use super::{AvpgOptions, View};
use crate::category::Category;
use crate::geometry::WorldPoint;
use crate::perception::map::{Cell, MapGeometry};
use serde::{Deserialize, Serialize};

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
