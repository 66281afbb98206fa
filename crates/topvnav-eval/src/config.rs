//! The evaluation's configuration: one TOML file with every setting; defaults that add
//! this implementation's decision rules to the paper's method (docs/deviations.md lists
//! them), the `paper` preset that removes them, presets for every ablation row, and
//! command-line flags on top.

use serde::{Deserialize, Serialize};
use std::path::Path;
use topvnav_core::agent::AgentConfig;
use topvnav_core::avpg::ViewExtent;
use topvnav_core::detection::GroundTruthDetector;
use topvnav_core::ptd::Fusion;
use topvnav_core::topv::TopVNavConfig;
use topvnav_mllm::openai::Reasoning;
use topvnav_mllm::CacheMode;
use topvnav_sim::SimConfig;
use topvnav_sim::SimulatedDetectorConfig;

/// Who makes the decisions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum, Default)]
#[serde(rename_all = "snake_case")]
pub enum ReasonerKind {
    /// The built-in commonsense reasoner inside TopV-Nav (offline, deterministic).
    #[default]
    Prior,
    /// Nearest-frontier exploration, no reasoning (the FBE baseline).
    Frontier,
    /// An OpenAI-compatible MLLM inside TopV-Nav (`--base-url`, `--model`).
    Openai,
    /// The built-in picture reader inside TopV-Nav: it gets only the PNG and the prompt, as a
    /// model does, reads labels, markers and grid off the pixels and answers with the
    /// built-in commonsense. A stand-in for a model's reading, not a model.
    Reader,
}

/// How to reach a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReasonerConfig {
    /// Which reasoner.
    pub kind: ReasonerKind,
    /// API root of an OpenAI-compatible server, e.g. `http://localhost:8000/v1`.
    pub base_url: Option<String>,
    /// Model name.
    pub model: Option<String>,
    /// Environment variable holding the API key.
    pub api_key_env: String,
    /// Image or text.
    pub reasoning: Reasoning,
    /// Request timeout, seconds.
    pub timeout_s: f64,
    /// Retries on 429, 5xx and transport errors.
    pub retries: u32,
    /// The longest wait between two attempts (the backoff doubles from 1 s; a server's
    /// `Retry-After` is honoured up to this), seconds.
    pub max_backoff_s: f64,
    /// After this many questions in a row failed on the server's side, it is not asked for
    /// `breaker_cooldown_s`; those questions fall back at once, counted as `circuit_open`
    /// (0: never).
    pub breaker_failures: u32,
    /// How long the circuit stays open, seconds.
    pub breaker_cooldown_s: f64,
    /// Longest reply read, bytes; a longer one counts as an unusable reply.
    pub max_reply_bytes: usize,
    /// Longer image side sent to the model, pixels.
    pub max_image_side: u32,
    /// Sampling temperature.
    pub temperature: f64,
    /// Reply length cap.
    pub max_tokens: u32,
    /// `off`, `read` or `readwrite`.
    pub cache: CacheMode,
    /// Reply cache folder (default: OUT/cache).
    pub cache_dir: Option<String>,
    /// Folder with prompt templates overriding the built-in ones.
    pub prompts_dir: Option<String>,
    /// The built-in reasoner's distance discount of marker scores, metres (0, the default:
    /// none): α is multiplied by exp(−d / scale) for a marker d metres away. Also used when
    /// it answers for a model that failed.
    pub prior_distance_scale: f64,
    /// The built-in reasoner counts a frontier the drawn path already passed this close to
    /// (and that is still a frontier) as a pocket it cannot see into, metres (0: off).
    pub prior_tried_radius: f64,
    /// What such a tried frontier still counts towards its area's score, in [0, 1].
    pub prior_tried_weight: f64,
    /// The built-in reasoner counts a frontier this long fully, metres, and a shorter one
    /// in proportion (0: every frontier counts fully).
    pub prior_full_frontier: f64,
    /// What the built-in reasoner knows of where objects are: `commonsense` (its object–room
    /// table) or `uniform` (nothing: every place alike; `--preset uniform-prior`).
    pub prior_knowledge: PriorKnowledge,
}

/// The built-in reasoner's knowledge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PriorKnowledge {
    /// Its object–room co-occurrence table.
    #[default]
    Commonsense,
    /// None: every place is as likely as every other.
    Uniform,
}

