//! The page of one run (`topvnav report RUN`), section by section: the notes a reader must
//! see first (fallbacks, the detector's silence, a forced stop that counts), the summary,
//! the plots, the sortable table of episodes, one section per episode (its trajectory and
//! every saved decision), and the configuration.

use super::plots::{bar_chart, hbar_chart, histogram};
use super::{episode_url, esc, failure_cause, failure_counts, summary_table, Run, SORT_JS, STYLE};
use anyhow::Result;
use plotters::style::RGBColor;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use topvnav_eval::{EpisodeRecord, Summary};

/// The page of `run`.
pub fn report_one(run: &Run) -> Result<String> {
    let s = &run.summary;
    let mut h = format!(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>topvnav report: {} on {}</title><style>{STYLE}</style></head><body><h1>{} on {}</h1>",
        esc(&s.agent),
        esc(&s.split),
        esc(&s.agent),
        esc(&s.split)
    );
    h.push_str(&notes(s));
    let _ = write!(h, "<h2 id=\"summary\">Summary</h2>{}", summary_table(s));
    h.push_str(&plots(run)?);
    h.push_str(&episode_table(&run.records));
    for (k, r) in run.records.iter().enumerate() {
        h.push_str(&episode_section(k, r, &run.dir));
    }
    let _ = write!(h, "<h2>Configuration</h2><pre>{}</pre><script>{SORT_JS}</script></body></html>", esc(&run.config));
    Ok(h)
}

/// What the reader must know before the numbers: how often the model and the detector did
/// not answer, and whether a forced stop counted.
fn notes(s: &Summary) -> String {
    let mut h = format!(
        "<p class=\"calls\">Reasoner questions: {}; answered by the built-in reasoner because the model failed: {} ({:.1}%).</p>",
        s.reasoner_calls,
        s.model_fallbacks,
        100.0 * s.fallback_share
    );
    let _ = write!(
        h,
        "<p class=\"calls\">Detector frames: {}; with no answer from the detector: {} ({:.1}%).</p>",
        s.detector_frames,
        s.detector_failed_frames,
        100.0 * s.detector_failure_share
    );
    for note in s.model_notes() {
        let class = if s.model_answered == Some(false) { "bad" } else { "calls" };
        let _ = write!(h, "<p class=\"{class}\">{}</p>", esc(&note));
    }
    if s.forced_stop_counts {
        h.push_str("<p class=\"bad\"><b>The step budget's forced stop was judged as a stop (sim.success.forced_stop_counts = true): successes include episodes the agent never ended itself.</b></p>");
    }
    for w in s.warnings() {
        let _ = write!(h, "<p class=\"bad\"><b>{}</b></p>", esc(&w));
    }
    h
}

/// SR and SPL per category, the SPL and episode-length distributions, failure causes.
fn plots(run: &Run) -> Result<String> {
    let s = &run.summary;
    let cats: Vec<String> = s.per_category.keys().cloned().collect();
    let sr: Vec<f64> = s.per_category.values().map(|m| m.sr).collect();
    let spl: Vec<f64> = s.per_category.values().map(|m| m.spl).collect();
    let mut h = String::from("<h2>Plots</h2><div class=\"plots\">");
    h.push_str(&bar_chart(
        "SR and SPL per category",
        &cats,
        &[("SR", sr, RGBColor(60, 160, 90)), ("SPL", spl, RGBColor(70, 110, 200))],
        1.05,
    )?);
    let spls: Vec<f64> = run.records.iter().map(|r| r.metrics.spl).collect();
    h.push_str(&histogram("SPL of all episodes", &spls, 0.0, 1.0, 10)?);
    let steps: Vec<f64> = run.records.iter().map(|r| r.metrics.steps as f64).collect();
    h.push_str(&histogram("Episode length (steps)", &steps, 0.0, 500.0, 10)?);
    let causes = failure_counts(&run.records);
    let names: Vec<String> = causes.iter().map(|(c, _)| c.to_string()).collect();
    let counts: Vec<f64> = causes.iter().map(|(_, n)| *n as f64).collect();
    h.push_str(&hbar_chart("Failure causes (episodes)", &names, &counts, RGBColor(200, 80, 60))?);
    h.push_str("</div>");
    Ok(h)
}

