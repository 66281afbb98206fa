//! The layers of an AVPG image that need no layout decisions: the map's cells, the
//! coordinate grid and its labels, the legend.

use super::{palette, AvpgOptions, Layout};
use crate::geometry::WorldPoint;
use crate::perception::map::TopViewMap;
use crate::prompting::canvas::{Canvas, Colour};

/// Fills every pixel with the colour of the map cell under its centre.
pub(super) fn draw_cells(c: &mut Canvas, map: &TopViewMap, layout: &Layout, opts: &AvpgOptions) {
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
    use crate::perception::map::cell_flags::*;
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

pub(super) fn grid_values(lo: f64, hi: f64, spacing: f64) -> impl Iterator<Item = f64> {
    let start = (lo / spacing).ceil() as i64;
    let end = (hi / spacing).floor() as i64;
    (start..=end).map(move |k| k as f64 * spacing)
}

pub(super) fn draw_grid_lines(c: &mut Canvas, l: &Layout) {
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

pub(super) fn draw_grid_labels(c: &mut Canvas, l: &Layout) {
    let style = super::GRID_LABEL;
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

pub(super) fn draw_legend(c: &mut Canvas, opts: &AvpgOptions) {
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
    c.stroke_rect(x0, y0, x0 + w, y0 + h, 1.0, palette::LEGEND_BORDER);
    for (k, (name, colour)) in items.iter().enumerate() {
        let y = y0 + 4.0 + row * k as f64;
        c.fill_rect(x0 + 5.0, y + 2.0, x0 + 18.0, y + 15.0, *colour, 1.0);
        c.stroke_rect(x0 + 5.0, y + 2.0, x0 + 18.0, y + 15.0, 1.0, [90, 90, 90]);
        c.text(x0 + 23.0, y + 1.0, name, px, [20, 20, 20]);
    }
}