impl Default for ReasonerConfig {
    fn default() -> Self {
        let model = topvnav_mllm::OpenAiConfig::new("", "");
        Self {
            kind: ReasonerKind::Prior,
            base_url: None,
            model: None,
            api_key_env: "OPENAI_API_KEY".into(),
            // The model client's own defaults, stated once there.
            reasoning: model.reasoning,
            timeout_s: model.timeout.as_secs_f64(),
            retries: model.retries,
            max_backoff_s: model.max_backoff.as_secs_f64(),
            breaker_failures: model.breaker_failures,
            breaker_cooldown_s: model.breaker_cooldown.as_secs_f64(),
            max_reply_bytes: model.max_reply_bytes,
            max_image_side: model.max_image_side,
            temperature: model.temperature,
            max_tokens: model.max_tokens,
            cache: CacheMode::ReadWrite,
            cache_dir: None,
            prompts_dir: None,
            prior_distance_scale: topvnav_mllm::prior::DEFAULT_DISTANCE_SCALE,
            prior_tried_radius: topvnav_mllm::prior::DEFAULT_TRIED_RADIUS,
            prior_tried_weight: topvnav_mllm::prior::DEFAULT_TRIED_WEIGHT,
            prior_full_frontier: topvnav_mllm::prior::DEFAULT_FULL_FRONTIER,
            prior_knowledge: PriorKnowledge::Commonsense,
        }
    }
}

/// Why a configuration cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read (missing, too large, not a regular file; the error names it).
    #[error(transparent)]
    Read(topvnav_files::FileError),
    /// A key is unknown or its value malformed; `key` is its dotted path.
    #[error("{file}: {key}: {message}")]
    Key {
        /// The file (or `"config"` for text).
        file: String,
        /// The dotted path of the key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// No preset has this name.
    #[error("unknown preset `{name}`; presets: {known}")]
    UnknownPreset {
        /// The name asked for.
        name: String,
        /// The presets there are, comma-separated.
        known: String,
    },
    /// A setting is out of range or a needed one is missing.
    #[error("{0}")]
    Invalid(String),
}

/// Which detector the agent sees with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum, Default)]
#[serde(rename_all = "snake_case")]
pub enum DetectorKind {
    /// The semantic image with a real detector's mistakes: misses, look-alike confusions,
    /// false boxes, blurred masks, overlapping scores (`[detector.simulated]`, see
    /// docs/detector-model.md; needs semantics). The default.
    #[default]
    Simulated,
    /// The semantic image as it is: a perfect detector, the upper bound (needs semantics).
    /// Spelt as in the configuration file on the command line too (`ground-truth` also).
    #[value(name = "ground_truth", alias = "ground-truth")]
    GroundTruth,
    /// A detection server speaking docs/detector-protocol.md (`url`).
    Http,
}

/// The detector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectorConfig {
    /// Which detector.
    pub kind: DetectorKind,
    /// The HTTP detector's endpoint, e.g. `http://localhost:8001/detect`.
    pub url: Option<String>,
    /// The HTTP detector's per-request timeout, seconds.
    pub timeout_s: f64,
    /// HTTP detections scoring below this are dropped.
    pub min_score: f32,
    /// An HTTP reply keeps at most this many detections per frame, the best-scored (the
    /// cut is counted as `detections_cut`).
    pub max_detections: usize,
    /// Mask pixels decoded per frame, all masks together; masks beyond stand as their boxes
    /// (counted as `masks_cut`).
    pub max_mask_pixels: usize,
    /// Longest HTTP reply read, bytes; a longer one leaves the frame without detections
    /// (counted as `reply_too_large`).
    pub max_reply_bytes: usize,
    /// Polygon vertices rasterised per frame, all masks together; a polygon beyond stands
    /// as its box (counted as `polygon_cut`).
    pub max_polygon_vertices: usize,
    /// After this many frames in a row failed on the server's side, it is not asked for
    /// `breaker_cooldown_s`; those frames have no detections, counted as `circuit_open`
    /// (0: never).
    pub breaker_failures: u32,
    /// How long the circuit stays open, seconds.
    pub breaker_cooldown_s: f64,
    /// The ground-truth detector's thresholds.
    pub ground_truth: GroundTruthDetector,
    /// The simulated detector's rates.
    pub simulated: SimulatedDetectorConfig,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        let http = topvnav_mllm::HttpDetectorConfig::new("");
        Self {
            kind: DetectorKind::Simulated,
            url: None,
            // The HTTP client's own defaults, stated once there.
            timeout_s: http.timeout.as_secs_f64(),
            min_score: http.min_score,
            max_detections: http.limits.max_detections,
            max_mask_pixels: http.limits.max_mask_pixels,
            max_reply_bytes: http.limits.max_reply_bytes,
            max_polygon_vertices: http.limits.max_polygon_vertices,
            breaker_failures: http.breaker_failures,
            breaker_cooldown_s: http.breaker_cooldown.as_secs_f64(),
            ground_truth: GroundTruthDetector::default(),
            simulated: SimulatedDetectorConfig::default(),
        }
    }
}

