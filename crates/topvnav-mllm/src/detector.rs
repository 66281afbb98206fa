//! The HTTP detector protocol (`--detector http`): the agent POSTs each RGB frame as a PNG
//! with the category list and gets JSON detections back, so a Grounding DINO, YOLO or
//! Mask R-CNN server in any language is a short wrapper (docs/detector-protocol.md).
//!
//! Request: `{"image": BASE64_PNG, "width": W, "height": H, "categories": [NAME, …]}`.
//! Reply: `{"detections": [{"category": NAME, "score": S, "box": [x0, y0, x1, y1],
//! "mask": MASK?}]}` with the box in pixels (exclusive ends) and the optional mask either
//! `{"rle": {"size": [H, W], "counts": [n0, n1, …]}}` (COCO's uncompressed RLE:
//! column-major runs, background first) or `{"polygon": [[x, y], …]}` (one ring, pixel
//! coordinates). A failure (timeout, HTTP error, unreadable reply) is an error with a cause;
//! the agent counts it and sees no detections in that frame.

use crate::breaker::CircuitBreaker;
use crate::openai::{png_bytes, transport_error};
use base64::Engine;
use serde::Deserialize;
use topvnav_core::perception::detection::{Detection, Detector, DetectorError};
use topvnav_core::reasoning::reasoner::ReasonerError;
use topvnav_core::{Category, Observation};

/// What one reply may cost: beyond these the reply is cut (best-scored detections kept,
/// masks beyond the budget replaced by their boxes) and the cut is counted, never an abort.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplyLimits {
    /// Detections kept per frame, the best-scored first.
    pub max_detections: usize,
    /// Mask pixels decoded per frame, all masks together; a mask that would exceed it stands
    /// as its box.
    pub max_mask_pixels: usize,
    /// Longest reply read, bytes; a longer one is a failed frame (`reply_too_large`).
    pub max_reply_bytes: usize,
    /// Polygon vertices rasterised per frame, all masks together; a polygon that would
    /// exceed it stands as its box (`polygon_cut`). Rasterising costs rows × vertices.
    pub max_polygon_vertices: usize,
}

impl Default for ReplyLimits {
    /// 100 detections, masks worth four full 640 × 480 frames, 8 MiB, polygons of 16,384
    /// vertices in all (four masks of 4,096).
    fn default() -> Self {
        Self {
            max_detections: 100,
            max_mask_pixels: 4 * 640 * 480,
            max_reply_bytes: 8 * 1024 * 1024,
            max_polygon_vertices: 16_384,
        }
    }
}

/// Where and how to reach a detection server: `[detector.http]` of a topvnav
/// configuration, deserialised as it is (docs/config.md).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HttpDetectorConfig {
    /// The endpoint that takes the POST, e.g. `http://localhost:8001/detect` (`--detector-url`).
    pub url: Option<String>,
    /// Per-request timeout, seconds.
    pub timeout_s: f64,
    /// Detections scoring below this are dropped.
    pub min_score: f32,
    /// A reply keeps at most this many detections per frame, the best-scored (the cut is
    /// counted as `detections_cut`).
    pub max_detections: usize,
    /// Mask pixels decoded per frame, all masks together; masks beyond stand as their boxes
    /// (counted as `masks_cut`).
    pub max_mask_pixels: usize,
    /// Longest reply read, bytes; a longer one leaves the frame without detections
    /// (counted as `reply_too_large`).
    pub max_reply_bytes: usize,
    /// Polygon vertices rasterised per frame, all masks together; a polygon beyond stands
    /// as its box (counted as `polygon_cut`).
    pub max_polygon_vertices: usize,
    /// After this many frames in a row failed on the server's side (timeouts, HTTP errors,
    /// transport errors), the server is not asked for `breaker_cooldown_s`; those frames
    /// have no detections, counted as `circuit_open` (0: never).
    pub breaker_failures: u32,
    /// How long an open circuit stays open, seconds.
    pub breaker_cooldown_s: f64,
    /// Categories asked for when the agent asks for "all" (empty: the whole vocabulary).
    #[serde(skip)]
    pub categories: Vec<Category>,
}

