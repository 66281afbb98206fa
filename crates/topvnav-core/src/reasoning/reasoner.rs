//! The questions TopV-Nav asks a multimodal LLM about the map image (paper, DMS and PTD):
//! which region to look at closer (p_center), where the target probably is (p_target),
//! and how likely the target is near each key-area marker (α_i). Every answerer — a real
//! MLLM over HTTP, the built-in commonsense reasoner, a text-only LLM baseline — sits
//! behind [`Reasoner`], and answers in world metres or marker ids.

use crate::category::Category;
use crate::geometry::WorldPoint;
use crate::perception::observation::RgbImage;
use crate::perception::Snapshot;
use crate::prompting::avpg::Layout;
use crate::prompting::key_area::KeyArea;
use serde::{Deserialize, Serialize};

/// What the agent knows at a decision, besides the image.
#[derive(Debug, Clone, Copy)]
pub struct StepContext<'a> {
    /// What the agent knows now.
    pub now: Snapshot<'a>,
    /// The key areas (markers) drawn on the image.
    pub markers: &'a [KeyArea],
}

/// One question's inputs: the rendered map image, its layout record, the goal and the
/// step's context.
#[derive(Debug, Clone, Copy)]
pub struct Query<'a> {
    /// The AVPG image.
    pub image: &'a RgbImage,
    /// Its layout (pixel ↔ world, text boxes, markers).
    pub layout: &'a Layout,
    /// What the agent looks for.
    pub goal: Category,
    /// The rest of what the agent knows.
    pub context: StepContext<'a>,
}

/// DMS region selection: the centre p_center of the region to zoom into.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RegionAnswer {
    /// World metres.
    pub center: WorldPoint,
}

/// PTD target prediction: where the target probably is (possibly unexplored).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetAnswer {
    /// World metres.
    pub target: WorldPoint,
}

/// PTD marker scores α_i in [0, 1], by marker id.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MarkerScores {
    /// `(marker id, α)`; markers the reply left out are absent.
    pub scores: Vec<(u32, f64)>,
}

/// An answer with what produced it, for the decision log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Reply<T> {
    /// The parsed answer.
    pub answer: T,
    /// The prompt text sent, for a model.
    pub prompt: Option<String>,
    /// The model's raw reply.
    pub raw: Option<String>,
    /// Parts of the reply that were rejected, with the reason.
    pub rejected: Vec<String>,
    /// When the asked reasoner failed and another answered: the failure's cause and message
    /// (`http_error: HTTP status 401: …`); `prompt` is then the prompt that was sent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fallback: Option<String>,
    /// A thinking model's reasoning, sent apart from its answer (`reasoning_content`,
    /// `reasoning`, or `<think>` blocks in the content), kept for the decision log.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reasoning: Option<String>,
}

impl<T> Reply<T> {
    /// An answer with nothing to log (the built-in reasoners).
    pub fn plain(answer: T) -> Self {
        Self { answer, prompt: None, raw: None, rejected: Vec::new(), fallback: None, reasoning: None }
    }

    /// The same log around another answer.
    pub fn with<U>(self, answer: U) -> Reply<U> {
        Reply {
            answer,
            prompt: self.prompt,
            raw: self.raw,
            rejected: self.rejected,
            fallback: self.fallback,
            reasoning: self.reasoning,
        }
    }
}

/// Why a reasoner gave no usable answer; `cause()` names the counter it increments.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReasonerError {
    /// No reply in time.
    #[error("the model did not answer in time")]
    Timeout,
    /// An HTTP error status (after retries), with the server's words: the `error.message`
    /// of its JSON body, or the body's first 500 bytes (the key redacted).
    #[error("HTTP status {status}{}", if message.is_empty() { String::new() } else { format!(": {message}") })]
    Http {
        /// The status.
        status: u16,
        /// What the server said, at most 500 bytes.
        message: String,
    },
    /// The reply stopped at the token limit (`finish_reason: "length"`): whatever it holds
    /// may be a draft, so it is never read.
    #[error("the reply was cut at the token limit (finish_reason \"length\"); raise reasoner.openai.max_tokens")]
    Truncated,
    /// A thinking model sent its reasoning but no answer.
    #[error("the reply holds reasoning but no answer (its content is empty)")]
    ReasoningOnly,
    /// The connection failed.
    #[error("transport error: {0}")]
    Transport(String),
    /// The reply had no usable answer.
    #[error("unusable reply: {0}")]
    Unusable(String),
    /// The question cannot be asked (e.g. no markers to score).
    #[error("nothing to ask: {0}")]
    NothingToAsk(&'static str),
    /// The server failed too often in a row and is left alone for a while (circuit breaker).
    #[error("the server failed {0} times in a row and is not asked for a while")]
    CircuitOpen(u32),
    /// The server answered with a redirect, which is never followed (it could send the
    /// question, and a key, anywhere).
    #[error("HTTP {status} redirecting to {location:?}; redirects are never followed: give the server's own address")]
    Redirect {
        /// The 3xx status.
        status: u16,
        /// Where it pointed (`Location`), as sent.
        location: String,
    },
}

