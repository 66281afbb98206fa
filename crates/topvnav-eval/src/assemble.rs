//! Building an agent from a configuration: the decision maker (reasoner), the detector
//! and the step loop, the same way for `topvnav eval`, the Python bindings and the
//! habitat-lab runner.

use crate::config::{ConfigError, DetectorKind, EvalConfig, ReasonerKind};
use std::path::{Path, PathBuf};
use std::time::Duration;
use topvnav_core::agent::Agent;
use topvnav_core::decision::{DecisionLog, GoalSelector, NearestFrontier};
use topvnav_core::detection::Detector;
use topvnav_core::topv::TopVNav;
use topvnav_core::Category;
use topvnav_mllm::{
    CacheMode, HttpDetector, HttpDetectorConfig, OpenAiConfig, OpenAiReasoner, PriorReasoner, Prompts, ReaderReasoner,
    WithFallback,
};

/// The decision maker of `cfg`; a model's reply cache defaults to `out/cache`.
pub fn selector(cfg: &EvalConfig, out: &Path) -> Result<Box<dyn GoalSelector>, ConfigError> {
    let r = &cfg.reasoner;
    Ok(match r.kind {
        ReasonerKind::Frontier => Box::new(NearestFrontier),
        ReasonerKind::Prior => Box::new(TopVNav::new(cfg.topvnav, Box::new(prior(cfg)))),
        ReasonerKind::Openai => {
            let mut oc =
                OpenAiConfig::new(r.base_url.as_deref().unwrap_or_default(), r.model.as_deref().unwrap_or_default());
            oc.api_key = std::env::var(&r.api_key_env).ok().filter(|k| !k.is_empty());
            oc.timeout = secs(r.timeout_s);
            oc.retries = r.retries;
            oc.max_backoff = secs(r.max_backoff_s);
            oc.breaker_failures = r.breaker_failures;
            oc.breaker_cooldown = secs(r.breaker_cooldown_s);
            oc.max_reply_bytes = r.max_reply_bytes;
            oc.max_image_side = r.max_image_side;
            oc.temperature = r.temperature;
            oc.max_tokens = r.max_tokens;
            oc.reasoning = r.reasoning;
            let mode = r.cache;
            let dir = r.cache_dir.as_ref().map(PathBuf::from).unwrap_or_else(|| out.join("cache"));
            oc.cache = (mode != CacheMode::Off).then_some((dir, mode));
            let client = OpenAiReasoner::new(oc, prompts(cfg)?);
            Box::new(TopVNav::new(cfg.topvnav, Box::new(WithFallback::with_backup(Box::new(client), prior(cfg)))))
        }
        // No fallback to the prior reasoner, which reads the layout record: what the reader
        // cannot answer goes to the nearest frontier (counted by TopV-Nav).
        ReasonerKind::Reader => {
            Box::new(TopVNav::new(cfg.topvnav, Box::new(ReaderReasoner::new(prompts(cfg)?, r.reasoning))))
        }
    })
}

/// The prompt templates of `cfg`: the built-in ones, or those of `reasoner.prompts_dir`.
fn prompts(cfg: &EvalConfig) -> Result<Prompts, ConfigError> {
    match &cfg.reasoner.prompts_dir {
        Some(d) => Prompts::load_dir(Path::new(d))
            .map_err(|e| ConfigError::Invalid(format!("cannot load prompts from {d}: {e}"))),
        None => Ok(Prompts::default()),
    }
}

/// The built-in reasoner with `cfg`'s settings.
fn prior(cfg: &EvalConfig) -> PriorReasoner {
    let mut p = PriorReasoner::default();
    p.config.distance_scale = cfg.reasoner.prior_distance_scale.max(0.0);
    p.config.tried_radius = cfg.reasoner.prior_tried_radius.max(0.0);
    p.config.tried_weight = cfg.reasoner.prior_tried_weight.clamp(0.0, 1.0);
    p.config.full_frontier = cfg.reasoner.prior_full_frontier.max(0.0);
    p.config.uniform = cfg.reasoner.prior_knowledge == crate::config::PriorKnowledge::Uniform;
    p
}

/// The detector of `cfg`.
pub fn detector(cfg: &EvalConfig) -> Result<Box<dyn Detector>, ConfigError> {
    let d = &cfg.detector;
    Ok(match d.kind {
        DetectorKind::Simulated => Box::new(topvnav_sim::SimulatedDetector::new(d.simulated)),
        DetectorKind::GroundTruth => Box::new(d.ground_truth),
        DetectorKind::Http => {
            let url = d.url.as_deref().ok_or_else(|| ConfigError::Invalid("detector.url is missing".into()))?;
            let mut hc = HttpDetectorConfig::new(url);
            hc.timeout = secs(d.timeout_s);
            hc.min_score = d.min_score;
            hc.limits = topvnav_mllm::detector::ReplyLimits {
                max_detections: d.max_detections,
                max_mask_pixels: d.max_mask_pixels,
                max_reply_bytes: d.max_reply_bytes,
                max_polygon_vertices: d.max_polygon_vertices,
            };
            hc.breaker_failures = d.breaker_failures;
            hc.breaker_cooldown = secs(d.breaker_cooldown_s);
            Box::new(HttpDetector::new(hc))
        }
    })
}

/// The agent of `cfg` looking for `goal` in episode `episode` (its id, which keys the
/// simulated detector's draws), stopping itself after at most `max_steps`.
pub fn agent(
    cfg: &EvalConfig,
    goal: Category,
    episode: &str,
    out: &Path,
    max_steps: u32,
) -> Result<Agent, ConfigError> {
    cfg.validate()?;
    let mut agent_cfg = cfg.agent;
    agent_cfg.max_steps = agent_cfg.max_steps.min(max_steps);
    let mut detector = detector(cfg)?;
    detector.begin_episode(episode);
    Ok(Agent::new(agent_cfg, goal, selector(cfg, out)?, detector))
}

/// A short name of the agent: `prior`, `frontier`, `openai:MODEL`, with the preset.
pub fn label(cfg: &EvalConfig, preset: Option<&str>) -> String {
    let base = match cfg.reasoner.kind {
        ReasonerKind::Prior => "prior".to_string(),
        ReasonerKind::Frontier => "frontier".to_string(),
        ReasonerKind::Reader => "reader".to_string(),
        ReasonerKind::Openai => format!("openai:{}", cfg.reasoner.model.as_deref().unwrap_or("?")),
    };
    match preset {
        Some(p) => format!("{base} ({p})"),
        None => base,
    }
}

/// One decision's answers and layouts as JSON (what `--save-maps` writes beside the
/// images, and what the Python bindings' `last_decision()` returns).
pub fn decision_json(log: &DecisionLog) -> serde_json::Value {
    serde_json::json!({
        "step": log.step,
        "layout": log.full.1,
        "zoom": log.zoom.as_ref().map(|(z, _, l)| serde_json::json!({ "zoom": z, "layout": l })),
        "markers": log.markers,
        "region": log.region,
        "target": log.target,
        "scores": log.scores,
        "goal": log.goal,
        "fallback": log.fallback,
        "kept": log.kept,
    })
}

/// A duration of `s` seconds; never panics (the ranges keep `s` within an hour; anything
/// else, NaN included, is an hour).
fn secs(s: f64) -> Duration {
    Duration::try_from_secs_f64(s).unwrap_or(Duration::from_secs(3600)).min(Duration::from_secs(3600))
}
