//! One habitat-lab frame as the agent's observation: numpy's arrays borrowed for the step
//! (semantic ids and metres of depth read where numpy holds them, normalised depth decoded
//! into metres once, colour copied), the GPS and compass reading turned into the camera's
//! pose, the camera tilt tracked by the caller. The agent class and the habitat-lab
//! environment of the evaluation loop both read frames through [`Frame::observation`].

use crate::{hwc, value_error};
use numpy::{PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use topvnav_core::habitat::{DepthEncoding, GpsCompass};
use topvnav_core::{CameraPose, Category, DepthImage, Observation, RgbImage, SemanticImage};
use topvnav_eval::DetectorKind;
use topvnav_sim::SensorConfig;

/// The tuple `topvnav._frame` makes: rgb, depth, GPS, compass, semantic.
type FrameTuple<'py> = (
    Option<PyReadonlyArrayDyn<'py, u8>>,
    PyReadonlyArrayDyn<'py, f32>,
    [f32; 2],
    f32,
    Option<PyReadonlyArrayDyn<'py, u32>>,
);

/// One frame's arrays and reading, as the Python side hands them over.
pub struct Frame<'py> {
    /// (H, W, 3) uint8, absent where nothing reads colour.
    pub rgb: Option<PyReadonlyArrayDyn<'py, u8>>,
    /// (H, W[, 1]) float32 in the sensor's encoding.
    pub depth: PyReadonlyArrayDyn<'py, f32>,
    /// [forward, right] of the start, metres (habitat-lab's `EpisodicGPSSensor`).
    pub gps: [f32; 2],
    /// Radians counter-clockwise (habitat-lab's `EpisodicCompassSensor`).
    pub compass: f32,
    /// (H, W[, 1]) uint32 instance ids, for the detectors that read semantics.
    pub semantic: Option<PyReadonlyArrayDyn<'py, u32>>,
}

impl<'py> Frame<'py> {
    /// The frame of a Python tuple `(rgb or None, depth, (gps_forward, gps_right), compass,
    /// semantic or None)`, as `topvnav._frame` prepares it.
    pub fn extract(t: &Bound<'py, PyAny>) -> PyResult<Self> {
        let (rgb, depth, gps, compass, semantic): FrameTuple<'py> = t.extract()?;
        Ok(Self { rgb, depth, gps, compass, semantic })
    }

    /// The agent's observation of this frame: `sensors` give the camera (its resolution is
    /// the frame's), `encoding` the depth's, `pitch` the camera's tilt, `categories` the
    /// scene's instance ids by category (the semantic detectors need them), `detector` who
    /// sees (the HTTP detector reads colour, the others semantics).
    pub fn observation<'a>(
        &'a self,
        sensors: &SensorConfig,
        encoding: DepthEncoding,
        pitch: f64,
        categories: &[(u32, Category)],
        detector: DetectorKind,
    ) -> PyResult<Observation<'a>> {
        let needs_rgb = detector == DetectorKind::Http;
        if !(self.gps.iter().all(|v| v.is_finite()) && self.compass.is_finite()) {
            return Err(value_error(format!(
                "gps and compass must be finite numbers, got gps {:?}, compass {}",
                self.gps, self.compass
            )));
        }
        let (h, w, _) = hwc(self.depth.shape(), "depth", &[1])?;
        if h > 4096 || w > 4096 || h < 16 || w < 16 {
            return Err(value_error(format!("depth is {h}×{w}; images from 16 to 4096 pixels a side are accepted")));
        }
        let rgb_data = match &self.rgb {
            Some(rgb) => {
                let (rh, rw, _) = hwc(rgb.shape(), "rgb", &[3])?;
                if (rh, rw) != (h, w) {
                    return Err(value_error(format!("depth is {h}×{w} but rgb is {rh}×{rw}")));
                }
                rgb.as_slice().map_err(|_| value_error("rgb must be C-contiguous"))?.to_vec()
            }
            None if needs_rgb => return Err(value_error("the HTTP detector reads colour: observations need 'rgb'")),
            None => Vec::new(),
        };
        let (cw, ch) = if self.rgb.is_some() { (w as u32, h as u32) } else { (0, 0) };
        let depth = self.depth.as_slice().map_err(|_| value_error("depth must be C-contiguous"))?;
        let semantic = match &self.semantic {
            None => None,
            Some(a) => {
                let (sh, sw, _) = hwc(a.shape(), "semantic", &[1])?;
                if (sh, sw) != (h, w) {
                    return Err(value_error(format!("semantic is {sh}×{sw} but depth is {h}×{w}")));
                }
                if categories.is_empty() && detector != DetectorKind::Http {
                    return Err(value_error(
                        "semantic ids were given but no semantic_categories: the ground-truth and simulated detectors \
                         cannot tell what they are; call reset(goal, semantic_categories={id: name}) (topvnav.sim.Env's \
                         semantic_categories(), or the scene's semantic annotations)",
                    ));
                }
                let ids = a.as_slice().map_err(|_| value_error("semantic must be C-contiguous"))?;
                Some(SemanticImage {
                    width: w as u32,
                    height: h as u32,
                    ids: ids.into(),
                    categories: categories.to_vec(),
                })
            }
        };
        let reading = GpsCompass { gps: self.gps, compass: self.compass };
        let mut intrinsics = sensors.intrinsics();
        intrinsics.width = w as u32;
        intrinsics.height = h as u32;
        Ok(Observation {
            rgb: RgbImage { width: cw, height: ch, data: rgb_data },
            depth: DepthImage::from_sensor(w as u32, h as u32, depth, sensors.min_depth, sensors.max_depth, encoding),
            semantic,
            camera: CameraPose { pose: reading.episode_pose(), height: sensors.camera_height, pitch },
            intrinsics,
        })
    }
}
