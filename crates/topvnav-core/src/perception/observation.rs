//! What a camera delivers at one step: RGB, depth in metres, an optional semantic image,
//! the camera's pose and its pinhole intrinsics.
//!
//! The built-in simulator produces these, and so will Habitat or a robot. Depth is
//! *planar* depth (distance along the optical axis), as Habitat's depth sensor gives it.

use crate::category::Category;
use crate::geometry::{Pose, WorldPoint};
use crate::habitat::DepthEncoding;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// Pinhole intrinsics of a camera with square pixels and the principal point at the
/// image centre, defined by its horizontal field of view as Habitat defines its sensors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Horizontal field of view, radians.
    pub hfov: f64,
}

impl Intrinsics {
    /// Habitat ObjectNav's RGB-D sensor: 640 × 480, HFOV 79°.
    pub fn habitat_objectnav() -> Self {
        Self { width: 640, height: 480, hfov: 79f64.to_radians() }
    }

    /// Focal length in pixels (the same horizontally and vertically).
    pub fn focal(&self) -> f64 {
        f64::from(self.width) / 2.0 / (self.hfov / 2.0).tan()
    }

    /// The vertical field of view implied by the image size, radians.
    pub fn vfov(&self) -> f64 {
        2.0 * (f64::from(self.height) / 2.0 / self.focal()).atan()
    }

    /// Normalised ray of pixel centre (u + ½, v + ½): `(a, b)` with `a` to the right and
    /// `b` downwards, per metre along the optical axis.
    pub fn ray(&self, u: u32, v: u32) -> (f64, f64) {
        let f = self.focal();
        let a = (f64::from(u) + 0.5 - f64::from(self.width) / 2.0) / f;
        let b = (f64::from(v) + 0.5 - f64::from(self.height) / 2.0) / f;
        (a, b)
    }

    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// Where the camera is: the agent's floor pose plus the camera's height and tilt.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraPose {
    /// The agent's position and heading on the floor.
    pub pose: Pose,
    /// Height of the optical centre above the floor, metres.
    pub height: f64,
    /// Tilt of the optical axis, radians, positive looking up.
    pub pitch: f64,
}

impl CameraPose {
    /// World direction (east, north, up) of a normalised camera ray `(a, b)` from
    /// [`Intrinsics::ray`], scaled so that one unit of the ray parameter is one metre of
    /// planar depth.
    pub fn ray_direction(&self, a: f64, b: f64) -> [f64; 3] {
        let f = self.pose.forward();
        let right = WorldPoint::new(f.y, -f.x);
        let (sp, cp) = self.pitch.sin_cos();
        let along = cp + b * sp;
        [along * f.x + a * right.x, along * f.y + a * right.y, sp - b * cp]
    }

    /// The world point (east, north, up above the floor) seen at pixel (u, v) with planar
    /// depth `depth` metres.
    pub fn unproject(&self, intrinsics: &Intrinsics, u: u32, v: u32, depth: f64) -> [f64; 3] {
        let (a, b) = intrinsics.ray(u, v);
        let d = self.ray_direction(a, b);
        [self.pose.position.x + depth * d[0], self.pose.position.y + depth * d[1], self.height + depth * d[2]]
    }
}

/// An 8-bit RGB image, row-major, three bytes a pixel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RgbImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width * height * 3` bytes, rows top to bottom.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// A black image.
    pub fn new(width: u32, height: u32) -> Self {
        Self { width, height, data: vec![0; width as usize * height as usize * 3] }
    }

    /// The pixel at column `u`, row `v`.
    pub fn get(&self, u: u32, v: u32) -> [u8; 3] {
        let i = (v as usize * self.width as usize + u as usize) * 3;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }
}

/// Planar depth in metres, row-major; values are clamped to `[min, max]` as Habitat does.
/// The values may be borrowed for the one step that reads them (a sensor's metres, read
/// where the sensor's array holds them: [`Self::from_sensor`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DepthImage<'a> {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Metres along the optical axis.
    pub data: Cow<'a, [f32]>,
    /// The sensor's minimum range; nearer surfaces read this value.
    pub min: f32,
    /// The sensor's maximum range; farther surfaces (or none) read this value.
    pub max: f32,
}

