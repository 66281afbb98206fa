//! The second round of hostile inputs, each as an attacker or an unlucky user would try it
//! on the command line: a key with a stray control character, servers that redirect, merges
//! into folders that hold records or are in use, links planted in a run folder, episode ids
//! too long or unprintable, polygons of 600,000 vertices, a detector that never answers,
//! a report asked to write over its own records, and numbers the TOML parser refuses. Every
//! server listens on 127.0.0.1 only; every file lies in a temporary folder.

mod common;
use common::{lines, records, tmp, topvnav, two_shards};
use std::path::Path;
use topvnav_testkit::{Reply, Server};

/// A configuration for short episodes: 30 steps, a decision every 5.
fn short(dir: &Path) -> String {
    let p = dir.join("short.toml");
    std::fs::write(&p, "[sim.body]\nmax_steps = 30\n[agent]\ndecision_interval = 5\n[reasoner]\ncache = \"off\"\n[reasoner.openai]\ntimeout_s = 2.0\nretries = 0\n").unwrap();
    p.to_str().unwrap().to_string()
}

/// One short episode of `val-mini` asking the model at `url`, with `extra` flags.
fn model_run(url: &str, out: &Path, cfg: &str, extra: &[&str]) -> (bool, String) {
    let mut args = vec![
        "eval",
        "--split",
        "val-mini",
        "--limit",
        "1",
        "--config",
        cfg,
        "--reasoner",
        "openai",
        "--base-url",
        url,
        "--model",
        "m",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--fresh",
    ];
    args.extend_from_slice(extra);
    topvnav(&args)
}

