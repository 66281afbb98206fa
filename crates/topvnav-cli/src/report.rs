//! `topvnav report`: one self-contained HTML page per evaluation (images referenced from
//! the results folder, which travels with it), and a comparison of two runs.

use anyhow::{bail, Context, Result};
use clap::Args;
use plotters::prelude::*;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use topvnav_eval::{load_finished, EpisodeRecord, Means, Summary};

/// Draws the trajectory pictures that are missing (runs without --save-maps), in parallel.
fn draw_missing_trajectories(run: &Run) {
    use rayon::prelude::*;
    let houses = topvnav_sim::HouseCache::default();
    let agent = topvnav_sim::BodyConfig::default();
    run.records.par_iter().for_each(|r| {
        let dir = topvnav_eval::episode_dir(&run.dir, &r.episode_id);
        let (json, png) = (dir.join("trajectory.json"), dir.join("trajectory.png"));
        if png.exists() {
            return;
        }
        let Some(t) = topvnav_files::read_own_text(&json, topvnav_files::Kind::Trajectory)
            .ok()
            .and_then(|s| serde_json::from_str::<crate::eval::TrajectoryFile>(&s).ok())
        else {
            return;
        };
        if let Ok(house) = houses.get(&t.scene, Path::new("."), &agent) {
            let _ = crate::images::save_rgb(&crate::eval::trajectory_picture(&house.world, &t).image, &png);
        }
    });
}

/// Write `RUN/report.html` for one results folder, or, given two, a comparison (the table
/// of deltas per category and the episodes one run solved and the other did not).
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// One results folder (of `topvnav eval`), or two to compare.
    #[arg(required = true, num_args = 1..=2)]
    pub runs: Vec<PathBuf>,
    /// Where to write the page (default: RUN/report.html, or A/compare.html for two runs).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Do not draw missing trajectory pictures (fastest; pages link only what exists).
    #[arg(long)]
    pub no_images: bool,
}

/// A loaded results folder.
struct Run {
    dir: PathBuf,
    summary: Summary,
    records: Vec<EpisodeRecord>,
    config: String,
}

fn load(dir: &Path) -> Result<Run> {
    let path = dir.join("summary.json");
    let text = topvnav_files::read_own_text(&path, topvnav_files::Kind::Summary)
        .with_context(|| format!("is {} a results folder?", dir.display()))?;
    let summary: Summary =
        serde_json::from_str(&text).with_context(|| format!("{}: not a topvnav summary", path.display()))?;
    let records = load_finished(&dir.join("episodes.jsonl"))?;
    if records.is_empty() {
        bail!("{} has no episodes", dir.join("episodes.jsonl").display());
    }
    let config =
        topvnav_files::read_own_text(&dir.join("config.toml"), topvnav_files::Kind::Config).unwrap_or_default();
    Ok(Run { dir: dir.to_path_buf(), summary, records, config })
}

/// The failure cause of a stop claiming a goal instance that was a false detection.
pub const FALSE_STOP: &str = "stopped at a false detection";

/// The failure cause of a stop that ended a search with nothing left to explore.
pub const GAVE_UP: &str = "gave up: nothing left to explore";

/// Every failure cause [`failure_cause`] names, in the order reports list them.
pub const FAILURE_CAUSES: &[&str] = &[
    FALSE_STOP,
    GAVE_UP,
    "stopped wrongly",
    "stopped without seeing the goal",
    "saw the goal, did not reach it",
    "never saw the goal",
    "stuck",
];

/// How many episodes of `records` failed for each of [`FAILURE_CAUSES`] (zeros included,
/// so two runs list the same causes).
pub fn failure_counts(records: &[EpisodeRecord]) -> Vec<(&'static str, usize)> {
    FAILURE_CAUSES.iter().map(|c| (*c, records.iter().filter(|r| failure_cause(r) == Some(c)).count())).collect()
}

