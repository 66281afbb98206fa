//! The OpenAI-compatible chat-completions client (`--reasoner openai`): sends the AVPG map
//! as a base64 PNG data URI with the paper's prompts, and parses the replies. Works
//! unchanged against vLLM (e.g. serving Qwen2.5-VL-7B-Instruct), Ollama, llama.cpp's
//! server and OpenAI's GPT-4o.

use crate::breaker::CircuitBreaker;
use crate::cache::{CacheMode, ReplyCache};
use crate::parse::{parse_point, parse_scores, Bounds};
use crate::prompts::{Prompts, Question};
use base64::Engine;
use serde_json::json;
use std::path::PathBuf;
use std::time::Duration;
use topvnav_core::reasoning::reasoner::{
    MarkerScores, Query, Reasoner, ReasonerError, ReasonerStats, RegionAnswer, Reply, TargetAnswer,
};
use topvnav_core::{RgbImage, WorldPoint};

/// Whether the model sees the map image or a text description of it; `image`, `text` in
/// files and on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reasoning {
    /// The AVPG image (TopV-Nav).
    #[default]
    Image,
    /// Objects, markers and frontiers listed in words: the paper's "LLM-based baseline".
    Text,
}

impl std::str::FromStr for Reasoning {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "image" => Ok(Self::Image),
            "text" => Ok(Self::Text),
            other => Err(format!("reasoning is \"image\" or \"text\", not {other:?}")),
        }
    }
}

/// How to reach and ask an OpenAI-compatible server: `[reasoner.openai]` of a topvnav
/// configuration, deserialised as it is (docs/config.md). What is not read from a file (the
/// key itself, the image-or-text choice, the cache) is set by whoever builds the client.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OpenAiConfig {
    /// API root, e.g. `http://localhost:8000/v1` (`--base-url`).
    pub base_url: Option<String>,
    /// Model name as the server knows it (`--model`).
    pub model: Option<String>,
    /// Environment variable holding the API key, if the server needs one.
    pub api_key_env: String,
    /// Per-request timeout, seconds.
    pub timeout_s: f64,
    /// Retries after a 429, a 5xx or a transport failure.
    pub retries: u32,
    /// The longest wait between two attempts (the backoff doubles from 1 s; a server's
    /// `Retry-After` is honoured up to this), seconds.
    pub max_backoff_s: f64,
    /// After this many questions in a row failed on the server's side (timeouts, HTTP errors,
    /// transport errors, after retries), the server is not asked for `breaker_cooldown_s`;
    /// those questions fail at once as `circuit_open` (0: never).
    pub breaker_failures: u32,
    /// How long an open circuit stays open, seconds.
    pub breaker_cooldown_s: f64,
    /// Replies longer than this are not read to the end and count as unusable, bytes.
    pub max_reply_bytes: usize,
    /// Images larger than this on their longer side are downscaled before sending, pixels.
    pub max_image_side: u32,
    /// Sampling temperature.
    pub temperature: f64,
    /// Reply length cap, tokens.
    pub max_tokens: u32,
    /// The first wait before a retry, seconds (doubled after each).
    #[serde(skip)]
    pub backoff_s: f64,
    /// The key (read from `api_key_env` by the caller), if any.
    #[serde(skip)]
    pub api_key: Option<String>,
    /// Image or text (`[reasoner] reasoning`).
    #[serde(skip)]
    pub reasoning: Reasoning,
    /// Reply cache folder and mode.
    #[serde(skip)]
    pub cache: Option<(PathBuf, CacheMode)>,
}

impl Default for OpenAiConfig {
    /// 60 s timeout, 3 retries from 1 s (waits at most 30 s), the circuit opened for 60 s
    /// after 5 failed questions in a row, replies up to 4 MiB, images capped at 1024 px,
    /// temperature 0, 1024 tokens, the key in `OPENAI_API_KEY`.
    fn default() -> Self {
        Self {
            base_url: None,
            model: None,
            api_key_env: "OPENAI_API_KEY".into(),
            timeout_s: 60.0,
            retries: 3,
            max_backoff_s: 30.0,
            breaker_failures: 5,
            breaker_cooldown_s: 60.0,
            max_reply_bytes: 4 * 1024 * 1024,
            max_image_side: 1024,
            temperature: 0.0,
            max_tokens: 1024,
            backoff_s: 1.0,
            api_key: None,
            reasoning: Reasoning::Image,
            cache: None,
        }
    }
}