/// How far short of the sensor's maximum range a depth still counts as a surface, metres:
/// a ray with no return reads the maximum, and nothing closer than this to it is taken for
/// one (a 5 m sensor's surfaces end at 4.99 m).
pub const NO_RETURN_MARGIN: f64 = 0.01;

impl<'a> DepthImage<'a> {
    /// The depths that are surfaces rather than "nothing seen", metres: above this frame's
    /// minimum range and below its maximum range less [`NO_RETURN_MARGIN`] (both ends
    /// excluded). Every reader of depth (the map, object fusion) takes the range from the
    /// frame itself, so a 3 m sensor's no-return pixels are as empty as a 5 m sensor's. A
    /// value at the minimum is no return either: habitat-lab's depth sensor clips habitat-
    /// sim's holes (a ray that hit no mesh reads 0) up to `min_depth`, where they cannot be
    /// told from a surface nearer than the sensor's range, and such a surface, read at the
    /// minimum, would place its obstacle behind itself and mark free the floor it stands on.
    #[inline]
    pub fn surface_range(&self) -> (f64, f64) {
        (f64::from(self.min).max(0.0), f64::from(self.max) - NO_RETURN_MARGIN)
    }

    /// The image of a sensor's values in `encoding` (of a range `min..max` metres): metres
    /// that are all finite are borrowed as they are; otherwise the metres are decoded into
    /// an image of their own (one pass that vectorises), a value that is not finite reading
    /// as the maximum range (no return, as Habitat's sensor reports it). Normalised depth is
    /// decoded here rather than where it is read: the readers' loops stay those of metres,
    /// and one pass costs less than decoding each read (measured, docs/experiments.md).
    pub fn from_sensor(
        width: u32,
        height: u32,
        values: &'a [f32],
        min: f32,
        max: f32,
        encoding: DepthEncoding,
    ) -> Self {
        // Checked only for metres (decoding replaces what is not finite anyway), with no
        // early exit, so that the check vectorises: the common case is all finite.
        let finite = || values.iter().fold(true, |ok, v| ok & v.is_finite());
        let data = if encoding == DepthEncoding::Metres && finite() {
            Cow::Borrowed(values)
        } else {
            Cow::Owned(encoding.decode_all(values, min, max))
        };
        Self { width, height, data, min, max }
    }

    /// The depth at column `u`, row `v`, metres.
    pub fn get(&self, u: u32, v: u32) -> f32 {
        self.data[v as usize * self.width as usize + u as usize]
    }

    /// The same image owning its values.
    pub fn into_owned(self) -> DepthImage<'static> {
        let Self { width, height, data, min, max } = self;
        DepthImage { width, height, data: Cow::Owned(data.into_owned()), min, max }
    }
}

/// Instance ids per pixel (0 = no object: floor, wall, ceiling) with each id's category;
/// the ids may be borrowed for the one step that reads them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SemanticImage<'a> {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Instance id per pixel.
    pub ids: Cow<'a, [u32]>,
    /// The category of every instance id that occurs in `ids`, sorted by id.
    pub categories: Vec<(u32, Category)>,
}

impl SemanticImage<'_> {
    /// The instance id at column `u`, row `v`.
    pub fn get(&self, u: u32, v: u32) -> u32 {
        self.ids[v as usize * self.width as usize + u as usize]
    }

    /// The category of an instance id, if the image shows it.
    pub fn category_of(&self, id: u32) -> Option<Category> {
        self.categories.binary_search_by_key(&id, |(i, _)| *i).ok().map(|k| self.categories[k].1)
    }

    /// How many pixels show instance `id`.
    pub fn pixel_count(&self, id: u32) -> usize {
        self.ids.iter().filter(|&&i| i == id).count()
    }

    /// The same image owning its ids.
    pub fn into_owned(self) -> SemanticImage<'static> {
        let Self { width, height, ids, categories } = self;
        SemanticImage { width, height, ids: Cow::Owned(ids.into_owned()), categories }
    }
}

/// Everything the agent receives at one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Observation<'a> {
    /// Colour image.
    pub rgb: RgbImage,
    /// Planar depth, metres.
    pub depth: DepthImage<'a>,
    /// Instance segmentation, where the source has one (the simulator does; a robot may not).
    pub semantic: Option<SemanticImage<'a>>,
    /// The camera pose the images were taken from.
    pub camera: CameraPose,
    /// The camera's intrinsics.
    pub intrinsics: Intrinsics,
}

