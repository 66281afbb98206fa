//! The evaluation's configuration: one TOML file with every setting; defaults that add
//! this implementation's decision rules to the paper's method (docs/deviations.md lists
//! them), the `paper` preset that removes them, presets for every ablation row, and
//! command-line flags on top.

use serde::{Deserialize, Serialize};
use std::path::Path;
use topvnav_core::acting::agent::AgentConfig;
use topvnav_core::perception::detection::GroundTruthDetector;
use topvnav_core::reasoning::topv::TopVNavConfig;
use topvnav_mllm::openai::{OpenAiConfig, Reasoning};
use topvnav_mllm::prior::PriorConfig;
use topvnav_mllm::{CacheMode, HttpDetectorConfig};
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

/// Who decides, and with what: `[reasoner]`. The model client's and the built-in
/// reasoner's settings are their own types, deserialised as they are: `[reasoner.openai]`
/// ([`OpenAiConfig`]) and `[reasoner.prior]` ([`PriorConfig`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReasonerConfig {
    /// Which reasoner.
    pub kind: ReasonerKind,
    /// Image or text, for a model and for the picture reader.
    pub reasoning: Reasoning,
    /// `off`, `read` or `readwrite`: the model's reply cache.
    pub cache: CacheMode,
    /// Reply cache folder (default: OUT/cache).
    pub cache_dir: Option<String>,
    /// Folder with prompt templates overriding the built-in ones.
    pub prompts_dir: Option<String>,
    /// The OpenAI-compatible server and how it is asked.
    pub openai: OpenAiConfig,
    /// The built-in commonsense reasoner (also the fallback of a model that failed).
    pub prior: PriorConfig,
}

impl Default for ReasonerConfig {
    fn default() -> Self {
        Self {
            kind: ReasonerKind::Prior,
            reasoning: Reasoning::Image,
            cache: CacheMode::ReadWrite,
            cache_dir: None,
            prompts_dir: None,
            openai: OpenAiConfig::default(),
            prior: PriorConfig::default(),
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

/// The detector: `[detector]`, with each detector's settings its own type, deserialised as
/// it is: `[detector.http]` ([`HttpDetectorConfig`]), `[detector.ground_truth]`,
/// `[detector.simulated]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct DetectorConfig {
    /// Which detector.
    pub kind: DetectorKind,
    /// The detection server (`kind = "http"`).
    pub http: HttpDetectorConfig,
    /// The ground-truth detector's thresholds.
    pub ground_truth: GroundTruthDetector,
    /// The simulated detector's rates.
    pub simulated: SimulatedDetectorConfig,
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

impl EvalConfig {
    /// Reads a TOML file; an unknown or malformed key is named with its path.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = topvnav_files::read_text(path, topvnav_files::Kind::Config).map_err(ConfigError::Read)?;
        Self::from_toml(&text, &path.display().to_string())
    }

    /// Parses TOML text; `file` names the source in errors. Keys of earlier versions are
    /// read as what they became, each named in a warning on standard error
    /// ([`EvalConfig::from_toml_noting`] hands the warnings back instead).
    pub fn from_toml(text: &str, file: &str) -> Result<Self, ConfigError> {
        let mut notes = Vec::new();
        let cfg = Self::from_toml_noting(text, file, &mut notes)?;
        for n in notes {
            eprintln!("warning: {file}: {n}");
        }
        Ok(cfg)
    }

    /// [`EvalConfig::from_toml`], with the warnings about old keys appended to `notes`.
    pub fn from_toml_noting(text: &str, file: &str, notes: &mut Vec<String>) -> Result<Self, ConfigError> {
        let key_error = |key: String, message: String| ConfigError::Key { file: file.to_string(), key, message };
        let mut doc: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            // A value the parser itself refuses (an integer too large, a float out of
            // range) is named by where it stands in the text.
            let key = match e.span() {
                Some(span) => match key_at(text, span.start) {
                    Some((key, line)) => format!("{key} (line {line})"),
                    None => format!("line {}", text[..span.start.min(text.len())].matches('\n').count() + 1),
                },
                None => "the file".into(),
            };
            key_error(key, e.message().to_string())
        })?;
        legacy::migrate(&mut doc, notes).map_err(|(key, message)| key_error(key, message))?;
        let cfg: Self = serde_path_to_error::deserialize(toml::Value::Table(doc)).map_err(|e| {
            let path = e.path().to_string();
            key_error(if path == "." { "the top level".into() } else { path }, e.into_inner().to_string())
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
        let v = serde_json::to_value(self).map_err(|e| ConfigError::Invalid(e.to_string()))?;
        crate::ranges::check(&v).map_err(|(key, message)| ConfigError::Key { file: file.to_string(), key, message })
    }

    /// Checks what the types cannot: the ranges, a model reasoner's server and model, an
    /// HTTP detector's address, and the API key (each before the first episode, rather
    /// than found wrong at every question).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.check_ranges("the configuration")?;
        let (r, m) = (&self.reasoner, &self.reasoner.openai);
        let bad = |key: &str, why: String| ConfigError::Invalid(format!("{key}: {why}"));
        if r.kind == ReasonerKind::Openai {
            let (Some(url), Some(_)) = (&m.base_url, &m.model) else {
                return Err(ConfigError::Invalid("--reasoner openai needs --base-url URL and --model NAME (e.g. --base-url http://localhost:8000/v1 --model Qwen/Qwen2.5-VL-7B-Instruct)".into()));
            };
            topvnav_mllm::http::check_url(url).map_err(|e| bad("reasoner.openai.base_url (--base-url)", e))?;
            match std::env::var(&m.api_key_env) {
                Ok(k) if !k.is_empty() => {
                    topvnav_mllm::http::check_api_key(&m.api_key_env, &k).map_err(ConfigError::Invalid)?
                }
                Err(std::env::VarError::NotUnicode(_)) => {
                    return Err(ConfigError::Invalid(format!("{} is not valid UTF-8 text", m.api_key_env)))
                }
                _ => {}
            }
        }
        if self.detector.kind == DetectorKind::Http {
            let Some(url) = &self.detector.http.url else {
                return Err(ConfigError::Invalid(
                    "--detector http needs --detector-url URL (see docs/detector-protocol.md)".into(),
                ));
            };
            topvnav_mllm::http::check_url(url).map_err(|e| bad("detector.http.url (--detector-url)", e))?;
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

mod legacy;
mod presets;

pub use presets::{preset, Preset, PRESETS};

#[cfg(test)]
mod tests;
