//! Episode records and summaries: the `episodes.jsonl` and `summary.json` every topvnav
//! evaluation writes (`topvnav eval`, the Python habitat-lab runner), and how an
//! interrupted run is read back to resume it.

use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashSet};
use std::io::Write;
use std::path::Path;
use topvnav_core::reasoning::reasoner::Legibility;
use topvnav_sim::env::EndReason;
use topvnav_sim::metrics::{number_or_null, EpisodeMetrics};

/// One finished episode, as written to `episodes.jsonl`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// Episode id.
    pub episode_id: String,
    /// Scene reference.
    pub scene: String,
    /// Goal category.
    pub goal_category: String,
    /// Success, SPL, soft SPL, distance to goal, steps, path length and ℓ, as habitat-lab
    /// measures them (written as fields of the record itself).
    #[serde(flatten)]
    pub metrics: EpisodeMetrics,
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
    /// The model's questions that failed with an HTTP error, by status (absent when none).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub http_statuses: BTreeMap<String, u32>,
    /// Detector failures by cause (`timeout`, `http_error`, `transport`, `unusable_reply`);
    /// each such frame had no detections.
    #[serde(default)]
    pub detector_failures: BTreeMap<String, u32>,
    /// Frames the detector was asked about.
    #[serde(default)]
    pub detector_frames: u32,
    /// Frames the detector gave no answer for (each failure above but the cut notes).
    #[serde(default)]
    pub detector_failed_frames: u32,
    /// Seconds in the simulator (physics and rendering).
    #[serde(default)]
    #[serde(deserialize_with = "number_or_null")]
    pub seconds_sim: f64,
    /// Seconds the agent computed (mapping, detection, planning, decisions), its waits on
    /// a model server excluded.
    #[serde(default)]
    #[serde(deserialize_with = "number_or_null")]
    pub seconds_agent: f64,
    /// Seconds the agent waited on a model server (0 for the built-in reasoners).
    #[serde(default)]
    #[serde(deserialize_with = "number_or_null")]
    pub seconds_model: f64,
    /// Wall-clock seconds the episode took.
    #[serde(deserialize_with = "number_or_null")]
    pub seconds: f64,
    /// First step at which the goal was in view (privileged, for failure analysis).
    #[serde(default)]
    pub goal_seen_step: Option<usize>,
    /// The agent stopped claiming a goal instance that was a false detection: it failed and
    /// its last frame showed no goal (privileged, for failure analysis).
    #[serde(default)]
    pub stopped_at_false_detection: bool,
    /// Whether the agent's stop was its claim to be at a goal instance (`false`: a search
    /// that ran out of places to look); absent in records written before it was kept.
    #[serde(default)]
    pub claimed_goal: Option<bool>,
    /// Goal instances the agent forgot because later frames contradicted them.
    #[serde(default)]
    pub goals_forgotten: u32,
    /// How the agent's navigation went, as it saw it: when it first detected and believed
    /// the goal, how often it found no place to approach it from, why it stopped, the most
    /// collisions at one place (absent in records written before it was kept).
    #[serde(default)]
    pub navigation: topvnav_core::acting::agent::Navigation,
    /// What a picture-reading reasoner read of the images of its PTD questions
    /// (`--reasoner reader`); absent for the others.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub legibility: Option<Legibility>,
    /// The scene's semantic instances whose annotated names mean none of topvnav's
    /// categories, so that no detector saw them (habitat-sim's scenes; absent when 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub unmapped_instances: u32,
}