impl Default for HttpDetectorConfig {
    /// 10 s timeout, score ≥ 0.5, every category, the default [`ReplyLimits`], the circuit
    /// opened for 60 s after 5 failed frames in a row.
    fn default() -> Self {
        let limits = ReplyLimits::default();
        Self {
            url: None,
            timeout_s: 10.0,
            min_score: 0.5,
            max_detections: limits.max_detections,
            max_mask_pixels: limits.max_mask_pixels,
            max_reply_bytes: limits.max_reply_bytes,
            max_polygon_vertices: limits.max_polygon_vertices,
            breaker_failures: 5,
            breaker_cooldown_s: 60.0,
            categories: Vec::new(),
        }
    }
}

impl HttpDetectorConfig {
    /// The defaults for a server at `url`.
    pub fn new(url: &str) -> Self {
        Self { url: Some(url.to_string()), ..Self::default() }
    }

    /// What one reply may cost.
    pub fn limits(&self) -> ReplyLimits {
        ReplyLimits {
            max_detections: self.max_detections,
            max_mask_pixels: self.max_mask_pixels,
            max_reply_bytes: self.max_reply_bytes,
            max_polygon_vertices: self.max_polygon_vertices,
        }
    }

    /// The endpoint (empty when unset).
    fn endpoint(&self) -> &str {
        self.url.as_deref().unwrap_or_default()
    }
}

/// The client.
pub struct HttpDetector {
    config: HttpDetectorConfig,
    agent: ureq::Agent,
    breaker: CircuitBreaker,
    notes: Vec<&'static str>,
    /// Requests sent.
    pub requests: u32,
}

/// What [`parse_detections`] had to cut or refuse.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Cuts {
    /// Detections left out beyond `max_detections`.
    pub detections: usize,
    /// Masks that stood as their boxes because the pixel budget was spent.
    pub masks: usize,
    /// Polygons that stood as their boxes because the vertex budget was spent.
    pub polygons: usize,
    /// Detections refused as the protocol forbids them: a score outside [0, 1], or an RLE
    /// mask of another size than the frame or whose runs do not cover it.
    pub invalid: usize,
}

fn failed(cause: &'static str, message: impl Into<String>) -> DetectorError {
    DetectorError::Failed { cause, message: message.into() }
}

impl HttpDetector {
    /// A client for `config`.
    pub fn new(config: HttpDetectorConfig) -> Self {
        let agent = crate::http::client(crate::openai::secs(config.timeout_s));
        let breaker = CircuitBreaker::new(
            config.endpoint(),
            config.breaker_failures,
            crate::openai::secs(config.breaker_cooldown_s),
        );
        Self { config, agent, breaker, notes: Vec::new(), requests: 0 }
    }