/// The sortable table of every episode, each row linking to its section.
fn episode_table(records: &[EpisodeRecord]) -> String {
    let mut h = String::from("<h2>Episodes</h2><table class=\"sortable episodes\"><thead><tr><th>episode</th><th>goal</th><th>success</th><th>SPL</th><th>soft SPL</th><th>DTG (m)</th><th>steps</th><th>path (m)</th><th>geodesic (m)</th><th>decisions</th><th>fallbacks</th><th>failure cause</th></tr></thead><tbody>");
    for (k, r) in records.iter().enumerate() {
        let m = &r.metrics;
        let fb: u32 = r.fallbacks.values().sum();
        let number = |v: f64, digits: usize| format!("<td data-value=\"{v:.6}\">{v:.digits$}</td>");
        let _ = write!(
            h,
            "<tr><td><a href=\"#{}\">{}</a></td><td>{}</td><td data-value=\"{}\" class=\"{}\">{}</td>{}{}{}<td>{}</td>{}{}<td>{}</td><td>{}</td><td>{}</td></tr>",
            anchor(k),
            esc(&r.episode_id),
            esc(&r.goal_category),
            u8::from(m.success),
            if m.success { "ok" } else { "bad" },
            if m.success { "yes" } else { "no" },
            number(m.spl, 3),
            number(m.soft_spl, 3),
            number(m.distance_to_goal, 2),
            m.steps,
            number(m.path_length, 2),
            number(m.geodesic_distance, 2),
            r.decisions,
            fb,
            failure_cause(r).unwrap_or(""),
        );
    }
    h.push_str("</tbody></table>");
    h
}

/// The section id of the `k`-th episode: a number, so that no episode id can break out of
/// the attribute or collide with another.
fn anchor(k: usize) -> String {
    format!("ep-{k}")
}

/// One episode: its numbers, its trajectory, and every decision saved for it.
fn episode_section(k: usize, r: &EpisodeRecord, run_dir: &Path) -> String {
    let m = &r.metrics;
    let mut h = format!(
        "<section id=\"{}\"><h3>{} — find a {}: {}</h3>",
        anchor(k),
        esc(&r.episode_id),
        esc(&r.goal_category),
        if m.success { "success" } else { "failure" }
    );
    let fallbacks = if r.fallbacks.is_empty() {
        String::new()
    } else {
        let list: Vec<String> = r.fallbacks.iter().map(|(k, n)| format!("{k}: {n}")).collect();
        esc(&format!(", fallbacks {}", list.join(", ")))
    };
    let _ = write!(
        h,
        "<p>SPL {:.3}, soft SPL {:.3}, {} steps, walked {:.2} m (shortest {:.2} m), ended {:.2} m from the goal, {} collisions, {} decisions, {} reasoner calls{fallbacks}.</p>",
        m.spl, m.soft_spl, m.steps, m.path_length, m.geodesic_distance, m.distance_to_goal, r.collisions, r.decisions, r.reasoner_calls,
    );
    let rel = episode_url(&r.episode_id);
    let dir = topvnav_eval::episode_dir(run_dir, &r.episode_id);
    if dir.join("trajectory.png").exists() {
        let _ = write!(h, "<figure><img src=\"{rel}/trajectory.png\" alt=\"trajectory\"><figcaption>trajectory over the ground-truth plan (green: start, blue: path, orange: moving locations, red: goal objects)</figcaption></figure>");
    }
    for d in decision_files(&dir) {
        h.push_str(&decision(&d, &dir, &rel));
    }
    h.push_str("</section>");
    h
}

/// The decisions saved in an episode's folder, in order.
fn decision_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok())
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name().is_some_and(|n| {
                        let n = n.to_string_lossy();
                        n.starts_with("decision-") && n.ends_with(".json")
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// One decision: its pictures (AVPG map, DMS view, value map), its answers, and the
/// prompts and raw replies.
fn decision(file: &Path, dir: &Path, rel: &str) -> String {
    let stem = file.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let json: serde_json::Value = topvnav_files::read_own_text(file, topvnav_files::Kind::Decision)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let mut h = format!("<h4>{} (step {})</h4><div class=\"strip\">", esc(&stem), esc(&json["step"].to_string()));
    for (suffix, caption) in [
        ("avpg", "AVPG map".to_string()),
        ("dms", format!("DMS view, f_scale {:.2}", json["zoom"]["zoom"]["scale"].as_f64().unwrap_or(1.0))),
        ("value", "PTD value map and moving location".to_string()),
    ] {
        let picture = format!("{stem}.{suffix}.png");
        if dir.join(&picture).exists() {
            let _ = write!(
                h,
                "<figure><img src=\"{rel}/{}\" alt=\"{suffix}\"><figcaption>{}</figcaption></figure>",
                esc(&picture.replace('%', "%25")),
                esc(&caption)
            );
        }
    }
    h.push_str("</div>");
    let answers = serde_json::json!({ "region": json["region"]["answer"], "target": json["target"]["answer"], "scores": json["scores"]["answer"], "goal": json["goal"], "fallback": json["fallback"] });
    let _ = write!(h, "<pre>{}</pre>", esc(&serde_json::to_string_pretty(&answers).unwrap_or_default()));
    for key in ["region", "target"] {
        if let Some(p) = json[key]["prompt"].as_str() {
            let raw = json[key]["raw"].as_str().unwrap_or("");
            let _ = write!(
                h,
                "<details><summary>{key}: prompt and raw reply</summary><pre>{}</pre><pre>{}</pre></details>",
                esc(p),
                esc(raw)
            );
        }
    }
    h
}
