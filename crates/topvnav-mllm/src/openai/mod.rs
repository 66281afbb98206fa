//! The OpenAI-compatible chat-completions client (`--reasoner openai`): sends the AVPG map
//! as a base64 PNG data URI with the paper's prompts, and parses the replies. Written
//! against vLLM (e.g. serving Qwen2.5-VL-7B-Instruct), Ollama's OpenAI endpoint, llama.cpp's
//! server and OpenAI's API, as their source and documentation describe them; no real model
//! server has been contacted by this project's tests, which use stand-ins on loopback.
//!
//! * [`request`]: the request body and each question's answer schema (`response_format`);
//! * [`reply`]: the answer, a thinking model's reasoning, a cut reply, a server's error words;
//! * [`preflight`]: one tiny question before a run, so that a server that cannot answer
//!   stops the run at once with its own words and a hint, instead of every question
//!   falling back.
//!
//! A server that refuses `response_format` (an HTTP 400 naming it) is asked for free text
//! instead, for the rest of the process ([`structured_refusal`]).

pub mod preflight;
pub mod reply;
pub mod request;

use crate::breaker::CircuitBreaker;
use crate::cache::{CacheMode, ReplyCache};
use crate::parse::{parse_point, parse_scores, Bounds};
use crate::prompts::{AnswerForm, Prompts, Question};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Mutex;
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
    /// Sampling temperature, or `"default"` to send none (OpenAI's reasoning models accept
    /// only their own).
    pub temperature: Temperature,
    /// Reply length cap, tokens.
    pub max_tokens: u32,
    /// The request field the cap is sent in: `"max_tokens"` (vLLM, Ollama, llama.cpp) or
    /// `"max_completion_tokens"` (OpenAI's reasoning models require it; vLLM takes it too).
    pub token_limit_field: TokenLimitField,
    /// Whether each question sends the JSON schema of its answer as `response_format`
    /// (`"json_schema"`) or asks for free text (`"off"`); a server that refuses the schema
    /// is asked for free text instead.
    pub structured: Structured,
    /// Ask one tiny question before a run starts, and stop it at once with the server's
    /// words if that fails.
    pub preflight: bool,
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
    /// temperature 0, 1024 tokens sent as `max_tokens`, answers under a JSON schema, a
    /// preflight question, the key in `OPENAI_API_KEY`.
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
            temperature: Temperature::Value(0.0),
            max_tokens: 1024,
            token_limit_field: TokenLimitField::MaxTokens,
            structured: Structured::JsonSchema,
            preflight: true,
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
    pub fn root(&self) -> &str {
        self.base_url.as_deref().unwrap_or_default().trim_end_matches('/')
    }

    /// The model's name (empty when unset).
    pub fn model_name(&self) -> &str {
        self.model.as_deref().unwrap_or_default()
    }

    /// The chat-completions address.
    pub fn url(&self) -> String {
        format!("{}/chat/completions", self.root())
    }
}

/// The request field a reply's token cap goes in (`[reasoner.openai] token_limit_field`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TokenLimitField {
    /// `max_tokens`: vLLM, Ollama, llama.cpp's server, OpenAI's older models.
    #[default]
    MaxTokens,
    /// `max_completion_tokens`: OpenAI's reasoning models (o1, o3, gpt-5), vLLM.
    MaxCompletionTokens,
}

/// Whether answers are asked for under a JSON schema (`[reasoner.openai] structured`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Structured {
    /// `response_format: {"type": "json_schema", …}` with each question's schema.
    #[default]
    JsonSchema,
    /// Free text that begins with the JSON answer.
    Off,
}

/// The sampling temperature sent, or none (`"default"`: the model's own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Temperature {
    /// This temperature.
    Value(f64),
    /// No `temperature` in the request.
    Default,
}

impl serde::Serialize for Temperature {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Temperature::Value(t) => s.serialize_f64(*t),
            Temperature::Default => s.serialize_str("default"),
        }
    }
}

impl<'de> serde::Deserialize<'de> for Temperature {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Form {
            Number(f64),
            Word(String),
        }
        match Form::deserialize(d).map_err(|_| serde::de::Error::custom("expected a number or \"default\""))? {
            Form::Number(t) => Ok(Temperature::Value(t)),
            Form::Word(w) if w == "default" => Ok(Temperature::Default),
            Form::Word(w) => Err(serde::de::Error::custom(format!("expected a number or \"default\", not {w:?}"))),
        }
    }
}

/// The servers (API root and model) that refused `response_format` in this process, with
/// what they said: each is asked for free text from then on.
static REFUSED: Mutex<BTreeMap<String, String>> = Mutex::new(BTreeMap::new());

fn refusal_key(config: &OpenAiConfig) -> String {
    format!("{} {}", config.root(), config.model_name())
}