impl OpenAiConfig {
    /// The defaults for `model` at `base_url`.
    pub fn new(base_url: &str, model: &str) -> Self {
        Self { base_url: Some(base_url.to_string()), model: Some(model.to_string()), ..Self::default() }
    }

    /// The API root without a trailing `/` (empty when unset).
    fn root(&self) -> &str {
        self.base_url.as_deref().unwrap_or_default().trim_end_matches('/')
    }

    /// The model's name (empty when unset).
    fn model_name(&self) -> &str {
        self.model.as_deref().unwrap_or_default()
    }
}

/// A duration of `s` seconds; never panics (the configuration's ranges keep `s` within an
/// hour; anything else, NaN included, is an hour).
pub fn secs(s: f64) -> Duration {
    Duration::try_from_secs_f64(s).unwrap_or(Duration::from_secs(3600)).min(Duration::from_secs(3600))
}

/// Something in this process that answers a chat-completions request body with a response
/// body, in place of a server: the picture reader ([`crate::reader`]).
pub type Responder = Box<dyn FnMut(&str) -> Result<String, ReasonerError> + Send>;

/// Where requests go.
enum Transport {
    /// An HTTP server.
    Http(ureq::Agent),
    /// A responder in this process (no retries: it does not fail transiently).
    Local(Responder),
}

/// The client.
pub struct OpenAiReasoner {
    config: OpenAiConfig,
    prompts: Prompts,
    transport: Transport,
    cache: Option<ReplyCache>,
    breaker: CircuitBreaker,
    last_prompt: Option<String>,
    /// Requests sent (cache hits excluded).
    pub requests: u32,
    /// Time spent waiting on the server.
    waited: std::time::Duration,
}

/// A question sent: the prompt, the reply's text, and the cache key to store it under once
/// it proved usable.
struct Asked {
    prompt: String,
    content: String,
    key: String,
    cached: bool,
}

impl OpenAiReasoner {
    /// A client with these settings and prompts.
    pub fn new(config: OpenAiConfig, prompts: Prompts) -> Self {
        let agent = crate::http::client(secs(config.timeout_s));
        Self::with_transport(config, prompts, Transport::Http(agent))
    }

    /// A client whose requests `responder` answers, with the same prompts, image encoding
    /// and reply parsing as a server's (`config.base_url` is not contacted).
    pub fn with_responder(config: OpenAiConfig, prompts: Prompts, responder: Responder) -> Self {
        Self::with_transport(config, prompts, Transport::Local(responder))
    }

    fn with_transport(config: OpenAiConfig, prompts: Prompts, transport: Transport) -> Self {
        let cache = config.cache.clone().map(|(dir, mode)| ReplyCache::new(dir, mode));
        let breaker = CircuitBreaker::new(config.root(), config.breaker_failures, secs(config.breaker_cooldown_s));
        Self { config, prompts, transport, cache, breaker, last_prompt: None, requests: 0, waited: Default::default() }
    }

    /// The PNG actually sent: the map, downscaled if its longer side exceeds the cap.
    pub fn encode_image(&self, img: &RgbImage) -> Vec<u8> {
        png_bytes(img, self.config.max_image_side)
    }

    /// The cache key of a request: everything that decides the reply.
    fn cache_key(&self, prompt: &str, png: &[u8]) -> String {
        let c = &self.config;
        let sampling = format!("{} {}", c.temperature, c.max_tokens);
        ReplyCache::key(&[
            c.root().as_bytes(),
            c.model_name().as_bytes(),
            self.prompts.system.as_bytes(),
            sampling.as_bytes(),
            prompt.as_bytes(),
            png,
        ])
    }

