//! `topvnav report`: one self-contained HTML page per evaluation (images referenced from
//! the results folder, which travels with it), and a comparison of two runs.

use anyhow::{bail, Context, Result};
use clap::Args;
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
        let Ok(t) = topvnav_eval::run::TrajectoryFile::load(&json) else { return };
        // Only the built-in simulator's houses can be drawn (habitat-sim's scenes are not ours).
        let Some(scene) = &t.scene else { return };
        if let Ok(house) = houses.get(scene, Path::new("."), &agent) {
            let _ = topvnav_eval::pictures::save_rgb(
                &topvnav_eval::pictures::trajectory_picture(&house.world, &t).image,
                &png,
            );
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

pub fn run(a: ReportArgs) -> Result<()> {
    let t0 = std::time::Instant::now();
    let first = load(&a.runs[0])?;
    let (html, out) = if let Some(second) = a.runs.get(1) {
        let second = load(second)?;
        for (name, run) in [("A", &first), ("B", &second)] {
            for note in run.summary.model_notes() {
                println!("{name}: {note}");
            }
        }
        if let Some(c) = topvnav_eval::stats::compare_records(&first.records, &second.records) {
            print!("{}", comparison_text(&c));
        }
        print!("{}", failure_text(&[("A", &first.records), ("B", &second.records)]));
        (compare::report_compare(&first, &second), a.out.clone().unwrap_or_else(|| first.dir.join("compare.html")))
    } else {
        if !a.no_images {
            draw_missing_trajectories(&first);
        }
        print!("{}", failure_text(&[("", &first.records)]));
        (one::report_one(&first)?, a.out.clone().unwrap_or_else(|| first.dir.join("report.html")))
    };
    refuse_overwriting_a_run(&out, &a.runs)?;
    topvnav_files::write_atomic(&out, html.as_bytes())?;
    println!("wrote {} ({} episodes, {:.2} s)", out.display(), first.records.len(), t0.elapsed().as_secs_f64());
    Ok(())
}

mod compare;
mod one;
mod plots;

pub use compare::comparison_text;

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