fn is_zero(n: &u32) -> bool {
    *n == 0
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
    /// Questions asked of the reasoner over all episodes.
    #[serde(default)]
    pub reasoner_calls: u64,
    /// Questions the built-in reasoner answered because the asked one (a model) failed
    /// ([`MODEL_FAILURES`]).
    #[serde(default)]
    pub model_fallbacks: u64,
    /// `model_fallbacks / reasoner_calls` (0 without calls): above [`FALLBACK_WARNING`], the
    /// run's numbers are largely the built-in reasoner's, whatever its label says.
    #[serde(default)]
    pub fallback_share: f64,
    /// Frames the detector was asked about, over all episodes.
    #[serde(default)]
    pub detector_frames: u64,
    /// Frames it gave no answer for (those frames had no detections).
    #[serde(default)]
    pub detector_failed_frames: u64,
    /// `detector_failed_frames / detector_frames` (0 without frames): above
    /// [`FALLBACK_WARNING`], the agent mostly saw nothing, whatever its detector's name.
    #[serde(default)]
    pub detector_failure_share: f64,
    /// Whether the step budget's forced stop was judged as a stop (the opt-in
    /// `sim.success.forced_stop_counts`): such a run's successes include episodes the agent
    /// never ended itself, unlike habitat-lab's and the paper's.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub forced_stop_counts: bool,
    /// The images' legibility over all episodes, for a picture-reading reasoner.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub legibility: Option<Legibility>,
    /// The model's failures by cause ([`MODEL_FAILURES`]), over all episodes (absent when
    /// none).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub model_failures: BTreeMap<String, u64>,
    /// The model's questions that failed with an HTTP error, by status (absent when none).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub http_statuses: BTreeMap<String, u64>,
    /// For a run that asks a model server: whether the model answered, i.e. at most half of
    /// its questions fell back ([`MODEL_ANSWERED_SHARE`]); absent for the built-in reasoners.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_answered: Option<bool>,
    /// What the server said when it refused structured answers (`response_format`): the
    /// run's questions were then asked for free text (absent when it did not refuse).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub structured_refused: Option<String>,
}

/// The fallback causes that mean the model did not answer: what [`Summary::fallback_share`]
/// counts (TopV-Nav's own hand-overs to the nearest frontier are not among them).
pub const MODEL_FAILURES: [&str; 8] =
    ["timeout", "http_error", "transport", "unusable_reply", "circuit_open", "redirect", "truncated", "reasoning_only"];

/// The fallback share above which a model run is marked `"model_answered": false`.
pub const MODEL_ANSWERED_SHARE: f64 = 0.5;

/// The fallback share above which a run warns that the model mostly did not answer.
pub const FALLBACK_WARNING: f64 = 0.05;

/// Questions and model fallbacks of one record.
pub fn model_fallbacks(r: &EpisodeRecord) -> (u64, u64) {
    let fb = r.fallbacks.iter().filter(|(k, _)| MODEL_FAILURES.contains(&k.as_str())).map(|(_, n)| u64::from(*n)).sum();
    (u64::from(r.reasoner_calls), fb)
}

impl Summary {
    /// The warning of a run whose detector mostly did not answer, if it is one.
    pub fn detector_warning(&self) -> Option<String> {
        (self.detector_failure_share > FALLBACK_WARNING).then(|| {
            format!(
                "warning: the detector gave no answer for {} of {} frames ({:.1}%; see the detector_failures of episodes.jsonl); those frames had no detections",
                self.detector_failed_frames,
                self.detector_frames,
                100.0 * self.detector_failure_share
            )
        })
    }

    /// Every warning the summary holds, one line each.
    pub fn warnings(&self) -> Vec<String> {
        self.fallback_warning().into_iter().chain(self.detector_warning()).collect()
    }

