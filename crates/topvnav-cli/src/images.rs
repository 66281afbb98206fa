//! Turning simulator images into PNG files a person can look at.

use anyhow::{Context, Result};
use image::{ImageBuffer, Luma};
use std::path::Path;
use topvnav_core::{DepthImage, RgbImage, SemanticImage};
use topvnav_sim::render::category_colour;

use topvnav_eval::pictures::save_png;
pub use topvnav_eval::pictures::save_rgb;

/// Writes depth colour-mapped for people (near = warm, far = cool; the sensor's range
/// spans the whole map) and raw as a 16-bit PNG in millimetres.
pub fn save_depth(depth: &DepthImage, coloured: &Path, raw_mm: &Path) -> Result<()> {
    let mut rgb = RgbImage::new(depth.width, depth.height);
    for (i, d) in depth.data.iter().enumerate() {
        let t = ((d - depth.min) / (depth.max - depth.min)).clamp(0.0, 1.0);
        rgb.data[i * 3..i * 3 + 3].copy_from_slice(&turbo(1.0 - t));
    }
    save_rgb(&rgb, coloured)?;
    let mm: Vec<u16> = depth.data.iter().map(|d| (d * 1000.0).round().clamp(0.0, 65535.0) as u16).collect();
    let buf: ImageBuffer<Luma<u16>, Vec<u16>> =
        ImageBuffer::from_raw(depth.width, depth.height, mm).context("depth buffer has the wrong size")?;
    Ok(save_png(image::DynamicImage::ImageLuma16(buf), raw_mm)?)
}

/// Writes a semantic image: each instance in its category's colour, shaded by instance id
/// so neighbouring instances of one category differ; no object is black.
pub fn save_semantic(sem: &SemanticImage, path: &Path) -> Result<()> {
    let mut rgb = RgbImage::new(sem.width, sem.height);
    for (i, id) in sem.ids.iter().enumerate() {
        if let Some(cat) = (*id != 0).then(|| sem.category_of(*id)).flatten() {
            let c = category_colour(cat);
            let k = 0.75 + 0.25 * f32::from((*id % 4) as u8) / 3.0;
            rgb.data[i * 3..i * 3 + 3].copy_from_slice(&[
                (f32::from(c[0]) * k) as u8,
                (f32::from(c[1]) * k) as u8,
                (f32::from(c[2]) * k) as u8,
            ]);
        }
    }
    Ok(save_rgb(&rgb, path)?)
}

/// A compact approximation of the Turbo colour map, `t` in [0, 1].
fn turbo(t: f32) -> [u8; 3] {
    let r = 0.1357 + t * (4.5974 - t * (42.3277 - t * (130.5887 - t * (150.5666 - t * 58.1375))));
    let g = 0.0914 + t * (2.1856 + t * (4.8052 - t * (14.0195 - t * (4.2109 + t * 2.7747))));
    let b = 0.1067 + t * (12.5925 - t * (60.1097 - t * (109.0745 - t * (88.5066 - t * 26.8183))));
    let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0) as u8;
    [q(r), q(g), q(b)]
}
