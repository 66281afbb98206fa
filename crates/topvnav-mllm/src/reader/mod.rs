//! `--reasoner reader`: a built-in reasoner that must read the picture.
//!
//! It is **a stand-in for a model's reading, not a model**. It sits where a server would,
//! behind the OpenAI-compatible client ([`crate::openai::OpenAiReasoner::with_responder`]),
//! so it receives exactly what a model receives — the chat request with the prompt text and
//! the PNG — and nothing else: no layout record, no step context. From the pixels it reads
//! the object labels (matching the bundled font's rendering of each category name), the
//! marker discs and their numbers, the grid's coordinate labels (which turn pixels into map
//! metres), the frontier and path pixels and the robot's dot ([`picture`]); from the prompt,
//! the question, the goal and the marker numbers ([`prompt`]). It answers with the built-in
//! commonsense table ([`answer`]), in metres when the grid is drawn and in pixels when not.
//!
//! What it cannot read stays unknown: a label half covered by another, a marker under the
//! robot's dot, every object when text boxes are off, every coordinate when the grid is off.
//! So the paper's AVPG ablations (grid, text boxes, history, obstacles) and DMS change what
//! it knows, as they would for a model. Each reply carries what was read (`"read"`), and
//! [`ReaderReasoner`] scores that against the layout record afterwards, outside the reader:
//! the [`Legibility`] of the images, reported per run.

pub mod answer;
pub mod picture;
pub mod prompt;

use crate::openai::{OpenAiConfig, OpenAiReasoner, Reasoning};
use crate::parse::find_key;
use crate::prompts::{Prompts, Question};
use answer::{Judgement, GUESSED_SPAN_M};
use base64::Engine;
use picture::{LabelReader, Picture};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use topvnav_core::prompting::avpg::Layout;
use topvnav_core::reasoning::reasoner::{
    Legibility, MarkerScores, Query, Reasoner, ReasonerError, ReasonerStats, RegionAnswer, Reply, TargetAnswer,
};
use topvnav_core::RgbImage;

/// The picture reader: answers a chat-completions request body from its prompt and image.
pub struct Reader {
    objects: LabelReader,
    grid: LabelReader,
    /// The commonsense it judges what it read with: the configured `[reasoner.prior]`
    /// (its object–room table, or none under `uniform`; its weights and radii).
    prior: crate::prior::PriorConfig,
}

impl Default for Reader {
    fn default() -> Self {
        Self::with_prior(crate::prior::PriorConfig::default())
    }
}

/// The prompt text and the decoded image of a chat request, if it has them.
fn request_parts(body: &str) -> Result<(String, Option<RgbImage>), String> {
    let v: Value = serde_json::from_str(body).map_err(|e| format!("the request is not JSON: {e}"))?;
    let user = v
        .pointer("/messages")
        .and_then(Value::as_array)
        .and_then(|m| m.iter().rev().find(|m| m["role"] == "user"))
        .ok_or("the request has no user message")?;
    let content = &user["content"];
    if let Some(text) = content.as_str() {
        return Ok((text.to_string(), None));
    }
    let parts = content.as_array().ok_or("the user message has no content")?;
    let text = parts.iter().find_map(|p| p["text"].as_str()).unwrap_or_default().to_string();
    let image = parts
        .iter()
        .find_map(|p| p.pointer("/image_url/url").and_then(Value::as_str))
        .map(|uri| {
            let data = uri.split_once("base64,").map_or(uri, |(_, d)| d);
            let bytes = base64::engine::general_purpose::STANDARD.decode(data).map_err(|e| format!("image: {e}"))?;
            let img = image::load_from_memory(&bytes).map_err(|e| format!("image: {e}"))?.to_rgb8();
            Ok::<_, String>(RgbImage { width: img.width(), height: img.height(), data: img.into_raw() })
        })
        .transpose()?;
    Ok((text, image))
}

