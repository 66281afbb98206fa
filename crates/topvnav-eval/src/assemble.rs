//! Building an agent from a configuration: the decision maker (reasoner), the detector
//! and the step loop, the same way for `topvnav eval`, the Python bindings and the
//! habitat-lab runner.

use crate::config::{ConfigError, DetectorKind, EvalConfig, ReasonerKind};
use std::path::{Path, PathBuf};
use topvnav_core::acting::agent::Agent;
use topvnav_core::perception::detection::Detector;
use topvnav_core::reasoning::decision::{DecisionLog, GoalSelector, NearestFrontier};
use topvnav_core::reasoning::topv::TopVNav;
use topvnav_core::Category;
use topvnav_mllm::{
    CacheMode, HttpDetector, OpenAiConfig, OpenAiReasoner, PriorReasoner, Prompts, ReaderReasoner, WithFallback,
};

/// The decision maker of `cfg`; a model's reply cache defaults to `out/cache`.
pub fn selector(cfg: &EvalConfig, out: &Path) -> Result<Box<dyn GoalSelector>, ConfigError> {
    let r = &cfg.reasoner;
    Ok(match r.kind {
        ReasonerKind::Frontier => Box::new(NearestFrontier),
        ReasonerKind::Prior => Box::new(TopVNav::new(cfg.topvnav, Box::new(prior(cfg)))),
        ReasonerKind::Openai => {
            let client = OpenAiReasoner::new(openai_config(cfg, Some(out)), prompts(cfg)?);
            Box::new(TopVNav::new(cfg.topvnav, Box::new(WithFallback::with_backup(Box::new(client), prior(cfg)))))
        }
        // No fallback to the prior reasoner, which reads the layout record: what the reader
        // cannot answer goes to the nearest frontier (counted by TopV-Nav).
        ReasonerKind::Reader => {
            Box::new(TopVNav::new(cfg.topvnav, Box::new(ReaderReasoner::new(prompts(cfg)?, r.reasoning, r.prior))))
        }
    })
}

/// The model client's settings of `cfg`: its `[reasoner.openai]`, the key read from its
/// variable, image or text, and the reply cache (in `out/cache` unless the configuration
/// names one; none without `out`).
pub fn openai_config(cfg: &EvalConfig, out: Option<&Path>) -> OpenAiConfig {
    let r = &cfg.reasoner;
    let mut oc = r.openai.clone();
    oc.api_key = std::env::var(&oc.api_key_env).ok().filter(|k| !k.is_empty());
    oc.reasoning = r.reasoning;
    let dir = r.cache_dir.as_ref().map(PathBuf::from).or_else(|| out.map(|o| o.join("cache")));
    oc.cache = dir.filter(|_| r.cache != CacheMode::Off).map(|d| (d, r.cache));
    oc
}

/// Asks the model server of a `--reasoner openai` run its preflight question, unless
/// `reasoner.openai.preflight` is off or the run asks no server (`Ok(false)`); `Ok(true)`
/// when it answered.
pub fn preflight(cfg: &EvalConfig) -> Result<bool, crate::run::RunError> {
    if cfg.reasoner.kind != ReasonerKind::Openai || !cfg.reasoner.openai.preflight {
        return Ok(false);
    }
    let mut client = OpenAiReasoner::new(openai_config(cfg, None), prompts(cfg)?);
    client.preflight()?;
    Ok(true)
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
    PriorReasoner { config: cfg.reasoner.prior }
}

/// The detector of `cfg`.
pub fn detector(cfg: &EvalConfig) -> Result<Box<dyn Detector>, ConfigError> {
    let d = &cfg.detector;
    Ok(match d.kind {
        DetectorKind::Simulated => Box::new(topvnav_sim::SimulatedDetector::new(d.simulated)),
        DetectorKind::GroundTruth => Box::new(d.ground_truth),
        DetectorKind::Http => {
            if d.http.url.is_none() {
                return Err(ConfigError::Invalid("detector.http.url is missing".into()));
            }
            Box::new(HttpDetector::new(d.http.clone()))
        }
    })
}

/// The agent of `cfg`, with the simulator's body (`[sim.body]`), looking for `goal` in
/// episode `episode` (its id, which keys the simulated detector's draws).
pub fn agent(cfg: &EvalConfig, goal: Category, episode: &str, out: &Path) -> Result<Agent, ConfigError> {
    cfg.validate()?;
    let mut detector = detector(cfg)?;
    detector.begin_episode(episode);
    Ok(Agent::new(cfg.agent, cfg.sim.body, goal, selector(cfg, out)?, detector))
}

/// A short name of the agent: `prior`, `frontier`, `openai:MODEL`, with the preset.
pub fn label(cfg: &EvalConfig, preset: Option<&str>) -> String {
    let base = match cfg.reasoner.kind {
        ReasonerKind::Prior => "prior".to_string(),
        ReasonerKind::Frontier => "frontier".to_string(),
        ReasonerKind::Reader => "reader".to_string(),
        ReasonerKind::Openai => format!("openai:{}", cfg.reasoner.openai.model.as_deref().unwrap_or("?")),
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
