//! Object detection: the `Detector` trait the agent asks "what is in this frame", and the
//! ground-truth detector that reads a simulator's semantic image.

use crate::category::Category;
use crate::perception::observation::Observation;
use serde::{Deserialize, Serialize};

/// One detected object in one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// What it is.
    pub category: Category,
    /// Confidence in [0, 1].
    pub score: f32,
    /// Bounding box in pixels, `[u0, v0, u1, v1]` with exclusive ends.
    pub bbox: [u32; 4],
    /// Row-major indices of the object's pixels, when the detector segments; otherwise the
    /// box stands for the object.
    pub mask: Option<Vec<u32>>,
}

impl Detection {
    /// The pixels that belong to the object: the mask, or every pixel of the box.
    pub fn pixels(&self, width: u32) -> Vec<u32> {
        match &self.mask {
            Some(m) => m.clone(),
            None => {
                let [u0, v0, u1, v1] = self.bbox;
                (v0..v1).flat_map(|v| (u0..u1).map(move |u| v * width + u)).collect()
            }
        }
    }
}

/// The box `[u0, v0, u1, v1]` (exclusive ends) of row-major pixel indices in an image `width`
/// wide; `[u32::MAX, u32::MAX, 0, 0]` for no pixels.
pub fn bounding_box(pixels: &[u32], width: u32) -> [u32; 4] {
    let (mut u0, mut v0, mut u1, mut v1) = (u32::MAX, u32::MAX, 0, 0);
    for &i in pixels {
        let (u, v) = (i % width, i / width);
        u0 = u0.min(u);
        v0 = v0.min(v);
        u1 = u1.max(u + 1);
        v1 = v1.max(v + 1);
    }
    [u0, v0, u1, v1]
}

/// Why a detector produced nothing for a frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DetectorError {
    /// The detector needs an input the observation lacks.
    #[error("the observation has no {0}")]
    MissingInput(&'static str),
    /// A remote detector failed; `cause` names its counter (`timeout`, `http_error`,
    /// `transport`, `unusable_reply`).
    #[error("detector failed ({cause}): {message}")]
    Failed {
        /// The failure counter's name.
        cause: &'static str,
        /// What happened.
        message: String,
    },
}

impl DetectorError {
    /// The name this failure is counted under.
    pub fn cause(&self) -> &'static str {
        match self {
            DetectorError::MissingInput(_) => "missing_input",
            DetectorError::Failed { cause, .. } => cause,
        }
    }
}

/// Finds objects of the given categories in a frame.
pub trait Detector: Send {
    /// The detections of `categories` in `obs`.
    fn detect(&mut self, obs: &Observation, categories: &[Category]) -> Result<Vec<Detection>, DetectorError>;

    /// A new episode begins; `episode` names it (its id). A detector whose mistakes are
    /// drawn at random keys them on it, so an episode's detections are the same on every
    /// run whatever ran before it; others ignore it.
    fn begin_episode(&mut self, episode: &str) {
        let _ = episode;
    }

    /// What the detector had to cut since it was last asked (a reply over a limit), by cause;
    /// the agent counts these with the failures.
    fn take_notes(&mut self) -> Vec<&'static str> {
        Vec::new()
    }
}

/// Reads instances off the semantic image, as a perfect detector would see them; a far,
/// tiny glimpse is not a detection.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GroundTruthDetector {
    /// Fewest pixels an instance needs to count.
    pub min_pixels: usize,
    /// Instances whose median depth is farther than this are ignored, metres.
    pub max_depth: f32,
}

impl Default for GroundTruthDetector {
    fn default() -> Self {
        Self { min_pixels: 150, max_depth: 4.5 }
    }
}

impl Detector for GroundTruthDetector {
    fn detect(&mut self, obs: &Observation, categories: &[Category]) -> Result<Vec<Detection>, DetectorError> {
        let sem = obs.semantic.as_ref().ok_or(DetectorError::MissingInput("semantic image"))?;
        let wanted: Vec<(u32, Category)> =
            sem.categories.iter().copied().filter(|(_, c)| categories.is_empty() || categories.contains(c)).collect();
        let mut pixels: Vec<Vec<u32>> = vec![Vec::new(); wanted.len()];
        if !wanted.is_empty() {
            for (i, id) in sem.ids.iter().enumerate() {
                if *id != 0 {
                    if let Ok(k) = wanted.binary_search_by_key(id, |(wid, _)| *wid) {
                        pixels[k].push(i as u32);
                    }
                }
            }
        }
        let w = sem.width;
        let mut out = Vec::new();
        for ((_, category), px) in wanted.into_iter().zip(pixels) {
            if px.len() < self.min_pixels {
                continue;
            }
            let mut depths: Vec<f32> = px.iter().map(|&i| obs.depth.data[i as usize]).collect();
            let mid = depths.len() / 2;
            let median = *depths.select_nth_unstable_by(mid, f32::total_cmp).1;
            if median > self.max_depth {
                continue;
            }
            out.push(Detection { category, score: 1.0, bbox: bounding_box(&px, w), mask: Some(px) });
        }
        Ok(out)
    }
}