impl Reader {
    /// A reader judging with the settings `prior` (`[reasoner.prior]`).
    pub fn with_prior(prior: crate::prior::PriorConfig) -> Self {
        Self { objects: LabelReader::objects(), grid: LabelReader::grid(), prior }
    }

    /// Reads `img` for a prompt that lists marker numbers `ids` (None: it lists none).
    pub fn read_picture(&self, img: &RgbImage, ids: Option<&[u32]>) -> Picture {
        picture::read(img, &self.objects, &self.grid, ids)
    }

    /// The reply text to `prompt` about `img`: a sentence of what was read, the `"read"`
    /// object, and the answer's JSON; a reply without an answer when the prompt asks
    /// nothing it knows or there is no picture.
    pub fn reply(&self, prompt: &str, img: Option<&RgbImage>) -> String {
        let Some(asked) = prompt::read(prompt) else {
            return "I do not understand the question.".into();
        };
        let pic = match img {
            Some(img) => self.read_picture(img, asked.markers.as_deref()),
            None => match prompt::text_map(prompt) {
                Some(map) => picture_of_text(&map),
                None => return "I see no picture and no map, so I cannot tell.".into(),
            },
        };
        let (w, h) = (f64::from(pic.width), f64::from(pic.height));
        // Pixels → map metres: from the grid's labels, else from the range the prompt
        // states; without either, places stay pixels.
        let metres = |p: (f64, f64)| -> Option<(f64, f64)> {
            if asked.pixels {
                return None;
            }
            if let Some(a) = pic.axes {
                return Some(a.to_metres(p));
            }
            let (x0, x1, y0, y1) = asked.range?;
            Some((x0 + p.0 / w * (x1 - x0), y1 - p.1 / h * (y1 - y0)))
        };
        let (scale, units) = match (pic.axes, asked.range) {
            (Some(a), _) if img.is_none() => (a.scale, "text"),
            (Some(a), _) => (a.scale, "grid"),
            (None, Some((x0, x1, _, _))) if x1 > x0 => (w / (x1 - x0), "prompt"),
            _ => (w / GUESSED_SPAN_M, "guessed"),
        };
        let judge = Judgement {
            picture: &pic,
            goal: asked.goal,
            scale,
            prior: crate::prior::PriorReasoner { config: self.prior },
        };
        let place = |p: (f64, f64)| match metres(p) {
            Some((x, y)) => json!([round1(x), round1(y)]),
            None => json!([p.0.round(), p.1.round()]),
        };
        let listed = |alphas: &[f64]| {
            let mut s = serde_json::Map::new();
            for (m, a) in pic.markers.iter().zip(alphas) {
                if let Some(id) = m.id {
                    s.insert(id.to_string(), json!(round3(*a)));
                }
            }
            Value::Object(s)
        };
        let answer = match asked.question {
            Question::SelectRegion => json!({ "center": place(judge.region()) }),
            Question::PredictTarget => json!({ "target": place(judge.target(&judge.scores())) }),
            Question::ScoreMarkers => json!({ "scores": listed(&judge.scores()) }),
            Question::TargetAndScores => {
                let alphas = judge.scores();
                json!({ "target": place(judge.target(&alphas)), "scores": listed(&alphas) })
            }
        };
        let read = json!({ "read": {
            "labels": pic.labels.iter().map(|l| json!([l.category.name(), l.rect[0], l.rect[1], l.rect[2], l.rect[3]])).collect::<Vec<_>>(),
            "markers": pic.markers.iter().map(|m| json!([m.id, m.pixel.0, m.pixel.1])).collect::<Vec<_>>(),
            "units": units,
        }});
        let names: Vec<&str> = pic.labels.iter().map(|l| l.category.name()).collect();
        format!(
            "I read {} labels ({}) and {} markers ({} numbers legible).\n{read}\n{answer}",
            names.len(),
            if names.is_empty() { "none".into() } else { names.join(", ") },
            pic.markers.len(),
            pic.markers.iter().filter(|m| m.id.is_some()).count(),
        )
    }