    /// Asks one question: the cached reply, or the server's (with retries, the circuit
    /// breaker, and the configured key redacted from the text).
    fn ask(&mut self, question: Question, q: &Query) -> Result<Asked, ReasonerError> {
        let text_only = self.config.reasoning == Reasoning::Text;
        let prompt = self.prompts.render(question, q, text_only);
        self.last_prompt = Some(prompt.clone());
        let png = if text_only { Vec::new() } else { self.encode_image(q.image) };
        let key = self.cache_key(&prompt, &png);
        if let Some(hit) = self.cache.as_ref().and_then(|c| c.get(&key)) {
            return Ok(Asked { prompt, content: hit, key, cached: true });
        }
        if self.breaker.is_open() {
            return Err(ReasonerError::CircuitOpen(self.breaker.failures));
        }
        let user = if text_only {
            json!(prompt)
        } else {
            let uri = format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(&png));
            json!([{ "type": "text", "text": prompt }, { "type": "image_url", "image_url": { "url": uri } }])
        };
        let body = json!({
            "model": self.config.model_name(),
            "messages": [
                { "role": "system", "content": self.prompts.system.trim() },
                { "role": "user", "content": user },
            ],
            "temperature": self.config.temperature,
            "max_tokens": self.config.max_tokens,
        })
        .to_string();
        let secret = self.config.api_key.clone();
        let key_text = secret.as_deref();
        let outcome = self.send(&body).map_err(|e| redacted(e, key_text));
        self.breaker.record(outcome.as_ref().err().is_some_and(ReasonerError::is_server_failure));
        let content = content_of(&outcome?).map_err(|e| redacted(e, key_text))?;
        Ok(Asked { prompt, content: crate::http::redact(&content, key_text), key, cached: false })
    }

    /// Stores a reply that proved usable.
    fn remember(&self, asked: &Asked) {
        if let (Some(c), false) = (&self.cache, asked.cached) {
            c.put(&asked.key, self.config.model_name(), &asked.content);
        }
    }

    /// POSTs `body` with retries after 429, 5xx and transport failures (waiting the backoff,
    /// doubled each time, or the server's `Retry-After`, never longer than `max_backoff`);
    /// returns the reply's text, read up to `max_reply_bytes`.
    fn send(&mut self, body: &str) -> Result<String, ReasonerError> {
        let agent = match &mut self.transport {
            Transport::Http(agent) => agent.clone(),
            Transport::Local(respond) => {
                self.requests += 1;
                return respond(body);
            }
        };
        // Waiting on the server holds no core ([`crate::gate`]), and is timed.
        let t = std::time::Instant::now();
        let r = crate::gate::waiting(|| self.send_http(&agent, body));
        self.waited += t.elapsed();
        r
    }

    /// [`Self::send`] over HTTP.
    fn send_http(&mut self, agent: &ureq::Agent, body: &str) -> Result<String, ReasonerError> {
        let url = format!("{}/chat/completions", self.config.root());
        let (mut delay, max_backoff) = (secs(self.config.backoff_s), secs(self.config.max_backoff_s));
        let mut attempt = 0;
        loop {
            self.requests += 1;
            let mut req = agent.post(&url).set("Content-Type", "application/json");
            if let Some(k) = &self.config.api_key {
                req = req.set("Authorization", &format!("Bearer {k}"));
            }
            let (err, retry_after) = match req.send_string(body) {
                Ok(resp) if (300..400).contains(&resp.status()) => {
                    return Err(ReasonerError::Redirect {
                        status: resp.status(),
                        location: crate::http::location(&resp),
                    })
                }
                Ok(resp) if !(200..300).contains(&resp.status()) => return Err(ReasonerError::Http(resp.status())),
                Ok(resp) => return read_capped(resp, self.config.max_reply_bytes),
                Err(ureq::Error::Status(code, _)) if code != 429 && code < 500 => {
                    return Err(ReasonerError::Http(code))
                }
                Err(ureq::Error::Status(code, resp)) => (ReasonerError::Http(code), retry_after(&resp)),
                Err(ureq::Error::Transport(t)) => (transport_error(&t), None),
            };
            if attempt >= self.config.retries {
                return Err(err);
            }
            attempt += 1;
            std::thread::sleep(retry_after.unwrap_or(delay).max(delay).min(max_backoff));
            delay = (delay * 2).min(max_backoff);
        }
    }

    /// Whether places in this query's prompts and answers are map metres or image pixels
    /// (the grid is off: see [`crate::prompts`]).
    fn metres(&self, q: &Query) -> bool {
        crate::prompts::in_metres(q, self.config.reasoning == Reasoning::Text)
    }

    /// The range a place in the answer must lie in: the view in map metres, or the image
    /// in pixels.
    fn bounds(&self, q: &Query) -> Bounds {
        if self.metres(q) {
            let (min, max) = q.layout.map_range();
            Bounds { min, max }
        } else {
            let l = q.layout;
            Bounds { min: WorldPoint::new(0.0, 0.0), max: WorldPoint::new(f64::from(l.width), f64::from(l.height)) }
        }
    }

    /// A place of the answer (map metres or image pixels) as a world point.
    fn to_world(&self, q: &Query, p: WorldPoint) -> WorldPoint {
        if self.metres(q) {
            q.layout.map.from_map_coords(p)
        } else {
            q.layout.pixel_to_world((p.x, p.y))
        }
    }

    /// The ids of the markers the image shows: the ones asked about.
    fn marker_ids(q: &Query) -> Vec<u32> {
        q.layout.visible_markers().map(|m| m.id).collect()
    }

    fn point(
        &mut self,
        question: Question,
        q: &Query,
        keys: &[&str],
    ) -> Result<(WorldPoint, Reply<()>), ReasonerError> {
        let asked = self.ask(question, q)?;
        let (p, notes) = parse_point(&asked.content, keys, &self.bounds(q)).map_err(ReasonerError::Unusable)?;
        self.remember(&asked);
        Ok((self.to_world(q, p), logged((), asked, notes)))
    }
}