/// The failure causes of runs side by side, as text: one column per run.
pub fn failure_text(runs: &[(&str, &[EpisodeRecord])]) -> String {
    let mut t = String::from("failures by cause:\n");
    let counts: Vec<_> = runs.iter().map(|(_, r)| failure_counts(r)).collect();
    for (i, cause) in FAILURE_CAUSES.iter().enumerate() {
        let _ = write!(t, "  {cause:<32}");
        for ((name, _), c) in runs.iter().zip(&counts) {
            let _ = write!(t, "  {name} {:>4}", c[i].1);
        }
        t.push('\n');
    }
    t
}

/// Why an episode failed (None for a success), from what its record shows.
pub fn failure_cause(r: &EpisodeRecord) -> Option<&'static str> {
    if r.metrics.success {
        return None;
    }
    let at_limit = r.end_reason == topvnav_sim::env::EndReason::StepLimit;
    if r.stopped_at_false_detection {
        return Some(FALSE_STOP);
    }
    if r.end_reason == topvnav_sim::env::EndReason::Stop && r.claimed_goal == Some(false) {
        return Some(GAVE_UP);
    }
    Some(match r.goal_seen_step {
        None if !at_limit => "stopped without seeing the goal",
        None => "never saw the goal",
        Some(_) if r.collisions >= 30 => "stuck",
        Some(_) if at_limit => "saw the goal, did not reach it",
        Some(_) => "stopped wrongly",
    })
}

/// `s` escaped for HTML text and for a quoted attribute value.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;").replace('\'', "&#39;")
}

/// The relative URL of an episode's folder: its folder name ([`topvnav_eval::episode_dir_name`],
/// letters, digits, `-`, `_` and `%XX`) with `%` itself escaped, so the browser finds the
/// folder whose name it is.
fn episode_url(id: &str) -> String {
    format!("maps/{}", topvnav_eval::episode_dir_name(id).replace('%', "%25"))
}

fn pct(x: f64) -> String {
    format!("{:.1}%", 100.0 * x)
}

