//! The comparison page of two runs (`topvnav report A B`) and the paired statistics as text.

use super::{esc, failure_counts, Run, STYLE};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use topvnav_eval::{EpisodeRecord, Means};

/// The page comparing run `a` with run `b`.
pub fn report_compare(a: &Run, b: &Run) -> String {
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
    for (name, run) in [("A", a), ("B", b)] {
        for note in run.summary.model_notes() {
            let class = if run.summary.model_answered == Some(false) { "bad" } else { "calls" };
            let _ = write!(h, "<p class=\"{class}\">{name}: {}</p>", esc(&note));
        }
    }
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