    /// One frame's request and reply.
    fn ask(&mut self, obs: &Observation, categories: &[Category]) -> Result<Vec<Detection>, DetectorError> {
        let asked: Vec<&str> = match (categories, self.config.categories.as_slice()) {
            ([], []) => Category::ALL.iter().map(|c| c.name()).collect(),
            ([], configured) => configured.iter().map(|c| c.name()).collect(),
            (given, _) => given.iter().map(|c| c.name()).collect(),
        };
        let png = png_bytes(&obs.rgb, u32::MAX);
        let body = serde_json::json!({
            "image": base64::engine::general_purpose::STANDARD.encode(&png),
            "width": obs.rgb.width,
            "height": obs.rgb.height,
            "categories": asked,
        });
        self.requests += 1;
        // Waiting on the server holds no core ([`crate::gate`]).
        let request = self.agent.post(self.config.endpoint()).header("Content-Type", "application/json");
        let reply = match crate::gate::waiting(|| request.send(&body.to_string()).map_err(Box::new)) {
            Ok(r) if (300..400).contains(&r.status().as_u16()) => {
                let to = crate::http::location(&r);
                return Err(failed(
                    "redirect",
                    format!("HTTP {} redirecting to {to:?}; redirects are never followed", r.status().as_u16()),
                ));
            }
            Ok(r) if !(200..300).contains(&r.status().as_u16()) => {
                return Err(failed("http_error", format!("HTTP {}", r.status().as_u16())))
            }
            Ok(r) => r,
            Err(e) => {
                return Err(match transport_error(&e) {
                    ReasonerError::Timeout => failed("timeout", e.to_string()),
                    other => failed("transport", other.to_string()),
                })
            }
        };
        let limits = self.config.limits();
        let max = limits.max_reply_bytes;
        let mut buf = Vec::new();
        std::io::Read::read_to_end(&mut std::io::Read::take(crate::http::body(reply), max as u64 + 1), &mut buf)
            .map_err(|e| {
                let cause = if crate::http::io_timed_out(&e) { "timeout" } else { "transport" };
                failed(cause, e.to_string())
            })?;
        if buf.len() > max {
            return Err(failed("reply_too_large", format!("the reply is longer than {max} bytes")));
        }
        let text = String::from_utf8(buf).map_err(|e| failed("unusable_reply", format!("not UTF-8: {e}")))?;
        let (mut dets, cuts) = parse_detections(&text, obs.rgb.width, obs.rgb.height, self.config.min_score, &limits)
            .map_err(|e| failed("unusable_reply", e))?;
        if cuts.detections > 0 {
            self.notes.push("detections_cut");
        }
        if cuts.masks > 0 {
            self.notes.push("masks_cut");
        }
        if cuts.polygons > 0 {
            self.notes.push("polygon_cut");
        }
        if cuts.invalid > 0 {
            self.notes.push("detection_rejected");
        }
        if !categories.is_empty() {
            dets.retain(|d| categories.contains(&d.category));
        }
        Ok(dets)
    }
}

impl Detector for HttpDetector {
    fn detect(&mut self, obs: &Observation, categories: &[Category]) -> Result<Vec<Detection>, DetectorError> {
        if self.breaker.is_open() {
            return Err(failed(
                "circuit_open",
                "the detection server failed too often in a row; not asked for a while",
            ));
        }
        let outcome = self.ask(obs, categories);
        let server_failed =
            outcome.as_ref().err().is_some_and(|e| matches!(e.cause(), "timeout" | "http_error" | "transport"));
        self.breaker.record(server_failed);
        outcome
    }

    fn take_notes(&mut self) -> Vec<&'static str> {
        std::mem::take(&mut self.notes)
    }
}

#[derive(Deserialize)]
struct ReplyBody {
    detections: Vec<RawDetection>,
}