const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse;margin:1em 0}\
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#eef;cursor:pointer}td:first-child{text-align:left}\
.ok{color:#070}.bad{color:#a00}img{max-width:100%;border:1px solid #ddd}.strip{display:flex;gap:8px;flex-wrap:wrap}\
.strip figure{margin:0;width:380px}pre{background:#f6f6f6;padding:8px;overflow:auto;max-height:300px}\
section{border-top:2px solid #ddd;margin-top:2em}.plots{display:flex;flex-wrap:wrap;gap:12px}";

const SORT_JS: &str = "document.querySelectorAll('table.sortable th').forEach((th,i)=>th.addEventListener('click',()=>{\
const t=th.closest('table'),b=t.tBodies[0],rows=[...b.rows],asc=th.dataset.asc!=='1';th.dataset.asc=asc?'1':'0';\
rows.sort((x,y)=>{const a=x.cells[i].dataset.value??x.cells[i].textContent,c=y.cells[i].dataset.value??y.cells[i].textContent;\
const na=parseFloat(a),nc=parseFloat(c);const r=(!isNaN(na)&&!isNaN(nc))?na-nc:a.localeCompare(c);return asc?r:-r});\
rows.forEach(r=>b.appendChild(r))}));";

fn means_row(name: &str, m: &Means) -> String {
    format!(
        "<tr><td>{}</td><td data-value=\"{}\">{}</td><td data-value=\"{:.6}\">{}</td><td data-value=\"{:.6}\">{:.3}</td><td data-value=\"{:.6}\">{:.3}</td><td data-value=\"{:.6}\">{:.2}</td></tr>",
        esc(name),
        m.episodes,
        m.episodes,
        m.sr,
        pct(m.sr),
        m.spl,
        m.spl,
        m.soft_spl,
        m.soft_spl,
        m.distance_to_goal,
        m.distance_to_goal
    )
}

fn summary_table(s: &Summary) -> String {
    let mut h = String::from("<table class=\"summary\"><thead><tr><th>goal</th><th>episodes</th><th>SR</th><th>SPL</th><th>soft SPL</th><th>DTG (m)</th></tr></thead><tbody>");
    for (c, m) in &s.per_category {
        h.push_str(&means_row(c, m));
    }
    h.push_str(&means_row("all", &s.overall).replace("<tr>", "<tr id=\"overall\">"));
    h.push_str("</tbody></table>");
    h
}

fn bar_chart(title: &str, labels: &[String], series: &[(&str, Vec<f64>, RGBColor)], y_max: f64) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (560, 320)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        let n = labels.len().max(1);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(60)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..n as f64, 0.0..y_max)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let labels_owned = labels.to_vec();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(4 * n + 1)
            .x_label_formatter(&|x| {
                // Label each bar group once, at its centre.
                let k = (x - 0.5).round();
                if (x - 0.5 - k).abs() < 1e-6 && k >= 0.0 {
                    labels_owned.get(k as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .draw()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let k = series.len().max(1) as f64;
        for (si, (name, values, colour)) in series.iter().enumerate() {
            let c = *colour;
            chart
                .draw_series(values.iter().enumerate().map(|(i, v)| {
                    let x0 = i as f64 + 0.1 + 0.8 * si as f64 / k;
                    Rectangle::new([(x0, 0.0), (x0 + 0.8 / k, *v)], c.filled())
                }))
                .map_err(|e| anyhow::anyhow!("{e}"))?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], c.filled()));
        }
        if series.len() > 1 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    Ok(svg)
}

fn histogram(title: &str, values: &[f64], lo: f64, hi: f64, bins: usize) -> Result<String> {
    let mut counts = vec![0f64; bins];
    for v in values {
        let k = (((v - lo) / (hi - lo)) * bins as f64).floor().clamp(0.0, bins as f64 - 1.0) as usize;
        counts[k] += 1.0;
    }
    let labels: Vec<String> = (0..bins).map(|k| format!("{:.2}", lo + (hi - lo) * k as f64 / bins as f64)).collect();
    let max = counts.iter().copied().fold(1.0, f64::max);
    bar_chart(title, &labels, &[("episodes", counts, RGBColor(70, 110, 200))], max * 1.1)
}

fn report_one(run: &Run) -> Result<String> {
    let s = &run.summary;
    let mut h = String::new();
    let _ = write!(h, "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>topvnav report: {} on {}</title><style>{STYLE}</style></head><body>", esc(&s.agent), esc(&s.split));
    let _ = write!(h, "<h1>{} on {}</h1>", esc(&s.agent), esc(&s.split));
    let _ = write!(
        h,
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
    if s.forced_stop_counts {
        let _ = write!(h, "<p class=\"bad\"><b>The step budget's forced stop was judged as a stop (sim.success.forced_stop_counts = true): successes include episodes the agent never ended itself.</b></p>");
    }
    for w in s.warnings() {
        let _ = write!(h, "<p class=\"bad\"><b>{}</b></p>", esc(&w));
    }
    let _ = write!(h, "<h2 id=\"summary\">Summary</h2>{}", summary_table(s));
    // Plots.
    let cats: Vec<String> = s.per_category.keys().cloned().collect();
    let sr: Vec<f64> = s.per_category.values().map(|m| m.sr).collect();
    let spl: Vec<f64> = s.per_category.values().map(|m| m.spl).collect();
    let causes: BTreeMap<&str, f64> = failure_counts(&run.records).into_iter().map(|(c, n)| (c, n as f64)).collect();
    h.push_str("<h2>Plots</h2><div class=\"plots\">");
    h.push_str(&bar_chart(
        "SR and SPL per category",
        &cats,
        &[("SR", sr, RGBColor(60, 160, 90)), ("SPL", spl, RGBColor(70, 110, 200))],
        1.05,
    )?);
    h.push_str(&histogram(
        "SPL of all episodes",
        &run.records.iter().map(|r| r.metrics.spl).collect::<Vec<_>>(),
        0.0,
        1.0,
        10,
    )?);
    h.push_str(&histogram(
        "Episode length (steps)",
        &run.records.iter().map(|r| r.metrics.steps as f64).collect::<Vec<_>>(),
        0.0,
        500.0,
        10,
    )?);
    let cause_names: Vec<String> = causes.keys().map(|c| c.to_string()).collect();
    let cause_counts: Vec<f64> = causes.values().copied().collect();
    let max = cause_counts.iter().copied().fold(1.0, f64::max);
    h.push_str(&bar_chart(
        "Failure causes",
        &cause_names,
        &[("episodes", cause_counts, RGBColor(200, 80, 60))],
        max * 1.1,
    )?);
    h.push_str("</div>");
    // Episode table.
    h.push_str("<h2>Episodes</h2><table class=\"sortable episodes\"><thead><tr><th>episode</th><th>goal</th><th>success</th><th>SPL</th><th>soft SPL</th><th>DTG (m)</th><th>steps</th><th>path (m)</th><th>geodesic (m)</th><th>decisions</th><th>fallbacks</th><th>failure cause</th></tr></thead><tbody>");
    for (k, r) in run.records.iter().enumerate() {
        let fb: u32 = r.fallbacks.values().sum();
        let _ = write!(
            h,
            "<tr><td><a href=\"#{id}\">{}</a></td><td>{}</td><td data-value=\"{}\" class=\"{}\">{}</td><td data-value=\"{:.6}\">{:.3}</td><td data-value=\"{:.6}\">{:.3}</td><td data-value=\"{:.6}\">{:.2}</td><td>{}</td><td data-value=\"{:.6}\">{:.2}</td><td data-value=\"{:.6}\">{:.2}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(&r.episode_id),
            esc(&r.goal_category),
            u8::from(r.metrics.success),
            if r.metrics.success { "ok" } else { "bad" },
            if r.metrics.success { "yes" } else { "no" },
            r.metrics.spl,
            r.metrics.spl,
            r.metrics.soft_spl,
            r.metrics.soft_spl,
            r.metrics.distance_to_goal,
            r.metrics.distance_to_goal,
            r.metrics.steps,
            r.metrics.path_length,
            r.metrics.path_length,
            r.metrics.geodesic_distance,
            r.metrics.geodesic_distance,
            r.decisions,
            fb,
            failure_cause(r).unwrap_or(""),
            id = anchor(k),
        );
    }
    h.push_str("</tbody></table>");
    // Per episode.
    for (k, r) in run.records.iter().enumerate() {
        let _ = write!(
            h,
            "<section id=\"{}\"><h3>{} — find a {}: {}</h3>",
            anchor(k),
            esc(&r.episode_id),
            esc(&r.goal_category),
            if r.metrics.success { "success" } else { "failure" }
        );
        let _ = write!(
            h,
            "<p>SPL {:.3}, soft SPL {:.3}, {} steps, walked {:.2} m (shortest {:.2} m), ended {:.2} m from the goal, {} collisions, {} decisions, {} reasoner calls{}.</p>",
            r.metrics.spl,
            r.metrics.soft_spl,
            r.metrics.steps,
            r.metrics.path_length,
            r.metrics.geodesic_distance,
            r.metrics.distance_to_goal,
            r.collisions,
            r.decisions,
            r.reasoner_calls,
            if r.fallbacks.is_empty() {
                String::new()
            } else {
                let list: Vec<String> = r.fallbacks.iter().map(|(k, n)| format!("{k}: {n}")).collect();
                esc(&format!(", fallbacks {}", list.join(", ")))
            }
        );
        let rel = episode_url(&r.episode_id);
        let dir = topvnav_eval::episode_dir(&run.dir, &r.episode_id);
        if dir.join("trajectory.png").exists() {
            let _ = write!(h, "<figure><img src=\"{rel}/trajectory.png\" alt=\"trajectory\"><figcaption>trajectory over the ground-truth plan (green: start, blue: path, orange: moving locations, red: goal objects)</figcaption></figure>");
        }
        let mut decisions: Vec<PathBuf> = std::fs::read_dir(&dir)
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .map(|e| e.path())
                    .filter(|p| {
                        p.file_name().is_some_and(|n| {
                            n.to_string_lossy().starts_with("decision-") && n.to_string_lossy().ends_with(".json")
                        })
                    })
                    .collect()
            })
            .unwrap_or_default();
        decisions.sort();
        for d in decisions {
            let stem = d.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let json: serde_json::Value = topvnav_files::read_own_text(&d, topvnav_files::Kind::Decision)
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or_default();
            let _ = write!(h, "<h4>{} (step {})</h4><div class=\"strip\">", esc(&stem), esc(&json["step"].to_string()));
            for (suffix, caption) in [
                ("avpg", "AVPG map".to_string()),
                ("dms", format!("DMS view, f_scale {:.2}", json["zoom"]["zoom"]["scale"].as_f64().unwrap_or(1.0))),
                ("value", "PTD value map and moving location".to_string()),
            ] {
                let file = format!("{stem}.{suffix}.png");
                if dir.join(&file).exists() {
                    let _ = write!(
                        h,
                        "<figure><img src=\"{rel}/{}\" alt=\"{suffix}\"><figcaption>{}</figcaption></figure>",
                        esc(&file.replace('%', "%25")),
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
        }
        h.push_str("</section>");
    }
    let _ = write!(h, "<h2>Configuration</h2><pre>{}</pre>", esc(&run.config));
    let _ = write!(h, "<script>{SORT_JS}</script></body></html>");
    Ok(h)
}

/// The section id of the `k`-th episode: a number, so that no episode id can break out of
/// the attribute or collide with another.
fn anchor(k: usize) -> String {
    format!("ep-{k}")
}

fn report_compare(a: &Run, b: &Run) -> String {
    let mut h = String::new();
    let _ = write!(h, "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>topvnav: {} vs {}</title><style>{STYLE}</style></head><body>", esc(&a.summary.agent), esc(&b.summary.agent));
    let _ = write!(
        h,
        "<h1>A: {} ({}) vs B: {} ({})</h1>",
        esc(&a.summary.agent),
        esc(&a.dir.display().to_string()),
        esc(&b.summary.agent),
        esc(&b.dir.display().to_string())
    );
    if a.summary.split != b.summary.split {
        let _ = write!(h, "<p class=\"bad\">The runs are on different splits ({} and {}); only common episodes are compared below.</p>", esc(&a.summary.split), esc(&b.summary.split));
    }
    match topvnav_eval::stats::compare_records(&a.records, &b.records) {
        Some(c) => h.push_str(&paired_table(&c)),
        None => h.push_str("<p class=\"bad\">The runs have no episode in common: nothing to compare.</p>"),
    }
    h.push_str("<h2>Failures by cause</h2><table><thead><tr><th>cause</th><th>A</th><th>B</th></tr></thead><tbody>");
    for ((cause, na), (_, nb)) in failure_counts(&a.records).into_iter().zip(failure_counts(&b.records)) {
        let _ = write!(h, "<tr><td>{}</td><td>{na}</td><td>{nb}</td></tr>", esc(cause));
    }
    h.push_str("</tbody></table>");
    h.push_str("<h2>B − A per category</h2><table class=\"deltas\"><thead><tr><th>goal</th><th>ΔSR</th><th>ΔSPL</th><th>Δsoft SPL</th><th>ΔDTG (m)</th></tr></thead><tbody>");
    let cats: BTreeSet<&String> = a.summary.per_category.keys().chain(b.summary.per_category.keys()).collect();
    let empty = Means::default();
    let mut rows: Vec<(String, &Means, &Means)> = cats
        .into_iter()
        .map(|c| {
            (
                c.clone(),
                a.summary.per_category.get(c).unwrap_or(&empty),
                b.summary.per_category.get(c).unwrap_or(&empty),
            )
        })
        .collect();
    rows.push(("all".into(), &a.summary.overall, &b.summary.overall));
    for (c, ma, mb) in rows {
        let d = [mb.sr - ma.sr, mb.spl - ma.spl, mb.soft_spl - ma.soft_spl, mb.distance_to_goal - ma.distance_to_goal];
        let _ = write!(h, "<tr><td>{}</td><td data-value=\"{:.6}\">{:+.1} pts</td><td data-value=\"{:.6}\">{:+.3}</td><td data-value=\"{:.6}\">{:+.3}</td><td data-value=\"{:.6}\">{:+.2}</td></tr>", esc(&c), d[0], 100.0 * d[0], d[1], d[1], d[2], d[2], d[3], d[3]);
    }
    h.push_str("</tbody></table>");
    let bmap: BTreeMap<&str, &EpisodeRecord> = b.records.iter().map(|r| (r.episode_id.as_str(), r)).collect();
    let (mut only_a, mut only_b) = (Vec::new(), Vec::new());
    for r in &a.records {
        if let Some(o) = bmap.get(r.episode_id.as_str()) {
            match (r.metrics.success, o.metrics.success) {
                (true, false) => only_a.push(r.episode_id.clone()),
                (false, true) => only_b.push(r.episode_id.clone()),
                _ => {}
            }
        }
    }
    for (title, list, class) in
        [("Solved by A, not by B", &only_a, "only-a"), ("Solved by B, not by A", &only_b, "only-b")]
    {
        let _ = write!(h, "<h2>{title} ({})</h2><ul class=\"{class}\">", list.len());
        for id in list {
            let _ = write!(h, "<li>{}</li>", esc(id));
        }
        h.push_str("</ul>");
    }
    h.push_str("</body></html>");
    h
}

/// The paired comparison as an HTML table: B − A with its 95% bootstrap interval per metric,
/// marked when the interval excludes 0, and the McNemar test of the success counts.
fn paired_table(c: &topvnav_eval::stats::Comparison) -> String {
    let mut h = format!(
        "<h2>Paired comparison over {} common episodes</h2><p>B − A with the 95% percentile-bootstrap interval over episodes ({} resamples, seeded); <b>bold</b> where the interval excludes 0, the only case in which a difference is called real.</p><table class=\"paired\"><thead><tr><th>metric</th><th>A</th><th>B</th><th>B − A</th><th>95% interval</th><th>real?</th></tr></thead><tbody>",
        c.sr.n,
        topvnav_eval::stats::BOOTSTRAP_RESAMPLES
    );
    for (name, d, scale) in [("SR", &c.sr, 100.0), ("SPL", &c.spl, 1.0), ("soft SPL", &c.soft_spl, 1.0)] {
        let (open, close) = if d.excludes_zero() { ("<b>", "</b>") } else { ("", "") };
        let _ = write!(
            h,
            "<tr><td>{name}</td><td>{:.3}</td><td>{:.3}</td><td data-value=\"{:.6}\">{open}{:+.3}{close}</td><td>[{:+.3}, {:+.3}]</td><td>{}</td></tr>",
            d.mean_a * scale,
            d.mean_b * scale,
            d.delta,
            d.delta * scale,
            d.low * scale,
            d.high * scale,
            if d.excludes_zero() { "yes" } else { "no" }
        );
    }
    let _ = write!(
        h,
        "</tbody></table><p>SR in points. Solved by A only: {}, by B only: {}; exact McNemar p = {:.4}.</p>",
        c.a_only, c.b_only, c.mcnemar_p
    );
    h
}

/// The paired comparison as terminal text (what the README quotes).
pub fn comparison_text(c: &topvnav_eval::stats::Comparison) -> String {
    let mut t = format!("paired comparison over {} common episodes (B − A, 95% bootstrap interval):\n", c.sr.n);
    for (name, d, scale, unit, p) in
        [("SR", &c.sr, 100.0, " pts", 1), ("SPL", &c.spl, 1.0, "", 3), ("soft SPL", &c.soft_spl, 1.0, "", 3)]
    {
        let _ = writeln!(
            t,
            "  {name:<9} A {:.p$}  B {:.p$}  B − A {:+.p$}{unit} [{:+.p$}, {:+.p$}]{}",
            d.mean_a * scale,
            d.mean_b * scale,
            d.delta * scale,
            d.low * scale,
            d.high * scale,
            if d.excludes_zero() { "  (interval excludes 0)" } else { "" }
        );
    }
    let _ =
        writeln!(t, "  solved by A only {}, by B only {}; exact McNemar p = {:.4}", c.a_only, c.b_only, c.mcnemar_p);
    t
}

pub fn run(a: ReportArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let first = load(&a.runs[0])?;
    let (html, out) = if let Some(second) = a.runs.get(1) {
        let second = load(second)?;
        if let Some(c) = topvnav_eval::stats::compare_records(&first.records, &second.records) {
            print!("{}", comparison_text(&c));
        }
        print!("{}", failure_text(&[("A", &first.records), ("B", &second.records)]));
        (report_compare(&first, &second), a.out.clone().unwrap_or_else(|| first.dir.join("compare.html")))
    } else {
        if !a.no_images {
            draw_missing_trajectories(&first);
        }
        print!("{}", failure_text(&[("", &first.records)]));
        (report_one(&first)?, a.out.clone().unwrap_or_else(|| first.dir.join("report.html")))
    };
    refuse_overwriting_a_run(&out, &a.runs)?;
    topvnav_files::write_atomic(&out, html.as_bytes())?;
    println!("wrote {} ({} episodes, {:.2} s)", out.display(), first.records.len(), t0.elapsed().as_secs_f64());
    Ok(())
}

/// Refuses a page path that would write over a file of a run folder the report reads (its
/// records, summary, configuration, trajectories, decisions, cache): only an HTML page may
/// be replaced there.
fn refuse_overwriting_a_run(out: &Path, runs: &[PathBuf]) -> Result<()> {
    let Ok(target) = std::fs::canonicalize(out) else { return Ok(()) };
    let page = target.extension().is_some_and(|e| e == "html");
    for run in runs {
        let Ok(root) = std::fs::canonicalize(run) else { continue };
        if target.starts_with(&root) && !page {
            bail!(
                "--out {} is a file of the run folder {} that the report reads; write the page elsewhere (or as an .html file)",
                out.display(),
                run.display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(extra: &str) -> EpisodeRecord {
        let base = r#""episode_id":"e","scene":"seed:1","goal_category":"bed","success":false,"spl":0,"soft_spl":0,
            "distance_to_goal":3,"path_length":5,"geodesic_distance":6,"collisions":0,"seconds":1"#;
        serde_json::from_str(&format!("{{{base},{extra}}}")).unwrap()
    }

    #[test]
    fn failures_are_named_by_cause_and_every_cause_is_listed() {
        let false_stop = record(
            r#""end_reason":"stop","steps":99,"claimed_goal":true,"stopped_at_false_detection":true,"goal_seen_step":40"#,
        );
        let gave_up = record(r#""end_reason":"stop","steps":99,"claimed_goal":false,"goal_seen_step":40"#);
        let wrong = record(r#""end_reason":"stop","steps":99,"claimed_goal":true,"goal_seen_step":40"#);
        let old = record(r#""end_reason":"stop","steps":99,"goal_seen_step":40"#);
        let never = record(r#""end_reason":"step_limit","steps":500"#);
        assert_eq!(failure_cause(&false_stop), Some(FALSE_STOP));
        assert_eq!(failure_cause(&gave_up), Some(GAVE_UP));
        assert_eq!(failure_cause(&wrong), Some("stopped wrongly"));
        // A record from before `claimed_goal` was kept reads as it always did.
        assert_eq!(failure_cause(&old), Some("stopped wrongly"));
        assert_eq!(failure_cause(&never), Some("never saw the goal"));
        let counts = failure_counts(&[false_stop.clone(), false_stop, gave_up, never]);
        assert_eq!(counts.len(), FAILURE_CAUSES.len());
        assert_eq!(counts[0], (FALSE_STOP, 2));
        assert_eq!(counts[1], (GAVE_UP, 1));
        // A run without false stops still lists the cause, with 0.
        let text = failure_text(&[("A", std::slice::from_ref(&wrong)), ("B", &[])]);
        assert!(text.contains("stopped at a false detection      A    0  B    0"), "{text}");
    }
}
