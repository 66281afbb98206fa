//! The failure policy: a timeout, an HTTP error or an unusable reply never stops an
//! episode. The question goes to the built-in reasoner instead, and the fallback is
//! counted by cause (and HTTP errors by status). One exception: when an episode's first
//! [`STOP_AFTER`] questions all fail with the same client error (a 4xx other than 429: a
//! wrong model name, a refused key, a setting the model rejects), the rest would fail the
//! same way, so [`ReasonerStats::stop`] says to stop the run with the server's words.

use crate::prior::PriorReasoner;
use std::collections::BTreeMap;
use topvnav_core::reasoning::reasoner::{
    MarkerScores, Query, Reasoner, ReasonerError, ReasonerStats, RegionAnswer, Reply, TargetAnswer,
};

/// How many first questions failing with the same client error stop the run.
pub const STOP_AFTER: u32 = 3;

/// A reasoner backed by the prior reasoner.
pub struct WithFallback {
    primary: Box<dyn Reasoner>,
    backup: PriorReasoner,
    /// Questions asked of the primary.
    pub calls: u32,
    /// Fallbacks by cause (`timeout`, `http_error`, `transport`, `unusable_reply`, …).
    pub fallbacks: BTreeMap<String, u32>,
    /// HTTP errors by status.
    pub http_statuses: BTreeMap<String, u32>,
    /// The client error every question so far failed with, while that holds.
    same_client_error: Option<(u16, String)>,
    /// Whether every question so far failed with `same_client_error`.
    all_failed_alike: bool,
}

impl WithFallback {
    /// `primary`, falling back to the prior reasoner.
    pub fn new(primary: Box<dyn Reasoner>) -> Self {
        Self::with_backup(primary, PriorReasoner::default())
    }

    /// `primary`, falling back to `backup`.
    pub fn with_backup(primary: Box<dyn Reasoner>, backup: PriorReasoner) -> Self {
        Self {
            primary,
            backup,
            calls: 0,
            fallbacks: BTreeMap::new(),
            http_statuses: BTreeMap::new(),
            same_client_error: None,
            all_failed_alike: true,
        }
    }

    /// Counts a failure (the question's call is already counted).
    fn note(&mut self, e: &ReasonerError) {
        *self.fallbacks.entry(e.cause().to_string()).or_default() += 1;
        let client = match e {
            ReasonerError::Http { status, message } => {
                *self.http_statuses.entry(status.to_string()).or_default() += 1;
                ((400..500).contains(status) && *status != 429).then(|| (*status, message.clone()))
            }
            // The server is left alone after failing (in this episode or another one at the
            // same time): that continues whatever it failed with.
            ReasonerError::CircuitOpen(_) => return,
            _ => None,
        };
        self.alike(client);
    }

    /// Follows whether every question so far failed with one client error (`None`: this
    /// one did not).
    fn alike(&mut self, client: Option<(u16, String)>) {
        if self.calls > STOP_AFTER || !self.all_failed_alike {
            return;
        }
        self.all_failed_alike = match (&self.same_client_error, &client) {
            (_, None) => false,
            (None, Some(_)) => true,
            (Some(a), Some(b)) => a.0 == b.0,
        };
        if self.all_failed_alike && self.same_client_error.is_none() {
            self.same_client_error = client;
        }
    }

    /// What to tell the user when the run should stop (see the module doc).
    pub fn stop(&self) -> Option<String> {
        let (status, words) =
            self.same_client_error.as_ref().filter(|_| self.all_failed_alike && self.calls >= STOP_AFTER)?;
        Some(format!(
            "the model server answered the first {STOP_AFTER} questions of an episode with HTTP {status}: {words}; the run stops rather than letting the built-in reasoner answer every question; the episodes finished before it are kept"
        ))
    }
}

/// Marks a backup's reply with the primary's failure and the prompt that was sent.
trait MarkFallback {
    fn mark(self, why: &str, prompt: Option<String>) -> Self;
}

impl<T> MarkFallback for Reply<T> {
    fn mark(mut self, why: &str, prompt: Option<String>) -> Self {
        self.fallback = Some(why.to_string());
        self.prompt = prompt;
        self
    }
}

impl<A, B> MarkFallback for (Reply<A>, Reply<B>) {
    fn mark(self, why: &str, prompt: Option<String>) -> Self {
        (self.0.mark(why, prompt.clone()), self.1.mark(why, prompt))
    }
}

macro_rules! fall_back {
    ($self:ident, $method:ident, $q:ident) => {{
        $self.calls += 1;
        match $self.primary.$method($q) {
            Ok(r) => {
                $self.alike(None);
                Ok(r)
            }
            Err(e) => {
                $self.note(&e);
                let why = format!("{}: {e}", e.cause());
                $self.backup.$method($q).map(|r| r.mark(&why, $self.primary.last_prompt()))
            }
        }
    }};
}

impl Reasoner for WithFallback {
    fn name(&self) -> String {
        self.primary.name()
    }

    fn stats(&self) -> ReasonerStats {
        ReasonerStats {
            calls: self.calls,
            fallbacks: self.fallbacks.clone(),
            legibility: None,
            seconds_model: self.primary.stats().seconds_model,
            http_statuses: self.http_statuses.clone(),
            stop: self.stop(),
        }
    }

    fn select_region(&mut self, q: &Query) -> Result<Reply<RegionAnswer>, ReasonerError> {
        fall_back!(self, select_region, q)
    }

    fn predict_target(&mut self, q: &Query) -> Result<Reply<TargetAnswer>, ReasonerError> {
        fall_back!(self, predict_target, q)
    }

    fn score_markers(&mut self, q: &Query) -> Result<Reply<MarkerScores>, ReasonerError> {
        fall_back!(self, score_markers, q)
    }

    fn target_and_scores(&mut self, q: &Query) -> Result<(Reply<TargetAnswer>, Reply<MarkerScores>), ReasonerError> {
        fall_back!(self, target_and_scores, q)
    }
}