/// `e` with every occurrence of the API key in its text replaced (an HTTP library's error
/// may quote the header it refused).
fn redacted(e: ReasonerError, key: Option<&str>) -> ReasonerError {
    use crate::http::redact;
    match e {
        ReasonerError::Transport(t) => ReasonerError::Transport(redact(&t, key)),
        ReasonerError::Unusable(t) => ReasonerError::Unusable(redact(&t, key)),
        ReasonerError::Redirect { status, location } => {
            ReasonerError::Redirect { status, location: redact(&location, key) }
        }
        other => other,
    }
}

/// A reply with what was sent and received, for the decision log.
fn logged<T>(answer: T, asked: Asked, rejected: Vec<String>) -> Reply<T> {
    Reply { answer, prompt: Some(asked.prompt), raw: Some(asked.content), rejected, fallback: None }
}

/// The body of a reply, read up to `max` bytes: a longer one (an endless stream, say) is
/// not read further and is unusable, and so is one that is not UTF-8.
fn read_capped(resp: ureq::Response, max: usize) -> Result<String, ReasonerError> {
    use std::io::Read;
    let mut buf = Vec::new();
    resp.into_reader().take(max as u64 + 1).read_to_end(&mut buf).map_err(|e| io_error(&e))?;
    if buf.len() > max {
        return Err(ReasonerError::Unusable(format!("the reply is longer than {max} bytes")));
    }
    String::from_utf8(buf).map_err(|e| ReasonerError::Unusable(format!("the reply is not UTF-8: {e}")))
}

/// A server's `Retry-After` in seconds, if it sent one.
fn retry_after(resp: &ureq::Response) -> Option<Duration> {
    let secs: f64 = resp.header("Retry-After")?.trim().parse().ok()?;
    (secs.is_finite() && secs >= 0.0).then(|| Duration::from_secs_f64(secs.min(3600.0)))
}

fn io_error(e: &std::io::Error) -> ReasonerError {
    match e.kind() {
        std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock => ReasonerError::Timeout,
        _ => ReasonerError::Transport(e.to_string()),
    }
}

/// A lossless PNG of `img`, downscaled (triangle filter) so its longer side is at most
/// `max_side` pixels; empty if the image's buffer does not match its size.
pub fn png_bytes(img: &RgbImage, max_side: u32) -> Vec<u8> {
    let Some(buf) = image::RgbImage::from_raw(img.width, img.height, img.data.clone()) else { return Vec::new() };
    let side = img.width.max(img.height);
    let buf = if side > max_side {
        let k = f64::from(max_side) / f64::from(side);
        let (w, h) =
            (((f64::from(img.width) * k).round() as u32).max(1), ((f64::from(img.height) * k).round() as u32).max(1));
        image::imageops::resize(&buf, w, h, image::imageops::FilterType::Triangle)
    } else {
        buf
    };
    let mut out = Vec::new();
    let _ = image::DynamicImage::ImageRgb8(buf).write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png);
    out
}