#[derive(Deserialize)]
struct RawDetection {
    category: String,
    score: f64,
    #[serde(rename = "box")]
    bbox: [f64; 4],
    #[serde(default)]
    mask: Option<RawMask>,
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum RawMask {
    Rle { size: [u32; 2], counts: Vec<u64> },
    Polygon(Vec<[f64; 2]>),
}

/// The detections of a reply body for a `width` × `height` frame: boxes clipped to the
/// frame, masks decoded to row-major pixel indices, categories outside the vocabulary and
/// scores under `min_score` dropped; a detection the protocol forbids (a score outside
/// [0, 1], an RLE mask that is not the frame's) refused and counted; at most
/// `limits.max_detections` kept (the best-scored, in the reply's order), masks decoded only
/// within `limits.max_mask_pixels` and polygons rasterised only within
/// `limits.max_polygon_vertices` (the rest stand as their boxes). An error names what is
/// wrong with a reply that is not a detections reply at all.
pub fn parse_detections(
    body: &str,
    width: u32,
    height: u32,
    min_score: f32,
    limits: &ReplyLimits,
) -> Result<(Vec<Detection>, Cuts), String> {
    let reply: ReplyBody = serde_json::from_str(body).map_err(|e| format!("not a detections reply: {e}"))?;
    /// A detection that passed the checks: its index in the reply, category, score, box, mask.
    type Candidate = (usize, Category, f64, [u32; 4], Option<RawMask>);
    let mut kept: Vec<Candidate> = Vec::new();
    let mut cuts = Cuts::default();
    for (i, d) in reply.detections.into_iter().enumerate() {
        let Ok(category) = d.category.parse::<Category>() else { continue };
        if !d.score.is_finite() || !d.bbox.iter().all(|v| v.is_finite()) {
            return Err(format!("detections[{i}]: non-finite score or box"));
        }
        if !(0.0..=1.0).contains(&d.score) {
            cuts.invalid += 1;
            continue;
        }
        if (d.score as f32) < min_score {
            continue;
        }
        let clip = |v: f64, max: u32| v.clamp(0.0, f64::from(max));
        let [x0, y0, x1, y1] = d.bbox;
        let bbox = [
            clip(x0.min(x1), width).floor() as u32,
            clip(y0.min(y1), height).floor() as u32,
            clip(x0.max(x1), width).ceil() as u32,
            clip(y0.max(y1), height).ceil() as u32,
        ];
        if bbox[0] >= bbox[2] || bbox[1] >= bbox[3] {
            continue;
        }
        kept.push((i, category, d.score, bbox, d.mask));
    }
    if kept.len() > limits.max_detections {
        // The best-scored, ties to the earlier; then back in the reply's order.
        kept.sort_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
        cuts.detections = kept.len() - limits.max_detections;
        kept.truncate(limits.max_detections);
        kept.sort_by_key(|k| k.0);
    }
    let mut budget = limits.max_mask_pixels;
    let mut vertices = limits.max_polygon_vertices;
    let mut out = Vec::new();
    for (_, category, score, bbox, mask) in kept {
        let mask = match mask {
            None => None,
            Some(RawMask::Rle { size, counts }) if rle_problem(size, &counts, width, height).is_some() => {
                cuts.invalid += 1;
                continue;
            }
            Some(RawMask::Polygon(points)) if points.len() > vertices => {
                cuts.polygons += 1;
                None
            }
            Some(m) => {
                // What decoding it costs at most: its foreground, or its box for a polygon.
                let cost = match &m {
                    RawMask::Rle { counts, .. } => {
                        counts.iter().skip(1).step_by(2).fold(0u64, |a, c| a.saturating_add(*c))
                    }
                    RawMask::Polygon(_) => u64::from(bbox[2] - bbox[0]) * u64::from(bbox[3] - bbox[1]),
                };
                if cost > budget as u64 {
                    cuts.masks += 1;
                    None
                } else {
                    let px = match m {
                        RawMask::Rle { size, counts } => decode_rle(size, &counts, width, height)?,
                        RawMask::Polygon(points) => {
                            vertices -= points.len();
                            rasterize_polygon(&points, width, height)
                        }
                    };
                    budget -= px.len().min(budget);
                    if px.is_empty() {
                        continue;
                    }
                    Some(px)
                }
            }
        };
        out.push(Detection { category, score: score as f32, bbox, mask });
    }
    Ok((out, cuts))
}

/// Row-major indices of the foreground of a COCO uncompressed RLE mask (`size = [h, w]`,
/// runs over the column-major pixel order, alternating background and foreground, starting
/// with background), which must cover exactly the `width` × `height` frame.
pub fn decode_rle(size: [u32; 2], counts: &[u64], width: u32, height: u32) -> Result<Vec<u32>, String> {
    if let Some(e) = rle_problem(size, counts, width, height) {
        return Err(e);
    }
    let h = size[0];
    let mut out = Vec::new();
    let mut k = 0u64;
    for (i, &run) in counts.iter().enumerate() {
        if i % 2 == 1 {
            for j in k..k + run {
                // Column-major index j → column j / h, row j % h.
                let (col, row) = ((j / u64::from(h)) as u32, (j % u64::from(h)) as u32);
                out.push(row * width + col);
            }
        }
        k += run;
    }
    out.sort_unstable();
    Ok(out)
}

/// What makes an RLE mask unusable for a `width` × `height` frame, if anything: another
/// size, or runs that do not cover the frame exactly.
fn rle_problem(size: [u32; 2], counts: &[u64], width: u32, height: u32) -> Option<String> {
    let [h, w] = size;
    if (h, w) != (height, width) {
        return Some(format!("size [{h}, {w}] is not the frame's [{height}, {width}]"));
    }
    let total = u64::from(h) * u64::from(w);
    match counts.iter().try_fold(0u64, |a, &c| a.checked_add(c)) {
        None => Some("runs overflow".into()),
        Some(sum) if sum != total => Some(format!("runs cover {sum} pixels, the frame has {total}")),
        Some(_) => None,
    }
}

/// Row-major indices of the pixels whose centres lie inside `polygon` (even-odd rule).
pub fn rasterize_polygon(polygon: &[[f64; 2]], width: u32, height: u32) -> Vec<u32> {
    let mut out = Vec::new();
    if polygon.len() < 3 || polygon.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return out;
    }
    let (lo, hi) = polygon.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])));
    let v0 = lo.floor().max(0.0) as u32;
    let v1 = (hi.ceil().max(0.0) as u32).min(height);
    for v in v0..v1 {
        let y = f64::from(v) + 0.5;
        let mut xs: Vec<f64> = Vec::new();
        for (i, a) in polygon.iter().enumerate() {
            let b = polygon[(i + 1) % polygon.len()];
            if (a[1] <= y) != (b[1] <= y) {
                xs.push(a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            // Pixel u is inside when pair[0] <= u + 0.5 < pair[1].
            let u0 = (pair[0] - 0.5).ceil().max(0.0) as u32;
            let u1 = ((pair[1] - 0.5).ceil().max(0.0) as u32).min(width);
            out.extend((u0..u1).map(|u| v * width + u));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reply_over_its_limits_is_cut_to_the_best_and_counted() {
        // 150 chairs scoring 0.5 + i/1000, every one with a full-frame RLE mask.
        let dets: Vec<String> = (0..150)
            .map(|i| {
                format!(
                    "{{\"category\": \"chair\", \"score\": {}, \"box\": [0, 0, 640, 480], \"mask\": {{\"rle\": {{\"size\": [480, 640], \"counts\": [0, 307200]}}}}}}",
                    0.5 + f64::from(i) / 1000.0
                )
            })
            .collect();
        let body = format!("{{\"detections\": [{}]}}", dets.join(","));
        let (d, cuts) = parse_detections(&body, 640, 480, 0.5, &ReplyLimits::default()).unwrap();
        // The 100 best-scored (50 … 149), in the reply's order; four frames' worth of masks
        // decoded, the other 96 stand as their boxes.
        assert_eq!(d.len(), 100);
        assert!((d[0].score - 0.55).abs() < 1e-6 && (d[99].score - 0.649).abs() < 1e-6);
        assert_eq!(cuts, Cuts { detections: 50, masks: 96, ..Cuts::default() });
        assert_eq!(d.iter().filter(|x| x.mask.is_some()).count(), 4);
        assert!(d.iter().all(|x| x.bbox == [0, 0, 640, 480]));
    }

    #[test]
    fn polygons_beyond_the_vertex_budget_stand_as_their_boxes() {
        // One 600,000-vertex polygon (what cost 0.9 s a frame) and one square.
        let ring: Vec<String> = (0..600_000)
            .map(|k| {
                let a = f64::from(k) / 600_000.0 * std::f64::consts::TAU;
                format!("[{:.3}, {:.3}]", 100.0 + 50.0 * a.cos(), 100.0 + 50.0 * a.sin())
            })
            .collect();
        let body = format!(
            r#"{{"detections": [
                {{"category": "chair", "score": 0.9, "box": [50, 50, 150, 150], "mask": {{"polygon": [{}]}}}},
                {{"category": "bed", "score": 0.9, "box": [1, 1, 3, 3], "mask": {{"polygon": [[1, 1], [3, 1], [3, 3], [1, 3]]}}}}
            ]}}"#,
            ring.join(",")
        );
        let limits = ReplyLimits { max_reply_bytes: 64 << 20, ..ReplyLimits::default() };
        let (d, cuts) = parse_detections(&body, 640, 480, 0.5, &limits).unwrap();
        assert_eq!(cuts, Cuts { polygons: 1, ..Cuts::default() });
        assert_eq!((d[0].bbox, d[0].mask.is_none()), ([50, 50, 150, 150], true));
        // The square's four vertices fit: pixel centres (1.5, 1.5) … (2.5, 2.5).
        assert_eq!(d[1].mask.as_deref(), Some(&[641, 642, 1281, 1282][..]));
        // A budget of three vertices cuts the square too.
        let tight = ReplyLimits { max_polygon_vertices: 3, ..limits };
        assert_eq!(parse_detections(&body, 640, 480, 0.5, &tight).unwrap().1.polygons, 2);
    }

    #[test]
    fn rle_masks_decode_column_major() {
        // A 3 × 4 frame (h = 3, w = 4): skip 4 (column 0 and row 0 of column 1), take 2
        // (rows 1–2 of column 1), skip 3 (column 2), take 1 (row 0 of column 3), skip 2.
        let px = decode_rle([3, 4], &[4, 2, 3, 1, 2], 4, 3).unwrap();
        // (row 1, col 1) = 5, (row 2, col 1) = 9, (row 0, col 3) = 3.
        assert_eq!(px, vec![3, 5, 9]);
        assert!(decode_rle([3, 4], &[4, 2], 4, 3).unwrap_err().contains("cover 6"));
        assert!(decode_rle([4, 3], &[12], 4, 3).unwrap_err().contains("not the frame"));
    }

    #[test]
    fn polygons_cover_the_pixels_whose_centres_they_contain() {
        // The square from (1, 1) to (3, 3) covers pixel centres (1.5, 1.5) … (2.5, 2.5).
        let px = rasterize_polygon(&[[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]], 5, 5);
        assert_eq!(px, vec![6, 7, 11, 12]);
        // A right triangle with legs of 4 px (x + y < 4): rows y = 0.5, 1.5, 2.5, 3.5 hold
        // centres with x < 3.5, 2.5, 1.5, 0.5: 3 + 2 + 1 + 0 = 6 pixels.
        let tri = rasterize_polygon(&[[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]], 8, 8);
        assert_eq!(tri.len(), 6, "{tri:?}");
        assert!(rasterize_polygon(&[[0.0, 0.0], [1.0, 1.0]], 4, 4).is_empty());
    }

    #[test]
    fn replies_are_read_and_bad_ones_named() {
        let body = r#"{"detections": [
            {"category": "chair", "score": 0.9, "box": [10.2, 20.7, 30.5, 40.0]},
            {"category": "spaceship", "score": 0.99, "box": [0, 0, 5, 5]},
            {"category": "bed", "score": 0.3, "box": [0, 0, 5, 5]},
            {"category": "plant", "score": 0.8, "box": [-5, -5, 700, 500]}
        ]}"#;
        let (d, cuts) = parse_detections(body, 640, 480, 0.5, &ReplyLimits::default()).unwrap();
        assert_eq!(cuts, Cuts::default());
        assert_eq!(d.len(), 2);
        assert_eq!((d[0].category, d[0].bbox), (Category::Chair, [10, 20, 31, 40]));
        assert_eq!(d[1].bbox, [0, 0, 640, 480]);
        assert!(parse_detections("{\"boxes\": []}", 640, 480, 0.5, &ReplyLimits::default())
            .unwrap_err()
            .contains("not a detections reply"));
        // What the protocol forbids is refused detection by detection and counted: an RLE
        // whose runs do not cover the frame, one of another frame's size, a score above 1.
        let bad = r#"{"detections": [
            {"category": "chair", "score": 1, "box": [0,0,2,2], "mask": {"rle": {"size": [480, 640], "counts": [5]}}},
            {"category": "chair", "score": 0.9, "box": [0,0,2,2], "mask": {"rle": {"size": [240, 320], "counts": [76800]}}},
            {"category": "bed", "score": 1.5, "box": [0,0,2,2]},
            {"category": "sofa", "score": 0.9, "box": [0,0,2,2], "mask": {"rle": {"size": [480, 640], "counts": [307200]}}}
        ]}"#;
        let (d, cuts) = parse_detections(bad, 640, 480, 0.5, &ReplyLimits::default()).unwrap();
        assert_eq!(cuts, Cuts { invalid: 3, ..Cuts::default() });
        // The valid one stays; its mask is empty (all background), so it stands as nothing.
        assert!(d.is_empty(), "{d:?}");
    }
}