    /// Answers a chat-completions request body as a server would.
    pub fn respond(&self, body: &str) -> Result<String, ReasonerError> {
        let (prompt, img) = request_parts(body).map_err(ReasonerError::Unusable)?;
        let content = self.reply(&prompt, img.as_ref());
        Ok(json!({ "choices": [{ "message": { "role": "assistant", "content": content } }] }).to_string())
    }
}

/// Scale of the pseudo-picture of a text map, pixels per metre, and its side in metres.
const TEXT_SCALE: f64 = 20.0;
const TEXT_SIDE_M: f64 = 50.0;

/// A text map as if it were a picture read: every listed thing at its place on a
/// 1000 × 1000 image at 20 px/m (map metres 0–50, y up), the grid known exactly.
fn picture_of_text(map: &prompt::TextMap) -> Picture {
    let px = |(x, y): (f64, f64)| (x * TEXT_SCALE, (TEXT_SIDE_M - y) * TEXT_SCALE);
    let side = (TEXT_SIDE_M * TEXT_SCALE) as u32;
    Picture {
        width: side,
        height: side,
        labels: map
            .objects
            .iter()
            .map(|(c, p)| {
                let (x, y) = px(*p);
                picture::ReadLabel { category: *c, rect: [x, y, x, y] }
            })
            .collect(),
        blobs: Vec::new(),
        markers: map
            .markers
            .iter()
            .map(|(id, p)| picture::ReadMarker { id: Some(*id), pixel: px(*p), anchor: px(*p) })
            .collect(),
        frontier: map.frontiers.iter().map(|p| px(*p)).collect(),
        path: Vec::new(),
        walls: picture::Walls::default(),
        agent: map.agent.map(px),
        axes: Some(picture::Axes { x0: 0.0, y0: TEXT_SIDE_M, scale: TEXT_SCALE }),
    }
}

fn round1(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

fn round3(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// What a reply says it read, scored against the layout record of the image it was about.
pub fn legibility(raw: &str, layout: &Layout) -> Legibility {
    let mut l = Legibility { images: 1, ..Legibility::default() };
    let read = find_key(raw, &["read"]).unwrap_or(Value::Null);
    let labels: Vec<(String, [f64; 4])> = read["labels"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| {
                    let v = v.as_array()?;
                    let n = |i: usize| v.get(i).and_then(Value::as_f64);
                    Some((v.first()?.as_str()?.to_string(), [n(1)?, n(2)?, n(3)?, n(4)?]))
                })
                .collect()
        })
        .unwrap_or_default();
    let present: Vec<_> = layout.text_boxes.iter().filter(|b| layout.in_image(b.center())).collect();
    l.labels_present = present.len() as u32;
    let same = |a: &[f64; 4], b: &[f64; 4]| (a[0] - b[0]).abs() <= 1.0 && (a[1] - b[1]).abs() <= 1.0;
    l.labels_read =
        present.iter().filter(|b| labels.iter().any(|(n, r)| n == b.category.name() && same(r, &b.rect))).count()
            as u32;
    l.labels_misread = labels
        .iter()
        .filter(|(n, r)| !layout.text_boxes.iter().any(|b| n == b.category.name() && same(r, &b.rect)))
        .count() as u32;
    let markers: Vec<(u32, f64, f64)> = read["markers"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| {
                    let v = v.as_array()?;
                    Some((v.first()?.as_u64()? as u32, v.get(1)?.as_f64()?, v.get(2)?.as_f64()?))
                })
                .collect()
        })
        .unwrap_or_default();
    let visible: Vec<_> = layout.visible_markers().collect();
    l.markers_present = visible.len() as u32;
    l.markers_read = visible
        .iter()
        .filter(|m| markers.iter().any(|(id, x, y)| *id == m.id && (x - m.pixel.0).hypot(y - m.pixel.1) <= 3.0))
        .count() as u32;
    l
}