/// A ureq transport failure as a timeout or another transport error.
pub(crate) fn transport_error(t: &ureq::Transport) -> ReasonerError {
    let text = t.to_string();
    let timed_out = std::error::Error::source(t)
        .and_then(|s| s.downcast_ref::<std::io::Error>())
        .is_some_and(|io| matches!(io.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock))
        || text.contains("timed out");
    if timed_out {
        ReasonerError::Timeout
    } else {
        ReasonerError::Transport(text)
    }
}

/// The assistant's message text of a chat-completions response.
fn content_of(body: &str) -> Result<String, ReasonerError> {
    let v: serde_json::Value =
        serde_json::from_str(body).map_err(|e| ReasonerError::Unusable(format!("response is not JSON: {e}")))?;
    v.pointer("/choices/0/message/content")
        .and_then(|c| c.as_str())
        .map(str::to_string)
        .ok_or_else(|| ReasonerError::Unusable("response has no choices[0].message.content".into()))
}

fn with<T>(answer: T, r: Reply<()>) -> Reply<T> {
    Reply { answer, prompt: r.prompt, raw: r.raw, rejected: r.rejected, fallback: r.fallback }
}

impl Reasoner for OpenAiReasoner {
    fn name(&self) -> String {
        match self.config.reasoning {
            Reasoning::Image => format!("openai:{}", self.config.model_name()),
            Reasoning::Text => format!("openai-text:{}", self.config.model_name()),
        }
    }

    fn last_prompt(&self) -> Option<String> {
        self.last_prompt.clone()
    }

    fn stats(&self) -> ReasonerStats {
        ReasonerStats { seconds_model: self.waited.as_secs_f64(), ..ReasonerStats::default() }
    }

    fn select_region(&mut self, q: &Query) -> Result<Reply<RegionAnswer>, ReasonerError> {
        let (center, r) = self.point(Question::SelectRegion, q, &["center", "p_center", "region"])?;
        Ok(with(RegionAnswer { center }, r))
    }

    fn predict_target(&mut self, q: &Query) -> Result<Reply<TargetAnswer>, ReasonerError> {
        let (target, r) = self.point(Question::PredictTarget, q, &["target", "p_target", "location"])?;
        Ok(with(TargetAnswer { target }, r))
    }

    fn score_markers(&mut self, q: &Query) -> Result<Reply<MarkerScores>, ReasonerError> {
        let ids = Self::marker_ids(q);
        if ids.is_empty() {
            return Err(ReasonerError::NothingToAsk("no markers"));
        }
        let asked = self.ask(Question::ScoreMarkers, q)?;
        let (scores, notes) = parse_scores(&asked.content, &ids).map_err(ReasonerError::Unusable)?;
        self.remember(&asked);
        Ok(logged(MarkerScores { scores }, asked, notes))
    }

    fn target_and_scores(&mut self, q: &Query) -> Result<(Reply<TargetAnswer>, Reply<MarkerScores>), ReasonerError> {
        let ids = Self::marker_ids(q);
        let asked = self.ask(Question::TargetAndScores, q)?;
        let raw = asked.content.clone();
        let (p, mut notes) =
            parse_point(&raw, &["target", "p_target"], &self.bounds(q)).map_err(ReasonerError::Unusable)?;
        let scores = match parse_scores(&raw, &ids) {
            Ok((s, n)) => {
                notes.extend(n);
                s
            }
            Err(e) if ids.is_empty() => {
                notes.push(e);
                Vec::new()
            }
            Err(e) => return Err(ReasonerError::Unusable(e)),
        };
        self.remember(&asked);
        let target = Reply {
            answer: TargetAnswer { target: self.to_world(q, p) },
            prompt: Some(asked.prompt.clone()),
            raw: Some(raw),
            rejected: notes.clone(),
            fallback: None,
        };
        Ok((target, logged(MarkerScores { scores }, asked, notes)))
    }
}