/// Everything an evaluation is configured by.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// The simulator: sensors, body and actions, success rule.
    pub sim: SimConfig,
    /// The agent loop: map, objects, local policy, decision interval.
    pub agent: AgentConfig,
    /// TopV-Nav's components: AVPG, key areas, DMS, PTD (β, fusion).
    pub topvnav: TopVNavConfig,
    /// The reasoner.
    pub reasoner: ReasonerConfig,
    /// The detector.
    pub detector: DetectorConfig,
}

/// A named change to the configuration: the paper's own setup, or one row of its ablation
/// tables. Presets compose left to right (`--preset paper,no-grid`).
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    /// What `--preset` calls it.
    pub name: &'static str,
    /// What it changes, as `--list-presets` prints it.
    pub description: &'static str,
    /// The change.
    pub apply: fn(&mut EvalConfig),
}

/// The full method's components on: DMS and PTD (`full`, `avpg-dms-ptd`).
fn dms_and_ptd(c: &mut EvalConfig) {
    c.topvnav.dms = true;
    c.topvnav.ptd = true;
}

/// Every preset, in the order `--list-presets` shows them.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "paper",
        description: "TopV-Nav as the paper describes it and nothing else: the whole 1000 x 1000 map at 20 px/m, \
                      DMS, three separate questions, Eq. 8 with no bound on sigma, the argmax over every reachable \
                      cell (no minimum distance, no visited filter, no commitment), no lone-frontier markers; the \
                      built-in reasoner's tried-frontier rule off (docs/deviations.md)",
        apply: |c| {
            let t = &mut c.topvnav;
            t.avpg.view = ViewExtent::Full;
            t.dms = true;
            t.ptd = true;
            t.fused_query = false;
            t.fusion.fusion = Fusion::Gaussian;
            t.fusion.max_sigma = 0.0;
            t.min_goal_distance = 0.0;
            t.visited_radius = 0.0;
            t.frontier_reach = 0.0;
            t.commitment = 0.0;
            t.explore_below = 0.0;
            t.path_scale = 0.0;
            t.key_areas.lone_frontiers = false;
            c.reasoner.prior_tried_radius = 0.0;
            c.reasoner.prior_full_frontier = 0.0;
        },
    },
    Preset {
        name: "full",
        description:
            "TopV-Nav: AVPG + DMS + PTD (Gaussian fusion, beta = 0.5) with this project's decision rules; the default",
        apply: dms_and_ptd,
    },
    Preset {
        name: "text-baseline",
        description: "the LLM-based baseline: the map as text, no DMS, no PTD (meant for --reasoner openai)",
        apply: |c| {
            c.reasoner.reasoning = Reasoning::Text;
            c.topvnav.dms = false;
            c.topvnav.ptd = false;
        },
    },
    Preset {
        name: "avpg",
        description: "+AVPG: the map image, markers scored, go to the best marker; no DMS, no PTD",
        apply: |c| {
            c.topvnav.dms = false;
            c.topvnav.ptd = false;
        },
    },
    Preset {
        name: "avpg-dms",
        description: "+DMS: AVPG with Dynamic Map Scaling, no PTD",
        apply: |c| {
            c.topvnav.dms = true;
            c.topvnav.ptd = false;
        },
    },
    Preset { name: "avpg-dms-ptd", description: "+PTD: AVPG, DMS and PTD all on (as full)", apply: dms_and_ptd },
    Preset {
        name: "no-dms",
        description: "DMS off: PTD's questions are asked on the unzoomed map image",
        apply: |c| c.topvnav.dms = false,
    },
    Preset {
        name: "no-history",
        description: "AVPG without the traversed path",
        apply: |c| c.topvnav.avpg.history = false,
    },
    Preset { name: "no-obstacles", description: "AVPG without obstacles", apply: |c| c.topvnav.avpg.obstacles = false },
    Preset {
        name: "no-text-boxes",
        description: "AVPG without object text boxes",
        apply: |c| c.topvnav.avpg.text_boxes = false,
    },
    Preset { name: "no-grid", description: "AVPG without the coordinate grid", apply: |c| c.topvnav.avpg.grid = false },
    Preset {
        name: "max-fusion",
        description: "PTD's Max variant instead of Gaussian fusion",
        apply: |c| c.topvnav.fusion.fusion = Fusion::Max,
    },
    Preset { name: "beta-0.4", description: "beta = 0.4", apply: |c| c.topvnav.fusion.beta = 0.4 },
    Preset { name: "beta-0.5", description: "beta = 0.5", apply: |c| c.topvnav.fusion.beta = 0.5 },
    Preset { name: "beta-0.6", description: "beta = 0.6", apply: |c| c.topvnav.fusion.beta = 0.6 },
    Preset {
        name: "uniform-prior",
        description:
            "the built-in reasoner without its object-room table (every place alike): what its commonsense is worth",
        apply: |c| c.reasoner.prior_knowledge = PriorKnowledge::Uniform,
    },
];