impl Observation<'_> {
    /// The same observation owning its images (to keep beyond the step that borrowed them).
    pub fn into_owned(self) -> Observation<'static> {
        Observation {
            rgb: self.rgb,
            depth: self.depth.into_owned(),
            semantic: self.semantic.map(SemanticImage::into_owned),
            camera: self.camera,
            intrinsics: self.intrinsics,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn habitat_intrinsics_have_the_right_focal_length() {
        let k = Intrinsics::habitat_objectnav();
        // 320 / tan(39.5°) = 388.19...
        assert!((k.focal() - 388.1917).abs() < 1e-3, "{}", k.focal());
        assert!((k.vfov().to_degrees() - 63.46).abs() < 0.05, "{}", k.vfov().to_degrees());
    }

    #[test]
    fn a_sensors_metres_are_read_in_place_and_anything_else_is_decoded_once() {
        // Metres, all finite: borrowed, the sensor's own array.
        let metres = [0.5f32, 2.0, 5.0, 3.0];
        let img = DepthImage::from_sensor(2, 2, &metres, 0.5, 5.0, DepthEncoding::Metres);
        assert!(matches!(img.data, Cow::Borrowed(_)) && img.data.as_ptr() == metres.as_ptr());
        assert_eq!([img.get(0, 0), img.get(1, 0), img.get(0, 1), img.get(1, 1)], [0.5, 2.0, 5.0, 3.0]);
        // No return (NaN, ∞) reads as the maximum range, in an image of its own.
        let gaps = [f32::NAN, 2.0, f32::INFINITY, 3.0];
        let img = DepthImage::from_sensor(2, 2, &gaps, 0.5, 5.0, DepthEncoding::Metres);
        assert!(matches!(img.data, Cow::Owned(_)));
        assert_eq!([img.get(0, 0), img.get(1, 0), img.get(0, 1), img.get(1, 1)], [5.0, 2.0, 5.0, 3.0]);
        // Normalised in 0.5–5 m: 0 → 0.5 m, 0.5 → 2.75 m, 1 → 5 m, 0.25 → 1.625 m.
        let normalised = [0.0f32, 0.5, 1.0, 0.25];
        let img = DepthImage::from_sensor(2, 2, &normalised, 0.5, 5.0, DepthEncoding::Normalized);
        assert_eq!([img.get(0, 0), img.get(1, 0), img.get(0, 1), img.get(1, 1)], [0.5, 2.75, 5.0, 1.625]);
        // Kept beyond the step: owned, the same values.
        let borrowed = DepthImage::from_sensor(2, 2, &metres, 0.5, 5.0, DepthEncoding::Metres);
        let kept = borrowed.clone().into_owned();
        assert!(matches!(kept.data, Cow::Owned(_)) && kept == borrowed);
    }

    #[test]
    fn unproject_centre_pixel_lies_on_the_optical_axis() {
        let k = Intrinsics { width: 2, height: 2, hfov: std::f64::consts::FRAC_PI_2 };
        let cam = CameraPose {
            pose: Pose::new(WorldPoint::new(1.0, 2.0), std::f64::consts::FRAC_PI_2),
            height: 0.88,
            pitch: 0.0,
        };
        // Pixel (1, 1) has its centre at (1.5, 1.5): a = b = 0.5 / f with f = 1.
        let p = cam.unproject(&k, 1, 1, 2.0);
        // Facing north: right is east. a = 0.5, b = 0.5 → 1 m right, 1 m down at 2 m depth.
        assert!((p[0] - 2.0).abs() < 1e-12 && (p[1] - 4.0).abs() < 1e-12, "{p:?}");
        assert!((p[2] - (0.88 - 1.0)).abs() < 1e-12);
        // Looking 90° up, the optical axis is +z.
        let up = CameraPose { pitch: std::f64::consts::FRAC_PI_2, ..cam };
        let d = up.ray_direction(0.0, 0.0);
        assert!(d[0].abs() < 1e-12 && d[1].abs() < 1e-12 && (d[2] - 1.0).abs() < 1e-12);
    }
}
