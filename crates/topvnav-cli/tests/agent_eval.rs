//! The TopV-Nav agent through `topvnav eval`: it succeeds end to end with the built-in
//! reasoner, survives being killed, shards and merges, and saves its maps.

use std::collections::BTreeSet;
use std::process::Stdio;
use std::time::{Duration, Instant};

mod common;
use common::{bin, records, tmp, topvnav, two_shards};

#[test]
fn the_prior_reasoner_succeeds_end_to_end_and_saves_its_maps() {
    let dir = tmp("prior");
    // Perfect perception, so that the episode's success checks the pipeline, not the luck of
    // the simulated detector's draws.
    let (ok, text) = topvnav(&[
        "eval",
        "--split",
        "val-mini",
        "--detector",
        "ground-truth",
        "--limit",
        "3",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
        "--save-maps",
    ]);
    assert!(ok, "{text}");
    // Episode 000-2 needs decisions (its goal is not in view from the start).
    let recs = records(&dir);
    let r = recs.iter().find(|r| r["episode_id"] == "val-mini/000-2").unwrap();
    assert_eq!(r["success"], true, "{r}");
    assert!(r["decisions"].as_u64().unwrap() >= 1);
    // Each decision asks two questions (DMS region; PTD target and scores, fused).
    assert_eq!(r["reasoner_calls"].as_u64().unwrap(), 2 * r["decisions"].as_u64().unwrap(), "{r}");
    let maps = dir.join("maps").join("val-mini_000-2");
    assert!(maps.join("trajectory.png").exists() && maps.join("trajectory.json").exists());
    let avpg: Vec<_> = std::fs::read_dir(&maps)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".avpg.png"))
        .collect();
    assert!(!avpg.is_empty(), "no decision images in {}", maps.display());
    let jsons: Vec<_> = std::fs::read_dir(&maps)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name().to_string_lossy().starts_with("decision-")
                && e.file_name().to_string_lossy().ends_with(".json")
        })
        .collect();
    // One answer file per decision, each with a moving location on the map it was drawn
    // on, chosen at a step the episode reached.
    assert_eq!(jsons.len() as u64, r["decisions"].as_u64().unwrap(), "{r}");
    let d: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(jsons[0].path()).unwrap()).unwrap();
    assert!(d["layout"]["scale"].as_f64().unwrap() > 0.0);
    let goal = &d["goal"];
    let (x, y) = (goal[0].as_f64().expect("a goal x"), goal[1].as_f64().expect("a goal y"));
    assert!(x.is_finite() && y.is_finite() && x.hypot(y) < 50.0, "{d}");
    assert!(d["step"].as_u64().unwrap() < r["steps"].as_u64().unwrap(), "{d}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_evaluation_killed_part_way_resumes_with_every_episode_exactly_once() {
    let dir = tmp("kill");
    let out = dir.to_str().unwrap();
    let args = [
        "eval",
        "--split",
        "val-mini",
        "--limit",
        "6",
        "--jobs",
        "1",
        "--reasoner",
        "frontier",
        "--out",
        out,
        "--quiet",
    ];
    let mut child = bin().args(args).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let t0 = Instant::now();
    while records(&dir).len() < 2 && t0.elapsed() < Duration::from_secs(300) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = records(&dir).len();
    assert!((2..6).contains(&before), "{before} episodes before the kill");
    let (ok, text) = topvnav(&args);
    assert!(ok, "{text}");
    let recs = records(&dir);
    let ids: BTreeSet<String> = recs.iter().map(|r| r["episode_id"].as_str().unwrap().to_string()).collect();
    assert_eq!(recs.len(), 6, "{recs:?}");
    assert_eq!(ids.len(), 6);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn shards_merge_into_the_whole() {
    let dir = tmp("shards");
    let ((a, b), m) = (two_shards(&dir, 4), dir.join("merged"));
    assert_eq!((records(&a).len(), records(&b).len()), (2, 2));
    let (ok, text) = topvnav(&["merge", a.to_str().unwrap(), b.to_str().unwrap(), "--out", m.to_str().unwrap()]);
    assert!(ok, "{text}");
    let ids: BTreeSet<String> = records(&m).iter().map(|r| r["episode_id"].as_str().unwrap().to_string()).collect();
    let want: BTreeSet<String> = ["000-0", "000-1", "000-2", "001-0"].iter().map(|s| format!("val-mini/{s}")).collect();
    assert_eq!(ids, want);
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(m.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["episodes"], 4);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn configs_presets_and_flags_are_checked() {
    let dir = tmp("config");
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, "[topvnav]\ndms = true\nzoom = 3\n").unwrap();
    let (ok, text) = topvnav(&["eval", "--config", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert!(!ok);
    assert!(text.contains("bad.toml") && text.contains("zoom"), "{text}");
    let (ok, text) = topvnav(&["eval", "--preset", "gpt5", "--out", dir.to_str().unwrap()]);
    assert!(!ok && text.contains("beta-0.4"), "{text}");
    let (ok, text) = topvnav(&["eval", "--reasoner", "openai", "--out", dir.to_str().unwrap()]);
    assert!(!ok && text.contains("--base-url"), "{text}");
    let (ok, text) = topvnav(&["eval", "--list-presets"]);
    assert!(ok && text.contains("max-fusion") && text.contains("no-grid"), "{text}");
    // The resolved configuration is written with the results, and reads back.
    let (ok, text) = topvnav(&[
        "eval",
        "--limit",
        "1",
        "--preset",
        "beta-0.6",
        "--reasoner",
        "frontier",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(ok, "{text}");
    let written = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(written.contains("beta = 0.6"), "{written}");
    let (ok, text) = topvnav(&[
        "eval",
        "--limit",
        "1",
        "--config",
        dir.join("config.toml").to_str().unwrap(),
        "--out",
        dir.join("again").to_str().unwrap(),
        "--quiet",
    ]);
    assert!(ok, "{text}");
    std::fs::remove_dir_all(&dir).ok();
}
