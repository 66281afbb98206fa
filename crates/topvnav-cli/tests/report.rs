//! `topvnav report` on a small real evaluation: well-formed HTML, only links to files that
//! exist, the numbers of summary.json; comparisons with zero and non-zero deltas.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn topvnav(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_topvnav")).args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("topvnav-report-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&d).ok();
    d
}

/// Checks that every non-void element is closed in order; returns the tags seen.
fn check_well_formed(html: &str) -> Vec<String> {
    const VOID: [&str; 6] = ["meta", "img", "br", "hr", "input", "link"];
    let mut stack: Vec<String> = Vec::new();
    let mut seen = Vec::new();
    let mut rest = html;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let end = rest.find('>').expect("unclosed tag");
        let tag = &rest[..end];
        rest = &rest[end + 1..];
        if tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().unwrap_or_else(|| panic!("</{name}> closes nothing"));
            assert_eq!(open, name.trim(), "</{name}> closes <{open}>");
            continue;
        }
        let name: String = tag.split(|c: char| c.is_whitespace() || c == '/').next().unwrap().to_lowercase();
        seen.push(name.clone());
        if name == "script" || name == "style" {
            let close = format!("</{name}>");
            let j = rest.find(&close).expect("unclosed script/style");
            rest = &rest[j + close.len()..];
            continue;
        }
        if !VOID.contains(&name.as_str()) && !tag.ends_with('/') {
            stack.push(name);
        }
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
    seen
}

fn attrs<'a>(html: &'a str, name: &str) -> Vec<&'a str> {
    let pat = format!("{name}=\"");
    html.match_indices(&pat)
        .map(|(i, _)| {
            let s = &html[i + pat.len()..];
            &s[..s.find('"').unwrap()]
        })
        .collect()
}

fn overall_values(html: &str) -> Vec<f64> {
    let i = html.find("<tr id=\"overall\">").unwrap();
    let row = &html[i..i + html[i..].find("</tr>").unwrap()];
    attrs(row, "data-value").iter().map(|v| v.parse().unwrap()).collect()
}

fn eval(dir: &Path, reasoner: &str) {
    topvnav(&[
        "eval",
        "--split",
        "val-mini",
        "--limit",
        "4",
        "--reasoner",
        reasoner,
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
        "--save-maps",
    ]);
}

#[test]
fn the_report_is_well_formed_links_real_files_and_shows_summary_numbers() {
    let dir = tmp("one");
    eval(&dir, "prior");
    topvnav(&["report", dir.to_str().unwrap()]);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let tags = check_well_formed(&html);
    assert!(tags.iter().filter(|t| *t == "svg").count() >= 4, "four plots");
    for src in attrs(&html, "src") {
        assert!(dir.join(src).exists(), "missing {src}");
    }
    assert!(attrs(&html, "src").iter().any(|s| s.ends_with("trajectory.png")));
    assert!(attrs(&html, "src").iter().any(|s| s.ends_with(".avpg.png")));
    let ids: BTreeSet<&str> = attrs(&html, "id").into_iter().collect();
    for href in attrs(&html, "href") {
        let anchor = href.strip_prefix('#').expect("only in-page links");
        assert!(ids.contains(anchor), "dangling link {href}");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let v = overall_values(&html);
    let want = [
        s["episodes"].as_f64().unwrap(),
        s["sr"].as_f64().unwrap(),
        s["spl"].as_f64().unwrap(),
        s["soft_spl"].as_f64().unwrap(),
        s["distance_to_goal"].as_f64().unwrap(),
    ];
    for (got, want) in v.iter().zip(want) {
        assert!((got - want).abs() < 1e-5, "{v:?} vs {want}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn comparisons_show_zero_deltas_against_itself_and_the_episodes_that_differ() {
    let (a, b) = (tmp("a"), tmp("b"));
    eval(&a, "prior");
    eval(&b, "frontier");
    let same = a.join("same.html");
    topvnav(&["report", a.to_str().unwrap(), a.to_str().unwrap(), "--out", same.to_str().unwrap()]);
    let html = std::fs::read_to_string(&same).unwrap();
    check_well_formed(&html);
    let deltas: Vec<f64> = attrs(&html, "data-value").iter().map(|v| v.parse().unwrap()).collect();
    assert!(!deltas.is_empty() && deltas.iter().all(|d| *d == 0.0), "{deltas:?}");
    assert!(html.contains("Solved by A, not by B (0)") && html.contains("Solved by B, not by A (0)"));
    let diff = a.join("diff.html");
    topvnav(&["report", a.to_str().unwrap(), b.to_str().unwrap(), "--out", diff.to_str().unwrap()]);
    let html = std::fs::read_to_string(&diff).unwrap();
    let rec = |d: &Path| -> Vec<(String, bool)> {
        std::fs::read_to_string(d.join("episodes.jsonl"))
            .unwrap()
            .lines()
            .map(|l| {
                let v: serde_json::Value = serde_json::from_str(l).unwrap();
                (v["episode_id"].as_str().unwrap().to_string(), v["success"].as_bool().unwrap())
            })
            .collect()
    };
    let (ra, rb) = (rec(&a), rec(&b));
    let only_a = ra.iter().filter(|(id, s)| *s && rb.iter().any(|(j, t)| j == id && !t)).count();
    let only_b = rb.iter().filter(|(id, s)| *s && ra.iter().any(|(j, t)| j == id && !t)).count();
    assert!(html.contains(&format!("Solved by A, not by B ({only_a})")), "{html}");
    assert!(html.contains(&format!("Solved by B, not by A ({only_b})")));
    std::fs::remove_dir_all(&a).ok();
    std::fs::remove_dir_all(&b).ok();
}
