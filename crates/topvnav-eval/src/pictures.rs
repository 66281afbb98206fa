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

/// The trajectory over the ground-truth plan: start (green), path (blue), stop point, the
/// goal's instances (red outlines) and each decision's moving location (orange rings).
pub fn trajectory_picture(world: &topvnav_sim::World, t: &TrajectoryFile) -> Canvas {
    let marks = PlanMarks {
        start: Some(t.start),
        goal: Some(t.goal),
        trajectory: t.positions.iter().map(|p| WorldPoint::new(p[0], p[1])).collect(),
    };
    let (mut plan, view) = draw_plan(world, 60.0, &marks);
    for g in &t.goals {
        let (x, y) = view.px(WorldPoint::new(g[0], g[1]));
        plan.ring(x, y, 6.0, 2.0, [255, 130, 0]);
    }
    plan
}
