//! The failure policy: a timeout, an HTTP error or an unusable reply never stops an
//! episode. The question goes to the built-in reasoner instead, and the fallback is
//! counted by cause.

use crate::prior::PriorReasoner;
use std::collections::BTreeMap;
use topvnav_core::reasoning::reasoner::{
    MarkerScores, Query, Reasoner, ReasonerError, ReasonerStats, RegionAnswer, Reply, TargetAnswer,
};

/// A reasoner backed by the prior reasoner.
pub struct WithFallback {
    primary: Box<dyn Reasoner>,
    backup: PriorReasoner,
    /// Questions asked of the primary.
    pub calls: u32,
    /// Fallbacks by cause (`timeout`, `http_error`, `transport`, `unusable_reply`, …).
    pub fallbacks: BTreeMap<String, u32>,
}

impl WithFallback {
    /// `primary`, falling back to the prior reasoner.
    pub fn new(primary: Box<dyn Reasoner>) -> Self {
        Self::with_backup(primary, PriorReasoner::default())
    }

    /// `primary`, falling back to `backup`.
    pub fn with_backup(primary: Box<dyn Reasoner>, backup: PriorReasoner) -> Self {
        Self { primary, backup, calls: 0, fallbacks: BTreeMap::new() }
    }

    fn note(&mut self, e: &ReasonerError) {
        *self.fallbacks.entry(e.cause().to_string()).or_default() += 1;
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
            Ok(r) => Ok(r),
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