/// What the server of `config` said when it refused `response_format`, if it did in this
/// process: its questions are then asked for free text.
pub fn structured_refusal(config: &OpenAiConfig) -> Option<String> {
    REFUSED.lock().unwrap_or_else(|p| p.into_inner()).get(&refusal_key(config)).cloned()
}

/// Notes that the server of `config` refused `response_format` with `words`, and says so on
/// standard error the first time.
fn refuse_structured(config: &OpenAiConfig, words: &str) {
    let mut refused = REFUSED.lock().unwrap_or_else(|p| p.into_inner());
    if refused.insert(refusal_key(config), words.to_string()).is_none() {
        eprintln!(
            "note: {} refused structured answers (response_format: {words}); its questions are asked for free text from now on (summary.json says so)",
            config.url()
        );
    }
}

/// Whether an HTTP error is a server refusing `response_format`: a 400 or 422 that names
/// it, the schema, or the machinery that enforces one (a grammar, guided decoding,
/// structured output). A wrong guess costs only asking for free text.
pub fn refuses_response_format(status: u16, words: &str) -> bool {
    let w = words.to_ascii_lowercase();
    matches!(status, 400 | 422)
        && ["response_format", "json_schema", "schema", "grammar", "guided", "structured output"]
            .iter()
            .any(|k| w.contains(k))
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
    reasoning: Option<String>,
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

    /// The form answers are asked in now: under a schema, unless that is off or the server
    /// refused it.
    fn form(&self) -> AnswerForm {
        match self.config.structured {
            Structured::JsonSchema if structured_refusal(&self.config).is_none() => AnswerForm::Structured,
            _ => AnswerForm::Free,
        }
    }

    /// The cache key of a request: everything that decides the reply (`schema` is the
    /// `response_format` sent, or empty).
    fn cache_key(&self, prompt: &str, png: &[u8], schema: &str) -> String {
        let c = &self.config;
        let sampling = format!("{:?} {} {:?} {schema}", c.temperature, c.max_tokens, c.token_limit_field);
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
    /// breaker, and the configured key redacted from the text); under the question's schema
    /// unless that is off, asked again for free text when the server refuses the schema.
    fn ask(&mut self, question: Question, q: &Query, markers: &[u32]) -> Result<Asked, ReasonerError> {
        loop {
            let form = self.form();
            match self.ask_in(form, question, q, markers) {
                Err(ReasonerError::Http { status, message })
                    if form == AnswerForm::Structured && refuses_response_format(status, &message) =>
                {
                    refuse_structured(&self.config, &message);
                }
                other => return other,
            }
        }
    }

    /// [`Self::ask`] in one form.
    fn ask_in(
        &mut self,
        form: AnswerForm,
        question: Question,
        q: &Query,
        markers: &[u32],
    ) -> Result<Asked, ReasonerError> {
        let text_only = self.config.reasoning == Reasoning::Text;
        let prompt = self.prompts.render(question, q, text_only, form);
        self.last_prompt = Some(prompt.clone());
        let png = if text_only { Vec::new() } else { self.encode_image(q.image) };
        let schema = (form == AnswerForm::Structured)
            .then(|| (request::schema_name(question), request::answer_schema(question, &self.bounds(q), markers)));
        let schema_text = schema.as_ref().map(|(_, s)| s.to_string()).unwrap_or_default();
        let key = self.cache_key(&prompt, &png, &schema_text);
        if let Some(hit) = self.cache.as_ref().and_then(|c| c.get(&key)) {
            return Ok(Asked { prompt, content: hit, reasoning: None, key, cached: true });
        }
        if self.breaker.is_open() {
            return Err(ReasonerError::CircuitOpen(self.breaker.failures));
        }
        let user = request::user_content(&prompt, (!text_only).then_some(png.as_slice()));
        let body = request::body(&self.config, &self.prompts.system, user, self.config.max_tokens, schema);
        let message = self.exchange(&body)?;
        Ok(Asked { prompt, content: message.content, reasoning: message.reasoning, key, cached: false })
    }

    /// Sends `body` and reads the reply's message, every text the key redacted from; the
    /// circuit breaker counts the server's failures.
    fn exchange(&mut self, body: &str) -> Result<reply::Message, ReasonerError> {
        let secret = self.config.api_key.clone();
        let key_text = secret.as_deref();
        let outcome = self.send(body).map_err(|e| redacted(e, key_text));
        self.breaker.record(outcome.as_ref().err().is_some_and(ReasonerError::is_server_failure));
        let m = reply::message_of(&outcome?).map_err(|e| redacted(e, key_text))?;
        let redact = |t: &str| crate::http::redact(t, key_text);
        Ok(reply::Message { content: redact(&m.content), reasoning: m.reasoning.as_deref().map(redact) })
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
        let url = self.config.url();
        let (mut delay, max_backoff) = (secs(self.config.backoff_s), secs(self.config.max_backoff_s));
        let mut attempt = 0;
        loop {
            self.requests += 1;
            let mut req = agent.post(&url).header("Content-Type", "application/json");
            if let Some(k) = &self.config.api_key {
                req = req.header("Authorization", &format!("Bearer {k}"));
            }
            let (err, retry_after) = match req.send(body) {
                Ok(resp) => {
                    let status = resp.status().as_u16();
                    match status {
                        200..=299 => return read_capped(resp, self.config.max_reply_bytes),
                        300..=399 => {
                            return Err(ReasonerError::Redirect { status, location: crate::http::location(&resp) })
                        }
                        429 | 500.. => {
                            let wait = retry_after(&resp);
                            (http_error(status, resp), wait)
                        }
                        _ => return Err(http_error(status, resp)),
                    }
                }
                Err(e) => (transport_error(&e), None),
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
        let asked = self.ask(question, q, &[])?;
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
        ReasonerError::Http { status, message } => ReasonerError::Http { status, message: redact(&message, key) },
        ReasonerError::Redirect { status, location } => {
            ReasonerError::Redirect { status, location: redact(&location, key) }
        }
        other => other,
    }
}

/// A reply with what was sent and received, for the decision log.
fn logged<T>(answer: T, asked: Asked, rejected: Vec<String>) -> Reply<T> {
    Reply {
        answer,
        prompt: Some(asked.prompt),
        raw: Some(asked.content),
        rejected,
        fallback: None,
        reasoning: asked.reasoning,
    }
}

/// An HTTP error status with the server's words: the start of its body, read up to a few
/// KiB (a server could send anything).
fn http_error(status: u16, resp: crate::http::Response) -> ReasonerError {
    use std::io::Read;
    let mut buf = Vec::new();
    let _ = crate::http::body(resp).take(8 * 1024).read_to_end(&mut buf);
    ReasonerError::Http { status, message: reply::server_words(&String::from_utf8_lossy(&buf)) }
}

/// The body of a reply, read up to `max` bytes: a longer one (an endless stream, say) is
/// not read further and is unusable, and so is one that is not UTF-8.
fn read_capped(resp: crate::http::Response, max: usize) -> Result<String, ReasonerError> {
    use std::io::Read;
    let mut buf = Vec::new();
    crate::http::body(resp).take(max as u64 + 1).read_to_end(&mut buf).map_err(|e| io_error(&e))?;
    if buf.len() > max {
        return Err(ReasonerError::Unusable(format!("the reply is longer than {max} bytes")));
    }
    String::from_utf8(buf).map_err(|e| ReasonerError::Unusable(format!("the reply is not UTF-8: {e}")))
}

/// A server's `Retry-After` in seconds, if it sent one.
fn retry_after(resp: &crate::http::Response) -> Option<Duration> {
    let secs: f64 = crate::http::header(resp, "Retry-After")?.trim().parse().ok()?;
    (secs.is_finite() && secs >= 0.0).then(|| Duration::from_secs_f64(secs.min(3600.0)))
}

fn io_error(e: &std::io::Error) -> ReasonerError {
    if crate::http::io_timed_out(e) {
        ReasonerError::Timeout
    } else {
        ReasonerError::Transport(e.to_string())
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

/// A failure of the HTTP client as a timeout or another transport error.
pub(crate) fn transport_error(e: &ureq::Error) -> ReasonerError {
    if crate::http::timed_out(e) {
        ReasonerError::Timeout
    } else {
        ReasonerError::Transport(e.to_string())
    }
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
        Ok(r.with(RegionAnswer { center }))
    }

    fn predict_target(&mut self, q: &Query) -> Result<Reply<TargetAnswer>, ReasonerError> {
        let (target, r) = self.point(Question::PredictTarget, q, &["target", "p_target", "location"])?;
        Ok(r.with(TargetAnswer { target }))
    }

    fn score_markers(&mut self, q: &Query) -> Result<Reply<MarkerScores>, ReasonerError> {
        let ids = Self::marker_ids(q);
        if ids.is_empty() {
            return Err(ReasonerError::NothingToAsk("no markers"));
        }
        let asked = self.ask(Question::ScoreMarkers, q, &ids)?;
        let (scores, notes) = parse_scores(&asked.content, &ids).map_err(ReasonerError::Unusable)?;
        self.remember(&asked);
        Ok(logged(MarkerScores { scores }, asked, notes))
    }

    fn target_and_scores(&mut self, q: &Query) -> Result<(Reply<TargetAnswer>, Reply<MarkerScores>), ReasonerError> {
        let ids = Self::marker_ids(q);
        let asked = self.ask(Question::TargetAndScores, q, &ids)?;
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
            reasoning: asked.reasoning.clone(),
        };
        Ok((target, logged(MarkerScores { scores }, asked, notes)))
    }
}