/// The dotted key whose value stands at byte `offset` of the TOML `text`, and its line
/// (from 1): the latest `[table]` header above it joined with the key of its line.
fn key_at(text: &str, offset: usize) -> Option<(String, usize)> {
    let offset = offset.min(text.len());
    let before = text.get(..offset)?;
    let line_no = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let key = line.split_once('=')?.0.trim().trim_matches('"');
    if key.is_empty() {
        return None;
    }
    let table = before[..line_start].lines().rev().find_map(|l| {
        let l = l.trim();
        let inner =
            l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")).or_else(|| l.strip_prefix('[')?.strip_suffix(']'));
        inner.map(|t| t.trim().to_string())
    });
    Some((table.map_or_else(|| key.to_string(), |t| format!("{t}.{key}")), line_no))
}

/// The preset called `name`.
pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

impl EvalConfig {
    /// Reads a TOML file; an unknown or malformed key is named with its path.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = topvnav_files::read_text(path, topvnav_files::Kind::Config).map_err(ConfigError::Read)?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Parses TOML text; `file` names the source in errors.
    pub fn from_toml(text: &str, file: &str) -> Result<Self, ConfigError> {
        let de = toml::Deserializer::new(text);
        let cfg: Self = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            // A value the parser itself refuses (an integer too large, a float out of
            // range) has no path yet: it is named by where it stands in the text.
            let located = inner.span().and_then(|span| key_at(text, span.start));
            let key = match (path.as_str(), located) {
                (".", Some((key, line))) => format!("{key} (line {line})"),
                (".", None) => "(document)".into(),
                _ => path,
            };
            ConfigError::Key { file: file.to_string(), key, message: inner.message().to_string() }
        })?;
        cfg.check_ranges(file)?;
        Ok(cfg)
    }

    /// The first setting (dotted key, with both values) where `self` and `other` differ;
    /// None when they are the same configuration. A resuming run uses it to refuse adding
    /// episodes run under one configuration to records of another.
    pub fn first_difference(&self, other: &Self) -> Option<String> {
        fn walk(a: &toml::Value, b: &toml::Value, key: &str) -> Option<String> {
            match (a, b) {
                (toml::Value::Table(x), toml::Value::Table(y)) => {
                    let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                    keys.into_iter().find_map(|k| {
                        let sub = if key.is_empty() { k.clone() } else { format!("{key}.{k}") };
                        match (x.get(k), y.get(k)) {
                            (Some(va), Some(vb)) => walk(va, vb, &sub),
                            (va, vb) => Some(format!("{sub} ({} vs {})", shown(va), shown(vb))),
                        }
                    })
                }
                _ if a == b => None,
                _ => Some(format!("{key} ({a} vs {b})")),
            }
        }
        fn shown(v: Option<&toml::Value>) -> String {
            v.map_or_else(|| "unset".into(), ToString::to_string)
        }
        let value = |c: &Self| toml::Value::try_from(c).unwrap_or(toml::Value::Boolean(false));
        walk(&value(self), &value(other), "")
    }

    /// Checks every numeric setting against its documented range ([`crate::ranges`]);
    /// `file` names the source in the error.
    pub fn check_ranges(&self, file: &str) -> Result<(), ConfigError> {
        crate::ranges::check(self).map_err(|(key, message)| ConfigError::Key { file: file.to_string(), key, message })
    }

    /// Checks what the types cannot: a model reasoner needs its server and model, an HTTP
    /// detector its URL.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_ranges("the configuration")?;
        let r = &self.reasoner;
        if r.kind == ReasonerKind::Openai && (r.base_url.is_none() || r.model.is_none()) {
            return Err(ConfigError::Invalid("--reasoner openai needs --base-url URL and --model NAME (e.g. --base-url http://localhost:8000/v1 --model Qwen/Qwen2.5-VL-7B-Instruct)".into()));
        }
        if self.detector.kind == DetectorKind::Http && self.detector.url.is_none() {
            return Err(ConfigError::Invalid(
                "--detector http needs --detector-url URL (see docs/detector-protocol.md)".into(),
            ));
        }
        // Addresses and the key are checked before the first episode, not found wrong at
        // every question.
        let bad = |key: &str, why: String| ConfigError::Invalid(format!("{key}: {why}"));
        if r.kind == ReasonerKind::Openai {
            if let Some(u) = &r.base_url {
                topvnav_mllm::http::check_url(u).map_err(|e| bad("reasoner.base_url (--base-url)", e))?;
            }
            match std::env::var(&r.api_key_env) {
                Ok(k) if !k.is_empty() => {
                    topvnav_mllm::http::check_api_key(&r.api_key_env, &k).map_err(ConfigError::Invalid)?
                }
                Err(std::env::VarError::NotUnicode(_)) => {
                    return Err(ConfigError::Invalid(format!("{} is not valid UTF-8 text", r.api_key_env)))
                }
                _ => {}
            }
        }
        if self.detector.kind == DetectorKind::Http {
            if let Some(u) = &self.detector.url {
                topvnav_mllm::http::check_url(u).map_err(|e| bad("detector.url (--detector-url)", e))?;
            }
        }
        // The body and its actions are the simulator's; the agent's model of them must agree.
        let (body, plan) = (&self.sim.agent, &self.agent.planner);
        if (body.turn_deg - plan.turn_deg).abs() > 1e-9 {
            return Err(ConfigError::Invalid(format!(
                "agent.planner.turn_deg ({}) must equal sim.agent.turn_deg ({}): the planner turns by the body's step",
                plan.turn_deg, body.turn_deg
            )));
        }
        if plan.agent_radius < body.radius - 1e-9 {
            return Err(ConfigError::Invalid(format!(
                "agent.planner.agent_radius ({}) is smaller than the body, sim.agent.radius ({}): it would plan through gaps the body cannot pass",
                plan.agent_radius, body.radius
            )));
        }
        if !(self.topvnav.fusion.beta.is_finite() && self.topvnav.fusion.beta >= 0.0) {
            return Err(ConfigError::Invalid(format!(
                "topvnav.fusion.beta must be a non-negative number, got {}",
                self.topvnav.fusion.beta
            )));
        }
        Ok(())
    }

    /// Applies presets on top of this configuration: one name, or several separated by
    /// commas, applied left to right.
    pub fn apply_preset(&mut self, names: &str) -> Result<(), ConfigError> {
        for name in names.split(',').map(str::trim) {
            let Some(p) = preset(name) else {
                let known: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
                return Err(ConfigError::UnknownPreset { name: name.to_string(), known: known.join(", ") });
            };
            (p.apply)(self);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_default_configuration_is_the_default() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/config.md");
        let doc = std::fs::read_to_string(path).unwrap();
        let start = doc.find("```toml\n").expect("docs/config.md has a toml block") + "```toml\n".len();
        let block = &doc[start..start + doc[start..].find("```").unwrap()];
        // Regenerate with `topvnav eval --print-config` when a setting changes.
        assert_eq!(block, toml::to_string(&EvalConfig::default()).unwrap(), "docs/config.md is stale");
    }

    #[test]
    fn every_numeric_setting_has_a_documented_range_and_bad_numbers_are_named() {
        assert!(crate::ranges::keys_without_range().is_empty(), "{:?}", crate::ranges::keys_without_range());
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/config.md");
        let doc = std::fs::read_to_string(path).unwrap();
        let table = crate::ranges::markdown_table();
        assert!(doc.contains(&table), "docs/config.md lacks the ranges table:\n{table}");
        let files = topvnav_files::markdown_table();
        assert!(doc.contains(&files), "docs/config.md lacks the file limits table:\n{files}");
        EvalConfig::default().validate().unwrap();
        for (text, key) in [
            ("[reasoner]\ntimeout_s = inf\n", "reasoner.timeout_s"),
            ("[reasoner]\ntimeout_s = 1e20\n", "reasoner.timeout_s"),
            ("[reasoner]\nretries = 20\n", "reasoner.retries"),
            ("[topvnav.avpg]\nwidth = 0\n", "topvnav.avpg.width"),
            ("[topvnav.avpg]\nfont_px = 1e9\n", "topvnav.avpg.font_px"),
            ("[sim.sensors]\nmin_depth = 4.0\nmax_depth = 2.0\n", "sim.sensors.min_depth"),
            ("[sim.sensors]\nwidth = 100000\n", "sim.sensors.width"),
            ("[sim.sensors]\nhfov_deg = 180\n", "sim.sensors.hfov_deg"),
            ("[sim.sensors]\nhfov_deg = nan\n", "sim.sensors.hfov_deg"),
            ("[agent.map]\nsize = 1000000\n", "agent.map.size"),
            ("[agent.map]\ncells_per_meter = 0\n", "agent.map.cells_per_meter"),
            ("[topvnav.fusion]\nbeta = 2\n", "topvnav.fusion.beta"),
            ("[topvnav.fusion]\ndefault_sigma = 0\n", "topvnav.fusion.default_sigma"),
            ("[sim.agent]\nradius = -0.1\n", "sim.agent.radius"),
            ("[sim.agent]\nforward_step = 0\n", "sim.agent.forward_step"),
        ] {
            let e = EvalConfig::from_toml(text, "c.toml").unwrap_err().to_string();
            assert!(e.starts_with(&format!("c.toml: {key}: ")), "{text}: {e}");
        }
        // Numbers the TOML parser itself refuses are named by the key they stand at.
        for (text, says) in [
            ("[reasoner]\nretries = 99999999999999999999\n", "c.toml: reasoner.retries (line 2): number too large"),
            ("# a comment\n[sim.agent]\nradius = 0.2\nmax_steps = 1e400\n", "c.toml: sim.agent.max_steps (line 4): "),
            ("[[x]]\n", "c.toml: x: "),
        ] {
            let e = EvalConfig::from_toml(text, "c.toml").unwrap_err().to_string();
            assert!(e.starts_with(says), "{text}: {e}");
        }
        // The agent's model of the body must agree with the simulator's body.
        // (The messages quote the defaults, whatever they are tuned to.)
        let d = EvalConfig::default().agent.planner;
        for (text, says) in [
            (
                "[sim.agent]\nturn_deg = 15.0\n",
                format!("agent.planner.turn_deg ({}) must equal sim.agent.turn_deg (15)", d.turn_deg),
            ),
            (
                "[sim.agent]\nradius = 1.0\n",
                format!("agent.planner.agent_radius ({}) is smaller than the body", d.agent_radius),
            ),
        ] {
            let e = EvalConfig::from_toml(text, "c.toml").unwrap().validate().unwrap_err().to_string();
            assert!(e.contains(&says), "{text}: {e}");
        }
        let both =
            "[sim.agent]\nturn_deg = 15.0\nradius = 0.25\n[agent.planner]\nturn_deg = 15.0\nagent_radius = 0.3\n";
        EvalConfig::from_toml(both, "c.toml").unwrap().validate().unwrap();
    }

    #[test]
    fn the_first_difference_names_the_key_and_both_values() {
        let a = EvalConfig::default();
        assert_eq!(a.first_difference(&a.clone()), None);
        let mut b = a.clone();
        b.topvnav.fusion.beta = 0.6;
        assert_eq!(a.first_difference(&b).as_deref(), Some("topvnav.fusion.beta (0.5 vs 0.6)"));
        b.reasoner.model = Some("m".into());
        let d = a.first_difference(&b).unwrap();
        assert!(d.starts_with("reasoner.model (unset vs "), "{d}");
    }

    #[test]
    fn the_papers_constants_are_defaults_and_bad_keys_are_named() {
        let c = EvalConfig::default();
        assert_eq!(c.agent.map.size, 1000);
        assert_eq!(c.agent.map.cells_per_meter, 20.0);
        assert_eq!(c.topvnav.key_areas.eps, 1.3);
        assert_eq!(c.topvnav.key_areas.min_pts, 2);
        assert_eq!(c.topvnav.fusion.beta, 0.5);
        assert!(c.topvnav.dms && c.topvnav.ptd);
        assert_eq!(c.sim.success.view_distance, 1.0);
        let e = EvalConfig::from_toml("[topvnav.fusion]\nbeta = 0.6\nbetta = 1\n", "c.toml").unwrap_err().to_string();
        assert!(e.contains("c.toml") && e.contains("topvnav.fusion") && e.contains("betta"), "{e}");
        let e = EvalConfig::from_toml("[agent]\ndecision_interval = \"often\"\n", "c.toml").unwrap_err().to_string();
        assert!(e.contains("agent.decision_interval"), "{e}");
        let ok =
            EvalConfig::from_toml("[topvnav]\ndms = false\n[topvnav.fusion]\nfusion = \"max\"\n", "c.toml").unwrap();
        assert!(!ok.topvnav.dms);
        assert_eq!(ok.topvnav.fusion.fusion, Fusion::Max);
        let mut p = EvalConfig::default();
        for preset in PRESETS {
            p.apply_preset(preset.name).unwrap();
        }
        let e = p.apply_preset("paper,nope").unwrap_err().to_string();
        assert!(e.contains("nope") && e.contains("no-grid"), "{e}");
    }

    #[test]
    fn the_paper_preset_sets_the_papers_setup_and_nothing_else() {
        let full = EvalConfig::default();
        let mut paper = EvalConfig::default();
        paper.apply_preset("paper").unwrap();
        let t = &paper.topvnav;
        assert_eq!(t.avpg.view, ViewExtent::Full);
        assert!(t.dms && t.ptd && !t.fused_query && !t.key_areas.lone_frontiers);
        assert_eq!(t.fusion.fusion, Fusion::Gaussian);
        assert_eq!(
            (t.fusion.max_sigma, t.min_goal_distance, t.visited_radius, t.frontier_reach, t.commitment),
            (0.0, 0.0, 0.0, 0.0, 0.0)
        );
        assert_eq!((t.explore_below, t.path_scale), (0.0, 0.0));
        assert_eq!((paper.reasoner.prior_tried_radius, paper.reasoner.prior_full_frontier), (0.0, 0.0));
        // Each of those differs from the default (else the preset would claim a change it
        // does not make), and everything else is the default.
        let d = &full.topvnav;
        assert_eq!(d.avpg.view, ViewExtent::Explored);
        assert!(d.fused_query && d.key_areas.lone_frontiers);
        assert!(d.fusion.max_sigma > 0.0 && d.min_goal_distance > 0.0 && d.visited_radius > 0.0 && d.commitment > 0.0);
        assert!(full.reasoner.prior_tried_radius > 0.0);
        let mut back = paper.clone();
        let (bt, r) = (&mut back.topvnav, &mut back.reasoner);
        bt.avpg.view = d.avpg.view;
        bt.fused_query = d.fused_query;
        bt.fusion.max_sigma = d.fusion.max_sigma;
        bt.min_goal_distance = d.min_goal_distance;
        bt.visited_radius = d.visited_radius;
        bt.commitment = d.commitment;
        bt.key_areas.lone_frontiers = d.key_areas.lone_frontiers;
        r.prior_tried_radius = full.reasoner.prior_tried_radius;
        r.prior_full_frontier = full.reasoner.prior_full_frontier;
        assert_eq!(back, full);
        // Presets compose left to right.
        let mut both = EvalConfig::default();
        both.apply_preset("paper, no-grid,max-fusion").unwrap();
        assert!(!both.topvnav.avpg.grid && both.topvnav.avpg.view == ViewExtent::Full);
        assert_eq!(both.topvnav.fusion.fusion, Fusion::Max);
    }
}
