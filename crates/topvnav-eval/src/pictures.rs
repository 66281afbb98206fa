//! The pictures a run keeps: images written as PNG files whole (through
//! [`topvnav_files::write_atomic`]), and an episode's walk drawn over the house's plan.

use crate::run::TrajectoryFile;
use std::path::Path;
use topvnav_core::prompting::canvas::Canvas;
use topvnav_core::{RgbImage, WorldPoint};
use topvnav_files::FileError;
use topvnav_sim::plan::{draw_plan, PlanMarks};

/// Encodes `img` as PNG and writes it as `path`.
pub fn save_png(img: image::DynamicImage, path: &Path) -> Result<(), FileError> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png).map_err(|e| FileError::Io {
        path: path.to_path_buf(),
        action: "encode",
        source: std::io::Error::other(e.to_string()),
    })?;
    topvnav_files::write_atomic(path, &bytes)
}

/// Writes an RGB image as PNG.
pub fn save_rgb(img: &RgbImage, path: &Path) -> Result<(), FileError> {
    let buf = image::RgbImage::from_raw(img.width, img.height, img.data.clone()).ok_or_else(|| FileError::Io {
        path: path.to_path_buf(),
        action: "encode",
        source: std::io::Error::other("the image buffer has the wrong size"),
    })?;
    save_png(image::DynamicImage::ImageRgb8(buf), path)
}

/// The start's colour (a disc with a line the way it faces).
const START: [u8; 3] = [20, 160, 60];
/// The path's colour, and the end's (a ring).
const PATH: [u8; 3] = [30, 90, 230];
/// The moving locations' colour (rings).
const MOVING: [u8; 3] = [255, 130, 0];
/// The goal instances' outline colour.
const GOAL: [u8; 3] = [220, 20, 20];

/// The height of one row of the legend, pixels.
pub const LEGEND_ROW: u32 = 26;

/// The trajectory over the ground-truth plan: start (green), path (blue), stop point, the
/// goal's instances (red outlines) and each decision's moving location (orange rings), with a
/// legend under the plan that says so (the picture explains itself, outside the report too).
pub fn trajectory_picture(world: &topvnav_sim::World, t: &TrajectoryFile) -> Canvas {
    let marks = PlanMarks {
        start: Some(t.start),
        goal: Some(t.goal),
        trajectory: t.positions.iter().map(|p| WorldPoint::new(p[0], p[1])).collect(),
    };
    let (mut plan, view) = draw_plan(world, 60.0, &marks);
    for g in &t.goals {
        let (x, y) = view.px(WorldPoint::new(g[0], g[1]));
        plan.ring(x, y, 6.0, 2.0, MOVING);
    }
    with_legend(plan, &format!("{} instances", t.goal.name().replace('_', " ")))
}

/// `plan` with a legend strip below it: start, path, end, moving locations, goal instances,
/// wrapped onto as many rows as the picture's width needs.
fn with_legend(plan: Canvas, goal: &str) -> Canvas {
    type Swatch = fn(&mut Canvas, f64, f64);
    let items: [(&str, Swatch); 5] = [
        ("start", |c, x, y| {
            c.disc(x, y, 6.0, START);
            c.line(x, y, x + 9.0, y, 3.0, START);
        }),
        ("path", |c, x, y| c.line(x - 8.0, y, x + 8.0, y, 3.0, PATH)),
        ("end", |c, x, y| c.ring(x, y, 6.0, 3.0, PATH)),
        ("moving locations", |c, x, y| c.ring(x, y, 6.0, 2.0, MOVING)),
        ("goal", |c, x, y| {
            for (a, b, p, q) in
                [(-7.0, -5.0, 7.0, -5.0), (7.0, -5.0, 7.0, 5.0), (7.0, 5.0, -7.0, 5.0), (-7.0, 5.0, -7.0, -5.0)]
            {
                c.line(x + a, y + b, x + p, y + q, 2.0, GOAL);
            }
        }),
    ];
    let (w, h) = (plan.image.width, plan.image.height);
    let labels: Vec<String> =
        items.iter().map(|(name, _)| if *name == "goal" { goal.to_string() } else { name.to_string() }).collect();
    // Lay the items out left to right, a new row where one would not fit.
    let mut places = Vec::new();
    let (mut x, mut row) = (12.0, 0u32);
    for label in &labels {
        let width = 28.0 + Canvas::text_size(label, 13.0).0 + 18.0;
        if x > 12.0 && x + width > f64::from(w) {
            (x, row) = (12.0, row + 1);
        }
        places.push((x, row));
        x += width;
    }
    let rows = row + 1;
    let mut out = Canvas::new(w, h + rows * LEGEND_ROW, [255, 255, 255]);
    out.image.data[..plan.image.data.len()].copy_from_slice(&plan.image.data);
    for (((_, swatch), label), (x, row)) in items.iter().zip(&labels).zip(places) {
        let y = f64::from(h + row * LEGEND_ROW) + f64::from(LEGEND_ROW) / 2.0;
        swatch(&mut out, x + 9.0, y);
        out.text(x + 28.0, y - 7.0, label, 13.0, [30, 30, 30]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// How many pixels of `rows` of `img` have exactly `colour`.
    fn count(img: &RgbImage, rows: std::ops::Range<u32>, colour: [u8; 3]) -> usize {
        let w = img.width as usize;
        img.data.chunks_exact(3).enumerate().filter(|(i, px)| rows.contains(&((i / w) as u32)) && *px == colour).count()
    }

    #[test]
    fn the_trajectory_picture_carries_its_own_legend() {
        let world = topvnav_sim::World::new(topvnav_sim::procgen::generate_house(7));
        let (plan, _) = draw_plan(&world, 60.0, &PlanMarks::default());
        let t = TrajectoryFile {
            scene: None,
            goal: topvnav_core::Category::Bed,
            start: topvnav_core::Pose::default(),
            positions: vec![[0.0, 0.0], [1.0, 0.0]],
            goals: vec![[1.0, 1.0]],
            actions: vec![],
        };
        let pic = trajectory_picture(&world, &t).image;
        let (w, h) = (plan.image.width, plan.image.height);
        assert_eq!(pic.width, w);
        assert!(pic.height >= h + LEGEND_ROW && (pic.height - h).is_multiple_of(LEGEND_ROW), "{} vs {h}", pic.height);
        // Every swatch's colour is in the strip, and its text.
        for colour in [START, PATH, MOVING, GOAL, [30, 30, 30]] {
            assert!(count(&pic, h..pic.height, colour) > 5, "{colour:?} missing from the legend");
        }
        // A narrow picture wraps its legend onto more rows.
        let narrow = with_legend(Canvas::new(150, 40, [250, 250, 250]), "bed instances").image;
        assert!(narrow.height >= 40 + 3 * LEGEND_ROW, "{}", narrow.height);
    }
}