/// The reader behind the OpenAI-compatible client, with the legibility of the images its
/// PTD questions were asked on tallied from its replies.
pub struct ReaderReasoner {
    client: OpenAiReasoner,
    legibility: Legibility,
    failures: BTreeMap<String, u32>,
    text_only: bool,
}

impl Default for ReaderReasoner {
    fn default() -> Self {
        Self::new(Prompts::default(), Reasoning::Image, crate::prior::PriorConfig::default())
    }
}

impl ReaderReasoner {
    /// The reader asked with `prompts`, shown the map image or (`Reasoning::Text`, the
    /// text-only baseline) its description in words, judging with the settings `prior`
    /// (`[reasoner.prior]`, as the built-in reasoner does).
    pub fn new(prompts: Prompts, reasoning: Reasoning, prior: crate::prior::PriorConfig) -> Self {
        let reader = Reader::with_prior(prior);
        let mut config = OpenAiConfig::new("local://reader", "reader");
        config.reasoning = reasoning;
        // A responder in this process enforces no schema: the reader reads free-text prompts.
        config.structured = crate::openai::Structured::Off;
        let client = OpenAiReasoner::with_responder(config, prompts, Box::new(move |body| reader.respond(body)));
        let text_only = reasoning == Reasoning::Text;
        Self { client, legibility: Legibility::default(), failures: BTreeMap::new(), text_only }
    }

    /// The legibility tallied so far.
    pub fn legibility(&self) -> Legibility {
        self.legibility
    }

    fn tally<T>(&mut self, r: &Result<Reply<T>, ReasonerError>, q: &Query) {
        match r {
            Ok(reply) => {
                self.read(reply.raw.as_deref(), q);
            }
            Err(e) => self.failed(e),
        }
    }

    /// Adds what a reply says it read of the query's image (a text-only question has none).
    fn read(&mut self, raw: Option<&str>, q: &Query) {
        if let (Some(raw), false) = (raw, self.text_only) {
            self.legibility.add(&legibility(raw, q.layout));
        }
    }

    /// Counts a question the reader gave no usable answer to (TopV-Nav goes on without it).
    fn failed(&mut self, e: &ReasonerError) {
        *self.failures.entry(format!("reader_{}", e.cause())).or_default() += 1;
    }
}

impl Reasoner for ReaderReasoner {
    fn name(&self) -> String {
        self.client.name().replace("openai", "builtin")
    }

    fn stats(&self) -> ReasonerStats {
        ReasonerStats {
            calls: 0,
            fallbacks: self.failures.clone(),
            legibility: (!self.text_only).then_some(self.legibility),
            ..ReasonerStats::default()
        }
    }

    fn last_prompt(&self) -> Option<String> {
        self.client.last_prompt()
    }

    fn select_region(&mut self, q: &Query) -> Result<Reply<RegionAnswer>, ReasonerError> {
        let r = self.client.select_region(q);
        if let Err(e) = &r {
            self.failed(e);
        }
        r
    }

    fn predict_target(&mut self, q: &Query) -> Result<Reply<TargetAnswer>, ReasonerError> {
        let r = self.client.predict_target(q);
        self.tally(&r, q);
        r
    }

    fn score_markers(&mut self, q: &Query) -> Result<Reply<MarkerScores>, ReasonerError> {
        let r = self.client.score_markers(q);
        self.tally(&r, q);
        r
    }

    fn target_and_scores(&mut self, q: &Query) -> Result<(Reply<TargetAnswer>, Reply<MarkerScores>), ReasonerError> {
        let r = self.client.target_and_scores(q);
        match &r {
            Ok((t, _)) => {
                self.read(t.raw.as_deref(), q);
            }
            Err(e) => self.failed(e),
        }
        r
    }
}
