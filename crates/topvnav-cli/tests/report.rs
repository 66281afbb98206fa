//! `topvnav report` on a small real evaluation: well-formed HTML, only links to files that
//! exist, the numbers of summary.json; comparisons with zero and non-zero deltas.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

mod common;
use common::tmp;

/// Runs `topvnav ARGS`, which must succeed, and returns its standard output.
fn topvnav(args: &[&str]) -> String {
    let o = common::bin().args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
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
    // Episodes, SR, SPL, soft SPL, DTG: all five shown, each equal to the summary's.
    assert_eq!(v.len(), want.len(), "{v:?}");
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
    assert!(html.contains("Paired comparison over 4 common episodes"), "{html}");
    assert!(html.contains("exact McNemar p = 1.0000"));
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
    // The paired statistics agree with the counts and with the exact McNemar test.
    let p = topvnav_eval::stats::mcnemar_exact(only_a, only_b);
    assert!(
        html.contains(&format!("Solved by A only: {only_a}, by B only: {only_b}; exact McNemar p = {p:.4}")),
        "{html}"
    );
    let printed = topvnav(&["report", a.to_str().unwrap(), b.to_str().unwrap(), "--out", diff.to_str().unwrap()]);
    assert!(printed.contains(&format!("paired comparison over {} common episodes", ra.len())), "{printed}");
    std::fs::remove_dir_all(&a).ok();
    std::fs::remove_dir_all(&b).ok();
}

#[test]
fn the_episode_animation_has_one_frame_per_step() {
    use image::AnimationDecoder;
    let dir = tmp("gif");
    topvnav(&["eval", "--split", "val-mini", "--limit", "1", "--out", dir.to_str().unwrap(), "--quiet", "--gif"]);
    let rec: serde_json::Value =
        serde_json::from_str(std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap().lines().next().unwrap())
            .unwrap();
    let file = std::fs::File::open(dir.join("maps/val-mini_000-0/episode.gif")).unwrap();
    let decoder = image::codecs::gif::GifDecoder::new(std::io::BufReader::new(file)).unwrap();
    let frames = decoder.into_frames().collect_frames().unwrap();
    assert_eq!(frames.len() as u64, rec["steps"].as_u64().unwrap());
    // Camera (320 × 240) beside the map (240 × 240).
    assert_eq!(frames[0].buffer().dimensions(), (560, 240));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_report_loads_in_headless_chromium_without_console_errors() {
    let found = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok_and(|o| o.status.success()));
    let Some(browser) = found else {
        assert!(
            std::env::var_os("TOPVNAV_REQUIRE_CHROMIUM").is_none(),
            "TOPVNAV_REQUIRE_CHROMIUM is set but chromium is not installed"
        );
        eprintln!("skipped: no chromium here (.ci/run installs Debian's chromium and sets TOPVNAV_REQUIRE_CHROMIUM=1)");
        return;
    };
    let dir = tmp("chromium");
    eval(&dir, "prior");
    topvnav(&["report", dir.to_str().unwrap()]);
    let shot = dir.join("summary.png");
    let profile = dir.join("profile");
    let url = format!("file://{}", dir.join("report.html").display());
    let o = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1200,900",
            &format!("--user-data-dir={}", profile.display()),
            &format!("--screenshot={}", shot.display()),
            &url,
        ])
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&o.stderr);
    let console_errors: Vec<&str> =
        log.lines().filter(|l| l.contains("CONSOLE") && (l.contains("Uncaught") || l.contains("Error"))).collect();
    assert!(console_errors.is_empty(), "console errors: {console_errors:?}");
    let img = image::open(&shot).unwrap_or_else(|e| panic!("no screenshot ({e}); chromium said: {log}")).into_rgb8();
    let non_white = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    assert!(
        non_white as f64 > 0.01 * f64::from(img.width() * img.height()),
        "the screenshot is blank ({non_white} non-white pixels)"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn without_saved_maps_the_report_still_draws_each_trajectory() {
    let dir = tmp("nomaps");
    topvnav(&[
        "eval",
        "--split",
        "val-mini",
        "--limit",
        "2",
        "--reasoner",
        "frontier",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(!dir.join("maps/val-mini_000-0/trajectory.png").exists());
    topvnav(&["report", dir.to_str().unwrap()]);
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let srcs = attrs(&html, "src");
    assert_eq!(srcs.iter().filter(|s| s.ends_with("trajectory.png")).count(), 2, "{srcs:?}");
    for s in srcs {
        let img = image::open(dir.join(s)).unwrap();
        assert!(img.width() > 100 && img.height() > 100);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn hostile_episode_ids_are_escaped_in_the_report_and_kept_apart_on_disk() {
    let dir = tmp("hostile");
    std::fs::create_dir_all(&dir).unwrap();
    let split = dir.join("split.json");
    topvnav(&["episodes", "--split", "val-mini", "--out", split.to_str().unwrap()]);
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&split).unwrap()).unwrap();
    let ids = ["<img src=x onerror=alert(1)>", "..", "a/b", "a_b"];
    let eps = v["episodes"].as_array_mut().unwrap();
    eps.truncate(ids.len());
    for (e, id) in eps.iter_mut().zip(ids) {
        e["id"] = serde_json::Value::from(id);
    }
    std::fs::write(&split, v.to_string()).unwrap();
    let out = dir.join("run");
    topvnav(&[
        "eval",
        "--split",
        split.to_str().unwrap(),
        "--reasoner",
        "frontier",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    topvnav(&["report", out.to_str().unwrap()]);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    check_well_formed(&html);
    assert!(!html.contains("<img src=x"), "an id reached the page unescaped");
    assert!(html.contains("&lt;img src=x onerror=alert(1)&gt;"));
    // Four distinct folders, all inside OUT/maps, each with its trajectory picture, and every
    // picture the page links exists.
    let folders: BTreeSet<String> = std::fs::read_dir(out.join("maps"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(folders.len(), 4, "{folders:?}");
    for f in &folders {
        assert!(out.join("maps").join(f).join("trajectory.png").exists(), "{f}");
    }
    for src in attrs(&html, "src") {
        let path: String = src.replace("%25", "%");
        assert!(out.join(&path).exists(), "missing {src}");
    }
    assert!(
        !dir.join("maps").exists() && !out.join("trajectory.json").exists(),
        "nothing written outside OUT/maps/<id>"
    );
    std::fs::remove_dir_all(&dir).ok();
}