impl ReasonerError {
    /// The fallback counter this failure increments.
    pub fn cause(&self) -> &'static str {
        match self {
            ReasonerError::Timeout => "timeout",
            ReasonerError::Http { .. } => "http_error",
            ReasonerError::Truncated => "truncated",
            ReasonerError::ReasoningOnly => "reasoning_only",
            ReasonerError::Transport(_) => "transport",
            ReasonerError::Unusable(_) => "unusable_reply",
            ReasonerError::NothingToAsk(_) => "nothing_to_ask",
            ReasonerError::CircuitOpen(_) => "circuit_open",
            ReasonerError::Redirect { .. } => "redirect",
        }
    }

    /// Whether this is a failure of the server (not of the model's answer): what the circuit
    /// breaker counts.
    pub fn is_server_failure(&self) -> bool {
        matches!(self, ReasonerError::Timeout | ReasonerError::Http { .. } | ReasonerError::Transport(_))
    }
}

/// Questions asked and fallbacks taken, by cause.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ReasonerStats {
    /// Questions asked of the reasoner (a fused target-and-scores question counts once).
    pub calls: u32,
    /// Answers that came from the fallback instead, by cause (`timeout`, `http_error`, …).
    pub fallbacks: std::collections::BTreeMap<String, u32>,
    /// What a reasoner that reads the picture read of it, for those that report it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub legibility: Option<Legibility>,
    /// Seconds spent waiting on a model server (0 for the built-in reasoners).
    #[serde(default)]
    pub seconds_model: f64,
    /// Questions that failed with an HTTP error status, by status (`"400"`, `"503"`, …).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub http_statuses: std::collections::BTreeMap<String, u32>,
    /// Set when the run should stop rather than fall back for the rest of it (the first
    /// questions all failed with the same client error): what to tell the user.
    #[serde(skip)]
    pub stop: Option<String>,
}

/// How much of the map images a picture-reading reasoner read correctly, summed over the
/// images its PTD questions were asked on: the images' legibility.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Legibility {
    /// Images read.
    pub images: u32,
    /// Object labels whose box centre lies inside the image.
    pub labels_present: u32,
    /// Of those, labels read with the right category at the right place.
    pub labels_read: u32,
    /// Labels read that no drawn label matches (a wrong category or place).
    pub labels_misread: u32,
    /// Markers whose disc the image shows.
    pub markers_present: u32,
    /// Of those, markers whose number was read at the right disc.
    pub markers_read: u32,
}

impl Legibility {
    /// The sum of two tallies.
    pub fn add(&mut self, o: &Legibility) {
        self.images += o.images;
        self.labels_present += o.labels_present;
        self.labels_read += o.labels_read;
        self.labels_misread += o.labels_misread;
        self.markers_present += o.markers_present;
        self.markers_read += o.markers_read;
    }

    /// Labels read / labels present (1 when none are present).
    pub fn label_share(&self) -> f64 {
        if self.labels_present == 0 {
            1.0
        } else {
            f64::from(self.labels_read) / f64::from(self.labels_present)
        }
    }

    /// Markers read / markers present (1 when none are present).
    pub fn marker_share(&self) -> f64 {
        if self.markers_present == 0 {
            1.0
        } else {
            f64::from(self.markers_read) / f64::from(self.markers_present)
        }
    }
}

/// Answers TopV-Nav's three questions.
pub trait Reasoner: Send {
    /// Calls and fallbacks so far (reasoners that never fail report none).
    fn stats(&self) -> ReasonerStats {
        ReasonerStats::default()
    }

    /// A short name for logs (`prior`, `openai:qwen2.5-vl-7b`, …).
    fn name(&self) -> String;

    /// The prompt of the latest question sent, for reasoners that send one (so that a
    /// fallback's record can say what was asked).
    fn last_prompt(&self) -> Option<String> {
        None
    }

    /// DMS: the centre of the region that needs a closer look.
    fn select_region(&mut self, q: &Query) -> Result<Reply<RegionAnswer>, ReasonerError>;

    /// PTD: where the target probably is.
    fn predict_target(&mut self, q: &Query) -> Result<Reply<TargetAnswer>, ReasonerError>;

    /// PTD: how likely the target is near each marker.
    fn score_markers(&mut self, q: &Query) -> Result<Reply<MarkerScores>, ReasonerError>;

    /// PTD target and scores in one round trip (a model may answer both at once); by
    /// default, the two questions one after the other.
    fn target_and_scores(&mut self, q: &Query) -> Result<(Reply<TargetAnswer>, Reply<MarkerScores>), ReasonerError> {
        Ok((self.predict_target(q)?, self.score_markers(q)?))
    }
}
