//! Episode records and summaries: the `episodes.jsonl` and `summary.json` every topvnav
//! evaluation writes (`topvnav eval`, the Python habitat-lab runner), and how an
//! interrupted run is read back to resume it.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashSet};
use std::io::Write;
use std::path::Path;
use topvnav_sim::env::EndReason;

/// One finished episode, as written to `episodes.jsonl`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Episode id.
    pub episode_id: String,
    /// Scene reference.
    pub scene: String,
    /// Goal category.
    pub goal_category: String,
    /// Success.
    pub success: bool,
    /// SPL.
    pub spl: f64,
    /// Soft SPL.
    pub soft_spl: f64,
    /// Geodesic distance to the goal region at the end, metres.
    pub distance_to_goal: f64,
    /// Actions taken.
    pub steps: usize,
    /// Metres walked.
    pub path_length: f64,
    /// Geodesic start-to-goal distance, metres.
    pub geodesic_distance: f64,
    /// Forward steps cut short by obstacles.
    pub collisions: usize,
    /// Why it ended.
    pub end_reason: EndReason,
    /// Decisions made.
    #[serde(default)]
    pub decisions: u32,
    /// Questions asked of the reasoner.
    #[serde(default)]
    pub reasoner_calls: u32,
    /// Fallbacks by cause.
    #[serde(default)]
    pub fallbacks: BTreeMap<String, u32>,
    /// Detector failures by cause (`timeout`, `http_error`, `transport`, `unusable_reply`);
    /// each such frame had no detections.
    #[serde(default)]
    pub detector_failures: BTreeMap<String, u32>,
    /// Seconds in the simulator (physics and rendering).
    #[serde(default)]
    pub seconds_sim: f64,
    /// Seconds in the agent (mapping, detection, planning, decisions).
    #[serde(default)]
    pub seconds_agent: f64,
    /// Wall-clock seconds the episode took.
    pub seconds: f64,
    /// First step at which the goal was in view (privileged, for failure analysis).
    #[serde(default)]
    pub goal_seen_step: Option<usize>,
}

/// Mean metrics over a set of episodes.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Means {
    /// Episode count.
    pub episodes: usize,
    /// Success rate.
    pub sr: f64,
    /// Mean SPL.
    pub spl: f64,
    /// Mean soft SPL.
    pub soft_spl: f64,
    /// Mean distance to goal at the end, metres.
    pub distance_to_goal: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    /// The split evaluated.
    pub split: String,
    /// The reasoner (and preset).
    pub agent: String,
    /// Over all episodes.
    #[serde(flatten)]
    pub overall: Means,
    /// Per goal category.
    pub per_category: BTreeMap<String, Means>,
}

fn means<'a>(records: impl Iterator<Item = &'a EpisodeRecord>) -> Means {
    let mut m = Means::default();
    for r in records {
        m.episodes += 1;
        m.sr += f64::from(u8::from(r.success));
        m.spl += r.spl;
        m.soft_spl += r.soft_spl;
        m.distance_to_goal += r.distance_to_goal;
    }
    if m.episodes > 0 {
        let n = m.episodes as f64;
        m.sr /= n;
        m.spl /= n;
        m.soft_spl /= n;
        m.distance_to_goal /= n;
    }
    m
}

/// Reads finished episodes; a torn last line (a run killed mid-write) is dropped, a
/// repeated id kept once, and the file rewritten with complete lines only.
pub fn load_finished(path: &Path) -> std::io::Result<Vec<EpisodeRecord>> {
    let Ok(text) = std::fs::read_to_string(path) else { return Ok(vec![]) };
    let mut out: Vec<EpisodeRecord> = Vec::new();
    let mut seen = HashSet::new();
    let mut dropped = 0;
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        match serde_json::from_str::<EpisodeRecord>(line) {
            Ok(r) if seen.insert(r.episode_id.clone()) => out.push(r),
            _ => dropped += 1,
        }
    }
    if dropped > 0 || (!text.ends_with('\n') && !text.is_empty()) {
        write_records(path, &out)?;
    }
    Ok(out)
}

/// Writes `records` as `path` (through a temporary file and a rename, so a reader never
/// sees half a file).
pub fn write_records(path: &Path, records: &[EpisodeRecord]) -> std::io::Result<()> {
    let tmp = path.with_extension("jsonl.tmp");
    let mut body = String::new();
    for r in records {
        body.push_str(&r.to_line());
    }
    std::fs::write(&tmp, body).map_err(|e| named(&tmp, "cannot write", e))?;
    std::fs::rename(&tmp, path).map_err(|e| named(path, "cannot replace", e))
}

/// Appends one record to an open `episodes.jsonl`, flushed, so a killed run loses at most
/// the episode it was running.
pub fn append_record(file: &mut impl Write, record: &EpisodeRecord) -> std::io::Result<()> {
    file.write_all(record.to_line().as_bytes())?;
    file.flush()
}

fn named(path: &Path, what: &str, e: std::io::Error) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{what} {}: {e}", path.display()))
}

impl EpisodeRecord {
    /// The record as one JSON line, newline included.
    pub fn to_line(&self) -> String {
        // A record holds only strings, numbers and maps of them: it always serialises.
        serde_json::to_string(self).unwrap_or_default() + "\n"
    }
}

/// The summary of a set of records.
pub fn summarise(split: &str, label: &str, records: &[EpisodeRecord]) -> Summary {
    let mut per_category = BTreeMap::new();
    for cat in records.iter().map(|r| r.goal_category.clone()).collect::<std::collections::BTreeSet<_>>() {
        per_category.insert(cat.clone(), means(records.iter().filter(|r| r.goal_category == cat)));
    }
    Summary { split: split.to_string(), agent: label.to_string(), overall: means(records.iter()), per_category }
}