    /// What to know about a model run's answers, one line each: whether the model answered
    /// (`model_answered`), and whether the server refused structured answers; nothing for
    /// the built-in reasoners.
    pub fn model_notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        match self.model_answered {
            Some(true) => notes.push(format!(
                "model answered: yes ({:.1}% of {} questions fell back to the built-in reasoner)",
                100.0 * self.fallback_share,
                self.reasoner_calls
            )),
            Some(false) => notes.push(format!(
                "model answered: NO: {:.1}% of {} questions fell back to the built-in reasoner (more than {:.0}%); these numbers are the built-in reasoner's, not the model's",
                100.0 * self.fallback_share,
                self.reasoner_calls,
                100.0 * MODEL_ANSWERED_SHARE
            )),
            None => {}
        }
        if let Some(words) = &self.structured_refused {
            notes.push(format!("the server refused structured answers ({words}): questions were asked for free text"));
        }
        notes
    }

    /// The warning of a run whose model mostly did not answer, if it is one, naming the
    /// main cause (and, for HTTP errors, the main status).
    pub fn fallback_warning(&self) -> Option<String> {
        (self.fallback_share > FALLBACK_WARNING).then(|| {
            let top = |m: &BTreeMap<String, u64>| m.iter().max_by_key(|(k, n)| (**n, std::cmp::Reverse(*k))).map(|(k, n)| (k.clone(), *n));
            let cause = match top(&self.model_failures) {
                Some((c, n)) if c == "http_error" => match top(&self.http_statuses) {
                    Some((s, m)) => format!("; mostly http_error: {n}, {m} of them HTTP {s}"),
                    None => format!("; mostly http_error: {n}"),
                },
                Some((c, n)) => format!("; mostly {c}: {n}"),
                None => String::new(),
            };
            format!(
                "warning: {} of {} questions ({:.1}%) were answered by the built-in reasoner because the model failed{cause} (see the fallbacks of episodes.jsonl); these results are not the model's",
                self.model_fallbacks,
                self.reasoner_calls,
                100.0 * self.fallback_share
            )
        })
    }
}