#[test]
fn a_key_with_a_control_character_stops_the_run_at_start_and_is_never_shown() {
    let dir = tmp("key");
    let server = Server::repeating(Reply::chat("{}"));
    let out = dir.join("out");
    let o = common::bin()
        .args(["eval", "--split", "val-mini", "--limit", "1", "--reasoner", "openai", "--base-url"])
        .arg(server.url("/v1"))
        .args(["--model", "m", "--save-maps", "--quiet", "--out"])
        .arg(&out)
        .env("OPENAI_API_KEY", "sk-secret-test\r")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(text.contains("OPENAI_API_KEY holds a line break"), "{text}");
    assert!(!text.contains("sk-secret-test"), "the key leaked: {text}");
    assert_eq!(server.hits(), 0, "nothing was sent");
    assert!(!out.exists(), "nothing was written");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn redirects_are_never_followed_and_are_counted_with_their_target() {
    let dir = tmp("redirect");
    let cfg = short(&dir);
    // A 302 to a host no one should be sent to, and a 301 to another server on this machine
    // that would answer well: neither is followed.
    let far = Server::repeating(Reply::status(302, "{}").header("Location", "http://10.255.255.1/v1/chat/completions"));
    let good = Server::repeating(Reply::chat("{\"center\": [25, 25], \"target\": [25, 25], \"scores\": {\"1\": 1}}"));
    let near = Server::repeating(Reply::status(301, "{}").header("Location", &good.url("/v1/chat/completions")));
    // The preflight question meets the redirect first: the run stops at once, saying where
    // it pointed.
    let (ok, text) = model_run(&far.url("/v1"), &dir.join("checked"), &cfg, &[]);
    assert!(
        !ok && text.contains(
            "HTTP 302 redirecting to \"http://10.255.255.1/v1/chat/completions\"; redirects are never followed"
        ),
        "{text}"
    );
    // Without it, every question is refused as a redirect and counted.
    let unchecked = dir.join("unchecked.toml");
    std::fs::write(&unchecked, std::fs::read_to_string(&cfg).unwrap() + "preflight = false\n").unwrap();
    let cfg = unchecked.to_str().unwrap().to_string();
    for (server, target) in [(&far, "http://10.255.255.1/v1/chat/completions".to_string()), (&near, good.url("/v1"))] {
        let out = dir.join(format!("out-{}", server.hits()));
        let (ok, text) = model_run(&server.url("/v1"), &out, &cfg, &["--save-maps"]);
        assert!(ok, "{text}");
        let r = &records(&out)[0];
        let calls = r["reasoner_calls"].as_u64().unwrap();
        assert!(calls > 0, "{r}");
        assert_eq!(r["fallbacks"]["redirect"].as_u64(), Some(calls), "{r}");
        // The saved decision says where the server pointed.
        let maps = out.join("maps").join("val-mini_000-0");
        let decision = std::fs::read_dir(&maps)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|e| e == "json") && p.to_string_lossy().contains("decision-"))
            .expect("a decision");
        let d = std::fs::read_to_string(decision).unwrap();
        assert!(d.contains("redirect: HTTP 30") && d.contains(&target), "{d}");
        // The run says its numbers are not the model's.
        assert!(text.contains("were answered by the built-in reasoner because the model failed"), "{text}");
    }
    assert_eq!(good.hits(), 0, "the redirect's target was never asked");
    // A detection server that redirects: every frame fails as `redirect`, said at the end.
    let det = Server::repeating(Reply::status(307, "{}").header("Location", &good.url("/detect")));
    let out = dir.join("det");
    let (ok, text) = eval_with_detector(&cfg, &det.url("/detect"), &out);
    assert!(ok, "{text}");
    let r = &records(&out)[0];
    assert_eq!(r["detector_failures"]["redirect"], r["detector_frames"], "{r}");
    assert!(text.contains("the detector gave no answer for"), "{text}");
    assert_eq!(good.hits(), 0);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn merge_keeps_every_record_takes_the_lock_and_never_writes_its_inputs() {
    let dir = tmp("merge2");
    let ((a, b), m) = (two_shards(&dir, 2), dir.join("m"));
    let (sa, sm) = (a.to_str().unwrap(), m.to_str().unwrap());
    let a_before = std::fs::read(a.join("episodes.jsonl")).unwrap();
    let (ok, text) = topvnav(&["merge", sa, "--out", sm]);
    assert!(ok, "{text}");
    // Into a folder with records: refused without --append, kept and added to with it.
    let (ok, text) = topvnav(&["merge", b.to_str().unwrap(), "--out", sm]);
    assert!(!ok && text.contains("already holds 1 episode records; pass --append"), "{text}");
    assert_eq!(records(&m).len(), 1);
    let mut jsonl = std::fs::read(m.join("episodes.jsonl")).unwrap();
    jsonl.extend_from_slice(b"not a record\n");
    std::fs::write(m.join("episodes.jsonl"), &jsonl).unwrap();
    let (ok, text) = topvnav(&["merge", sa, b.to_str().unwrap(), "--out", sm, "--append"]);
    assert!(ok, "{text}");
    let ids: Vec<String> = records(&m).iter().map(|r| r["episode_id"].as_str().unwrap().to_string()).collect();
    assert_eq!(ids, ["val-mini/000-0", "val-mini/000-1"], "each once");
    assert_eq!(std::fs::read_to_string(m.join("episodes.rejected.jsonl")).unwrap(), "not a record\n");
    // Its output among its inputs: refused, nothing touched.
    let (ok, text) = topvnav(&["merge", sa, "--out", sa]);
    assert!(!ok && text.contains("is both an input and --out"), "{text}");
    assert_eq!(std::fs::read(a.join("episodes.jsonl")).unwrap(), a_before);
    // A folder another run holds: refused, naming the holder.
    std::fs::write(m.join(".lock"), format!("{}\n", std::process::id())).unwrap();
    let (ok, text) = topvnav(&["merge", sa, "--out", sm, "--append"]);
    assert!(!ok && text.contains(&format!("in use by process {}", std::process::id())), "{text}");
    assert_eq!(records(&m).len(), 2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn links_planted_in_a_run_folder_are_named_and_never_written_through() {
    let dir = tmp("links");
    let victim = dir.join("victim");
    let args = |out: &Path| {
        vec![
            "eval".to_string(),
            "--split".into(),
            "val-mini".into(),
            "--limit".into(),
            "1".into(),
            "--reasoner".into(),
            "frontier".into(),
            "--quiet".into(),
            "--out".into(),
            out.to_str().unwrap().to_string(),
        ]
    };
    for name in ["summary.json", "config.toml", "episodes.jsonl", "maps"] {
        std::fs::write(&victim, "precious").unwrap();
        let out = dir.join(format!("run-{name}"));
        std::fs::create_dir_all(&out).unwrap();
        std::os::unix::fs::symlink(&victim, out.join(name)).unwrap();
        let a = args(&out);
        let (ok, text) = topvnav(&a.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(!ok, "{name}: {text}");
        assert!(text.contains(&format!("{name} is a symbolic link")), "{name}: {text}");
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious", "{name}");
    }
    // An episode's folder that is a link: the episode is refused, the folder linked to untouched.
    let out = dir.join("run-episode");
    let elsewhere = dir.join("elsewhere");
    std::fs::create_dir_all(out.join("maps")).unwrap();
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, out.join("maps").join("val-mini_000-0")).unwrap();
    let a = args(&out);
    let (ok, text) = topvnav(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!ok && text.contains("val-mini_000-0 is a symbolic link"), "{text}");
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0);
    // A report whose trajectory picture is a dangling link draws nothing through it.
    let good = dir.join("run-good");
    let a = args(&good);
    assert!(topvnav(&a.iter().map(String::as_str).collect::<Vec<_>>()).0);
    let outside = dir.join("outside.png");
    std::os::unix::fs::symlink(&outside, good.join("maps/val-mini_000-0/trajectory.png")).unwrap();
    let (ok, text) = topvnav(&["report", good.to_str().unwrap()]);
    assert!(ok, "{text}");
    assert!(!outside.exists(), "the report wrote through the link");
    // A dangling link as --out is named as one.
    let dangling = dir.join("dangling");
    std::os::unix::fs::symlink(dir.join("nowhere"), &dangling).unwrap();
    let a = args(&dangling);
    let (ok, text) = topvnav(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!ok && text.contains("is a symbolic link to") && text.contains("which does not exist"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A split file of val-mini's first episode with its id replaced by `id`.
fn split_with_id(dir: &Path, id: &str) -> String {
    let full = dir.join("full.json");
    if !full.exists() {
        assert!(topvnav(&["episodes", "--split", "val-mini", "--out", full.to_str().unwrap()]).0);
    }
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&full).unwrap()).unwrap();
    let first = v["episodes"][0].clone();
    v["episodes"] = serde_json::json!([first]);
    v["episodes"][0]["id"] = serde_json::json!(id);
    let p = dir.join(format!("split-{}.json", id.len()));
    std::fs::write(&p, v.to_string()).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn episode_ids_are_bounded_printable_and_name_bounded_folders() {
    let dir = tmp("ids");
    for (id, says) in [
        ("x".repeat(300), "episodes[0].id: the id `xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx…` is 300 bytes long"),
        (String::new(), "episodes[0].id: an episode id must not be empty"),
        ("\u{0}".to_string(), "episodes[0].id: the id \"\\0\" holds the control character"),
    ] {
        let split = split_with_id(&dir, &id);
        let (ok, text) = topvnav(&["eval", "--split", &split, "--out", dir.join("out").to_str().unwrap()]);
        assert!(!ok && text.contains(says), "{text}");
    }
    // 250 bytes is allowed: the run writes its files under a bounded folder name.
    let id = "v".repeat(250);
    let split = split_with_id(&dir, &id);
    let out = dir.join("long");
    let (ok, text) = topvnav(&[
        "eval",
        "--split",
        &split,
        "--reasoner",
        "frontier",
        "--save-maps",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert_eq!(records(&out)[0]["episode_id"], id.as_str());
    let folders: Vec<String> =
        std::fs::read_dir(out.join("maps")).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    assert_eq!(folders.len(), 1);
    assert!(folders[0].len() <= 120 && folders[0].contains('~'), "{folders:?}");
    assert!(out.join("maps").join(&folders[0]).join("trajectory.json").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_detector_reply_of_600000_vertices_or_invalid_scores_is_cut_and_counted() {
    let dir = tmp("polygon");
    let ring: Vec<String> = (0..600_000).map(|k| format!("[{},{}]", 100 + k % 200, 100 + (k / 200) % 200)).collect();
    let body = format!(
        "{{\"detections\": [{{\"category\": \"chair\", \"score\": 0.9, \"box\": [100, 100, 300, 300], \"mask\": {{\"polygon\": [{}]}}}}, {{\"category\": \"bed\", \"score\": 1.5, \"box\": [0, 0, 9, 9]}}, {{\"category\": \"sofa\", \"score\": 0.9, \"box\": [0, 0, 9, 9], \"mask\": {{\"rle\": {{\"size\": [10, 10], \"counts\": [100]}}}}}}]}}",
        ring.join(",")
    );
    let det = Server::repeating(Reply::ok(body));
    let out = dir.join("out");
    let cfg = short(&dir);
    let (ok, text) = eval_with_detector(&cfg, &det.url("/detect"), &out);
    assert!(ok, "{text}");
    let r = &records(&out)[0];
    let frames = r["detector_frames"].as_u64().unwrap();
    assert!(frames > 0);
    assert_eq!(r["detector_failures"]["polygon_cut"].as_u64(), Some(frames), "{r}");
    assert_eq!(r["detector_failures"]["detection_rejected"].as_u64(), Some(frames), "{r}");
    assert_eq!(r["detector_failed_frames"], 0, "a cut is no failure: {r}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn server_addresses_are_checked_and_a_silent_detector_is_said() {
    let dir = tmp("urls");
    let out = dir.join("out");
    for (flags, says) in [
        (
            vec!["--detector", "http", "--detector-url", "ftp://127.0.0.1/x"],
            "detector.http.url (--detector-url): \"ftp://127.0.0.1/x\" is not an http:// or https:// address",
        ),
        (
            vec!["--reasoner", "openai", "--model", "m", "--base-url", "http:///v1"],
            "reasoner.openai.base_url (--base-url): \"http:///v1\" has no host",
        ),
    ] {
        let mut args = vec!["eval", "--split", "val-mini", "--limit", "1", "--out", out.to_str().unwrap()];
        args.extend(flags);
        let (ok, text) = topvnav(&args);
        assert!(!ok && text.contains(says), "{text}");
    }
    // A detection server that always fails: the run says so, summary.json and the report
    // give the share.
    let det = Server::repeating(Reply::status(500, "{}"));
    let cfg = short(&dir);
    let (ok, text) = eval_with_detector(&cfg, &det.url("/detect"), &out);
    assert!(ok, "{text}");
    assert!(text.contains("warning: the detector gave no answer for"), "{text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["detector_failure_share"], 1.0, "{s}");
    assert!(s["detector_frames"].as_u64().unwrap() > 0);
    assert!(topvnav(&["report", out.to_str().unwrap()]).0);
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("with no answer from the detector") && html.contains("(100.0%)"), "report");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn report_and_merge_never_write_over_the_files_they_read() {
    let dir = tmp("overwrite");
    let run = dir.join("run");
    assert!(
        topvnav(&[
            "eval",
            "--split",
            "val-mini",
            "--limit",
            "1",
            "--reasoner",
            "frontier",
            "--quiet",
            "--out",
            run.to_str().unwrap()
        ])
        .0
    );
    let before = std::fs::read(run.join("episodes.jsonl")).unwrap();
    for target in ["episodes.jsonl", "summary.json", "config.toml", "maps/val-mini_000-0/trajectory.json"] {
        let (ok, text) = topvnav(&["report", run.to_str().unwrap(), "--out", run.join(target).to_str().unwrap()]);
        assert!(!ok && text.contains("is a file of the run folder"), "{target}: {text}");
    }
    assert_eq!(std::fs::read(run.join("episodes.jsonl")).unwrap(), before);
    assert_eq!(lines(&run.join("episodes.jsonl")).len(), 1);
    // A page of its own in the run folder is fine.
    assert!(topvnav(&["report", run.to_str().unwrap(), "--out", run.join("mine.html").to_str().unwrap()]).0);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn numbers_the_parser_refuses_are_named_and_a_forced_stop_that_counts_is_said() {
    let dir = tmp("toml");
    let cfg = dir.join("big.toml");
    std::fs::write(&cfg, "[reasoner.openai]\nretries = 99999999999999999999\n").unwrap();
    let (ok, text) = topvnav(&["eval", "--config", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert!(!ok && text.contains("big.toml: reasoner.openai.retries (line 2): number too large"), "{text}");
    let forced = dir.join("forced.toml");
    std::fs::write(&forced, "[sim.body]\nmax_steps = 20\n[sim.success]\nforced_stop_counts = true\n").unwrap();
    let out = dir.join("out");
    let (ok, text) = topvnav(&[
        "eval",
        "--limit",
        "1",
        "--reasoner",
        "frontier",
        "--config",
        forced.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(text.contains("warning: sim.success.forced_stop_counts = true"), "{text}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["forced_stop_counts"], true, "{s}");
    std::fs::remove_dir_all(&dir).ok();
}

/// One `val-mini` episode of the frontier explorer with the HTTP detector at `url`, into
/// `out`: whether it succeeded, and what it printed.
fn eval_with_detector(cfg: &str, url: &str, out: &std::path::Path) -> (bool, String) {
    let out = out.to_str().unwrap();
    topvnav(&[
        "eval",
        "--split",
        "val-mini",
        "--limit",
        "1",
        "--config",
        cfg,
        "--reasoner",
        "frontier",
        "--detector",
        "http",
        "--detector-url",
        url,
        "--out",
        out,
        "--quiet",
    ])
}