fn means<'a>(records: impl Iterator<Item = &'a EpisodeRecord>) -> Means {
    let mut m = Means::default();
    for r in records {
        m.episodes += 1;
        m.sr += f64::from(u8::from(r.metrics.success));
        m.spl += r.metrics.spl;
        m.soft_spl += r.metrics.soft_spl;
        m.distance_to_goal += r.metrics.distance_to_goal;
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

/// The folder name of an episode's files under `OUT/maps/`: letters, digits and `-` as they
/// are, `/` as `_`, every other byte as `%XX`. Distinct ids get distinct names (`a/b` is
/// `a_b`, `a_b` is `a%5Fb`) and no name leaves its folder (`..` is `%2E%2E`). A name that
/// would be longer than [`MAX_FOLDER_NAME`] is its first part and `~` and a hash of the whole
/// id (`~` never appears otherwise: it is written `%7E`), so every file system takes it.
pub fn episode_dir_name(id: &str) -> String {
    let mut out = String::with_capacity(id.len());
    for b in id.bytes() {
        match b {
            b'a'..=b'z' | b'A'..=b'Z' | b'0'..=b'9' | b'-' => out.push(char::from(b)),
            b'/' => out.push('_'),
            _ => out.push_str(&format!("%{b:02X}")),
        }
    }
    if out.is_empty() {
        // The one short name with a `~`: no other id's name is `~` (a lone `~` is `%7E`).
        out.push('~');
    }
    if out.len() > MAX_FOLDER_NAME {
        use sha2::Digest;
        let hash: String = sha2::Sha256::digest(id.as_bytes()).iter().take(8).map(|b| format!("{b:02x}")).collect();
        // The encoding is ASCII, so any byte offset is a character boundary.
        out.truncate(MAX_FOLDER_NAME - 17);
        out.push('~');
        out.push_str(&hash);
    }
    out
}

/// The longest episode folder name, bytes (file systems allow 255).
pub const MAX_FOLDER_NAME: usize = 120;

/// The folder of an episode's files (trajectory, decisions, animation) in the run folder `out`.
pub fn episode_dir(out: &Path, id: &str) -> std::path::PathBuf {
    out.join("maps").join(episode_dir_name(id))
}

/// One line of an `episodes.jsonl` that could not be used.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    /// Its line number, from 1.
    pub line: usize,
    /// Its bytes, as found (without the newline).
    pub bytes: Vec<u8>,
    /// Why it was not used.
    pub reason: String,
}

/// What reading an `episodes.jsonl` found: the usable records, in file order, and every line
/// that was not used.
#[derive(Debug, Clone, Default)]
pub struct Loaded {
    /// The records, the first of each episode id.
    pub records: Vec<EpisodeRecord>,
    /// Unreadable lines and repeated ids, in file order.
    pub rejected: Vec<Rejected>,
    /// Whether the last line is incomplete: unreadable and without its newline, as a run
    /// killed in the middle of a write leaves it (it is also in `rejected`).
    pub torn_tail: bool,
    /// Whether the file ends without a newline after its last line.
    pub missing_newline: bool,
}

impl Loaded {
    /// The rejected lines other than a torn tail: what a resuming run moves aside.
    pub fn unreadable(&self) -> Vec<&Rejected> {
        let torn = self.rejected.last().filter(|_| self.torn_tail).map(|r| r.line);
        self.rejected.iter().filter(|r| Some(r.line) != torn).collect()
    }

    /// A warning naming how many lines of `path` were not used and why, if any were.
    pub fn warning(&self, path: &Path) -> Option<String> {
        let bad = self.unreadable();
        let mut parts = Vec::new();
        if !bad.is_empty() {
            let first = bad[0];
            parts.push(format!(
                "{} unreadable or repeated line(s) left out (first: line {}, {})",
                bad.len(),
                first.line,
                first.reason
            ));
        }
        if self.torn_tail {
            parts.push("an incomplete last line (a run killed mid-write) left out".to_string());
        }
        (!parts.is_empty()).then(|| format!("warning: {}: {}", path.display(), parts.join("; ")))
    }
}

/// Reads the records of an `episodes.jsonl` without ever writing to it (a missing file has
/// none). Lines are read as bytes, so one bad byte costs one line, not the file; a line that
/// does not parse, or repeats an episode id, is reported in [`Loaded::rejected`].
pub fn read_records(path: &Path) -> std::io::Result<Loaded> {
    let bytes = match topvnav_files::read_own(path, topvnav_files::Kind::Records) {
        Ok(b) => b,
        Err(e) if e.is_not_found() => return Ok(Loaded::default()),
        Err(e) => return Err(file_error(e)),
    };
    let mut out = Loaded { missing_newline: !bytes.is_empty() && !bytes.ends_with(b"\n"), ..Loaded::default() };
    let mut seen = HashSet::new();
    let lines: Vec<&[u8]> = bytes.split(|b| *b == b'\n').collect();
    let last = lines.len().saturating_sub(1);
    for (i, line) in lines.iter().enumerate() {
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let reject = |reason: String| Rejected { line: i + 1, bytes: line.to_vec(), reason };
        match serde_json::from_slice::<EpisodeRecord>(line) {
            Ok(r) if seen.insert(r.episode_id.clone()) => out.records.push(r),
            Ok(r) => out.rejected.push(reject(format!("episode {} is already recorded above", r.episode_id))),
            Err(e) => {
                if i == last && out.missing_newline {
                    out.torn_tail = true;
                }
                out.rejected.push(reject(e.to_string()));
            }
        }
    }
    Ok(out)
}

/// Makes `path` safe to resume into, for `topvnav eval` alone: a torn last line is dropped
/// (the episode it was writing runs again), a missing final newline is added, and every other
/// unreadable or repeated line is moved to `episodes.rejected.jsonl` beside it, so nothing is
/// deleted. Returns what was read, for the warning.
pub fn repair_for_resume(path: &Path) -> std::io::Result<Loaded> {
    let loaded = read_records(path)?;
    let moved = loaded.unreadable();
    if !moved.is_empty() {
        let aside = path.with_file_name("episodes.rejected.jsonl");
        let mut f = topvnav_files::open_append(&aside).map_err(file_error)?;
        for r in &moved {
            f.write_all(&r.bytes).and_then(|_| f.write_all(b"\n")).map_err(|e| named(&aside, "cannot write", e))?;
        }
        f.sync_all().map_err(|e| named(&aside, "cannot write", e))?;
    }
    if !moved.is_empty() || loaded.torn_tail || loaded.missing_newline {
        write_records(path, &loaded.records)?;
    }
    Ok(loaded)
}

/// Reads finished episodes for a reader (`report`, `merge`): never writes; unreadable lines
/// are left out with a warning on standard error.
pub fn load_finished(path: &Path) -> std::io::Result<Vec<EpisodeRecord>> {
    let loaded = read_records(path)?;
    if let Some(w) = loaded.warning(path) {
        eprintln!("{w}");
    }
    Ok(loaded.records)
}

/// Writes `records` as `path` (through a temporary file and a rename, so a reader never
/// sees half a file and a link at `path` is refused, never written through).
pub fn write_records(path: &Path, records: &[EpisodeRecord]) -> std::io::Result<()> {
    let mut body = String::new();
    for r in records {
        body.push_str(&r.to_line());
    }
    topvnav_files::write_atomic(path, body.as_bytes()).map_err(file_error)
}

/// A file error as an I/O error with the same words (they name the file).
pub fn file_error(e: topvnav_files::FileError) -> std::io::Error {
    let kind = match &e {
        topvnav_files::FileError::Io { source, .. } => source.kind(),
        _ => std::io::ErrorKind::InvalidData,
    };
    std::io::Error::new(kind, e.to_string())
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

/// Where an episode's time went, seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timing {
    /// In the simulator (physics and rendering).
    pub sim: f64,
    /// In the agent (mapping, detection, planning, decisions), its waits on a model server
    /// included.
    pub agent: f64,
    /// Wall clock, the whole episode.
    pub total: f64,
}

/// The record of an episode: what its environment measured (`outcome`) and what `agent`
/// counted, with its timing; the one place every runner builds it.
pub fn record_of(
    outcome: crate::run::Outcome,
    agent: &topvnav_core::acting::agent::Agent,
    timing: Timing,
) -> EpisodeRecord {
    let stats = agent.selector().stats();
    EpisodeRecord {
        episode_id: outcome.episode_id,
        scene: outcome.scene,
        goal_category: outcome.goal_category,
        metrics: outcome.metrics,
        collisions: outcome.collisions,
        end_reason: outcome.end_reason,
        decisions: agent.decisions,
        reasoner_calls: stats.calls,
        fallbacks: stats.fallbacks,
        http_statuses: stats.http_statuses,
        detector_failures: agent.detector_failures.clone(),
        detector_frames: agent.detector_frames,
        detector_failed_frames: agent.detector_failed_frames,
        seconds_sim: timing.sim,
        seconds_agent: (timing.agent - stats.seconds_model).max(0.0),
        seconds_model: stats.seconds_model,
        seconds: timing.total,
        goal_seen_step: outcome.goal_seen_step,
        stopped_at_false_detection: outcome.stopped_at_false_detection,
        claimed_goal: Some(agent.stopped_at_goal),
        goals_forgotten: agent.forgotten,
        navigation: agent.navigation,
        legibility: stats.legibility,
        unmapped_instances: outcome.unmapped_instances,
    }
}

/// The summary of a set of records.
pub fn summarise(split: &str, label: &str, records: &[EpisodeRecord]) -> Summary {
    let mut per_category = BTreeMap::new();
    for cat in records.iter().map(|r| r.goal_category.clone()).collect::<std::collections::BTreeSet<_>>() {
        per_category.insert(cat.clone(), means(records.iter().filter(|r| r.goal_category == cat)));
    }
    let (calls, fallbacks) = records.iter().map(model_fallbacks).fold((0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let frames: u64 = records.iter().map(|r| u64::from(r.detector_frames)).sum();
    let failed: u64 = records.iter().map(|r| u64::from(r.detector_failed_frames)).sum();
    let (mut model_failures, mut http_statuses) = (BTreeMap::new(), BTreeMap::new());
    for r in records {
        for (k, n) in r.fallbacks.iter().filter(|(k, _)| MODEL_FAILURES.contains(&k.as_str())) {
            *model_failures.entry(k.clone()).or_default() += u64::from(*n);
        }
        for (k, n) in &r.http_statuses {
            *http_statuses.entry(k.clone()).or_default() += u64::from(*n);
        }
    }
    Summary {
        split: split.to_string(),
        agent: label.to_string(),
        overall: means(records.iter()),
        per_category,
        reasoner_calls: calls,
        model_fallbacks: fallbacks,
        fallback_share: if calls > 0 { fallbacks as f64 / calls as f64 } else { 0.0 },
        detector_frames: frames,
        detector_failed_frames: failed,
        detector_failure_share: if frames > 0 { failed as f64 / frames as f64 } else { 0.0 },
        forced_stop_counts: false,
        legibility: records.iter().filter_map(|r| r.legibility).reduce(|mut a, b| {
            a.add(&b);
            a
        }),
        model_failures,
        http_statuses,
        model_answered: None,
        structured_refused: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(id: &str, spl: &str) -> String {
        format!(
            "{{\"episode_id\":\"{id}\",\"scene\":\"seed:1\",\"goal_category\":\"bed\",\"success\":true,\"spl\":{spl},\"soft_spl\":0.5,\"distance_to_goal\":0.0,\"steps\":10,\"path_length\":2.0,\"geodesic_distance\":1.5,\"collisions\":0,\"end_reason\":\"stop\",\"seconds\":0.1}}"
        )
    }

    fn tmp(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("topvnav-record-{name}-{}", std::process::id()));
        std::fs::remove_dir_all(&d).ok();
        std::fs::create_dir_all(&d).unwrap();
        d.join("episodes.jsonl")
    }

    /// Four good records among a garbage line, a string where a number belongs, an invalid
    /// UTF-8 byte, a repeated id and a torn tail.
    fn hostile_file() -> Vec<u8> {
        let mut b = Vec::new();
        for l in [line("a", "0.5"), "garbage {".into(), line("b", "\"high\""), line("c", "0.25")] {
            b.extend_from_slice(l.as_bytes());
            b.push(b'\n');
        }
        let mut bad = line("d", "0.5").into_bytes();
        bad[20] = 0xFF; // inside the scene string
        b.extend_from_slice(&bad);
        b.push(b'\n');
        for l in [line("e", "null"), line("a", "0.9"), line("f", "0.75")] {
            b.extend_from_slice(l.as_bytes());
            b.push(b'\n');
        }
        b.extend_from_slice(&line("g", "0.1").as_bytes()[..40]);
        b
    }

    #[test]
    fn episode_folders_are_distinct_and_stay_inside_the_run() {
        assert_eq!(episode_dir_name("val/001-2"), "val_001-2");
        assert_eq!(episode_dir_name("a/b"), "a_b");
        assert_eq!(episode_dir_name("a_b"), "a%5Fb");
        assert_eq!(episode_dir_name(".."), "%2E%2E");
        assert_eq!(episode_dir_name("<img src=x>"), "%3Cimg%20src%3Dx%3E");
        assert_eq!(episode_dir_name(""), "~");
        assert_eq!(episode_dir_name("\u{0}"), "%00");
        // A long id gets a bounded name: a readable start, `~` and a hash of the whole id.
        let long = "x".repeat(300);
        let name = episode_dir_name(&long);
        assert_eq!(name.len(), MAX_FOLDER_NAME);
        assert!(name.starts_with(&"x".repeat(100)) && name.as_bytes()[MAX_FOLDER_NAME - 17] == b'~', "{name}");
        assert_ne!(episode_dir_name(&format!("{long}y")), name, "the hash tells long ids apart");
        assert_eq!(episode_dir_name("~"), "%7E");
        let out = Path::new("/runs/r");
        for id in ["..", "../..", "/etc/passwd", "a/../../b", "C:\\x"] {
            let d = episode_dir(out, id);
            assert_eq!(d.parent(), Some(out.join("maps").as_path()), "{id}: {d:?}");
            assert!(d
                .components()
                .all(|c| matches!(c, std::path::Component::Normal(_) | std::path::Component::RootDir)));
        }
    }

    proptest::proptest! {
        /// No two ids share a folder, whatever they hold (empty, control characters, `~`,
        /// `%`, hundreds of bytes), and every name is one plain component of bounded length.
        #[test]
        fn episode_folders_are_injective(ids in proptest::collection::vec(
            proptest::prop_oneof![
                proptest::string::string_regex("[a-z_/~%.\\x00-\\x1f]{0,6}").unwrap(),
                proptest::string::string_regex(".{0,8}").unwrap(),
                proptest::string::string_regex("[ab]{110,130}").unwrap(),
            ],
            1..40,
        )) {
            let mut seen = std::collections::HashMap::new();
            for id in ids.iter().chain([&String::new(), &"\u{0}".to_string()]) {
                let name = episode_dir_name(id);
                proptest::prop_assert!(name.len() <= MAX_FOLDER_NAME && !name.is_empty());
                proptest::prop_assert!(!name.contains('/') && name != "." && name != "..");
                if let Some(other) = seen.insert(name.clone(), id.clone()) {
                    proptest::prop_assert_eq!(&other, id, "{} and {} share {}", other, id, name);
                }
            }
        }
    }

    #[test]
    fn readers_never_write_and_lose_only_the_bad_lines() {
        let path = tmp("read");
        let bytes = hostile_file();
        std::fs::write(&path, &bytes).unwrap();
        let loaded = read_records(&path).unwrap();
        let ids: Vec<&str> = loaded.records.iter().map(|r| r.episode_id.as_str()).collect();
        assert_eq!(ids, ["a", "c", "e", "f"]);
        // The metric written as null (a NaN) reads back, so the episode is not run again.
        assert!(loaded.records[2].metrics.spl.is_nan());
        // Lines 2 (garbage), 3 (a string for a number), 5 (the bad byte), 7 (a repeat) and the torn 9th.
        let lines: Vec<usize> = loaded.rejected.iter().map(|r| r.line).collect();
        assert_eq!(lines, [2, 3, 5, 7, 9]);
        assert!(loaded.torn_tail && loaded.missing_newline);
        let w = loaded.warning(&path).unwrap();
        assert!(w.contains("4 unreadable or repeated line(s)") && w.contains("incomplete last line"), "{w}");
        assert_eq!(load_finished(&path).unwrap().len(), 4);
        assert_eq!(std::fs::read(&path).unwrap(), bytes, "a reader never writes");
    }

    #[test]
    fn resuming_moves_bad_lines_aside_and_drops_only_a_torn_tail() {
        let path = tmp("repair");
        std::fs::write(&path, hostile_file()).unwrap();
        let loaded = repair_for_resume(&path).unwrap();
        assert_eq!(loaded.records.len(), 4);
        let again = read_records(&path).unwrap();
        assert_eq!(again.records.len(), 4);
        assert!(again.rejected.is_empty() && !again.missing_newline);
        // The four bad lines are kept beside, byte for byte; the torn tail is gone.
        let aside = std::fs::read(path.with_file_name("episodes.rejected.jsonl")).unwrap();
        let aside: Vec<&[u8]> = aside.split(|b| *b == b'\n').filter(|l| !l.is_empty()).collect();
        assert_eq!(aside.len(), 4);
        assert_eq!(aside[0], b"garbage {");
        assert!(aside[2].contains(&0xFF));
        // A file that only lacks its final newline keeps every record and gets the newline.
        let path = tmp("newline");
        std::fs::write(&path, line("a", "0.5")).unwrap();
        assert_eq!(repair_for_resume(&path).unwrap().records.len(), 1);
        assert!(std::fs::read(&path).unwrap().ends_with(b"\n"));
        // A missing file has no records.
        assert!(read_records(&path.with_file_name("none.jsonl")).unwrap().records.is_empty());
    }
}
