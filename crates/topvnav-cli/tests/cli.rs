//! The `topvnav` binary end to end.

use std::path::Path;

mod common;
use common::{lines, tmp, topvnav};

#[test]
fn eval_writes_results_and_resumes_without_repeating() {
    let dir = tmp("eval");
    let out = dir.to_str().unwrap();
    let (ok, text) = topvnav(&["eval", "--split", "val-mini", "--limit", "2", "--out", out, "--quiet"]);
    assert!(ok, "{text}");
    assert!(text.contains("SPL"), "{text}");
    assert_eq!(lines(&dir.join("episodes.jsonl")).len(), 2);
    // Simulate a run killed mid-write: a torn last line.
    let mut body = std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap();
    body.push_str("{\"episode_id\": \"val-mini/001-");
    std::fs::write(dir.join("episodes.jsonl"), body).unwrap();
    let (ok, text) = topvnav(&["eval", "--split", "val-mini", "--limit", "4", "--out", out, "--quiet"]);
    assert!(ok, "{text}");
    assert!(text.contains("resuming: 2 of 4"), "{text}");
    let recs = lines(&dir.join("episodes.jsonl"));
    let ids: std::collections::BTreeSet<_> =
        recs.iter().map(|r| r["episode_id"].as_str().unwrap().to_string()).collect();
    assert_eq!(recs.len(), 4);
    assert_eq!(ids.len(), 4);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 4);
    let sr = recs.iter().filter(|r| r["success"] == true).count() as f64 / 4.0;
    assert!((summary["sr"].as_f64().unwrap() - sr).abs() < 1e-12);
    let spl = recs.iter().map(|r| r["spl"].as_f64().unwrap()).sum::<f64>() / 4.0;
    assert!((summary["spl"].as_f64().unwrap() - spl).abs() < 1e-12);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn resuming_under_another_configuration_is_refused_and_keeps_the_records() {
    let dir = tmp("eval-mixed");
    let out = dir.to_str().unwrap();
    let (ok, text) = topvnav(&["eval", "--split", "val-mini", "--limit", "1", "--out", out, "--quiet"]);
    assert!(ok, "{text}");
    let before = std::fs::read(dir.join("episodes.jsonl")).unwrap();
    let config = std::fs::read(dir.join("config.toml")).unwrap();
    let args = ["eval", "--split", "val-mini", "--limit", "2", "--out", out, "--quiet", "--preset", "no-grid"];
    let (ok, text) = topvnav(&args);
    assert!(!ok, "{text}");
    assert!(text.contains("holds 1 episodes run with another configuration"), "{text}");
    assert!(text.contains("topvnav.avpg.grid (true vs false)") && text.contains("--fresh"), "{text}");
    assert_eq!(std::fs::read(dir.join("episodes.jsonl")).unwrap(), before);
    assert_eq!(std::fs::read(dir.join("config.toml")).unwrap(), config);
    // --fresh starts over under the new configuration.
    let (ok, text) = topvnav(&[&args[..], &["--fresh"]].concat());
    assert!(ok, "{text}");
    assert_eq!(lines(&dir.join("episodes.jsonl")).len(), 2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn render_writes_readable_images() {
    let dir = tmp("render");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene = root.join("examples/house.json");
    let (ok, text) = topvnav(&[
        "render",
        "--scene",
        scene.to_str().unwrap(),
        "--pose",
        "5.0",
        "1.5",
        "0.0",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    for f in ["000.rgb.png", "000.depth.png", "000.semantic.png", "plan.png"] {
        let img = image::open(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        if f != "plan.png" {
            assert_eq!((img.width(), img.height()), (640, 480), "{f}");
        }
    }
    // Facing east through the bathroom door at x = 6: the far bathroom wall's inner face is
    // at x = 8.45, 3.45 m ahead, so the raw depth at the centre reads 3450 mm.
    let raw = image::open(dir.join("000.depth-mm.png")).unwrap().into_luma16();
    let mm = raw.get_pixel(320, 240)[0];
    assert!((i32::from(mm) - 3450).abs() <= 1, "{mm} mm");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_inputs_get_clear_errors() {
    let dir = tmp("bad");
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"name": "x", "rooms": [{"type": "attic", "polygon": [[0,0],[1,0],[1,1]]}], "walls": []}"#)
        .unwrap();
    let (ok, text) = topvnav(&["render", "--scene", bad.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert!(!ok);
    assert!(text.contains("bad.json: rooms[0].type"), "{text}");
    assert!(!text.contains("panicked"), "{text}");
    let (ok, text) = topvnav(&["eval", "--split", "no-such-split", "--out", dir.to_str().unwrap()]);
    assert!(!ok);
    assert!(text.contains("no-such-split") && text.contains("val-mini"), "{text}");
    // A split file with two unplayable episodes among good ones: both named at once, nothing run.
    let split = dir.join("split.json");
    assert!(topvnav(&["episodes", "--split", "val-mini", "--out", split.to_str().unwrap()]).0);
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&split).unwrap()).unwrap();
    v["episodes"][3]["start"]["position"] = serde_json::json!([-500.0, -500.0]);
    v["episodes"][7]["scene"] = serde_json::json!({"file": "no-such-house.json"});
    std::fs::write(&split, v.to_string()).unwrap();
    let out = dir.join("run");
    let (ok, text) = topvnav(&["eval", "--split", split.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!ok);
    let (e3, e7) = (v["episodes"][3]["id"].as_str().unwrap(), v["episodes"][7]["id"].as_str().unwrap());
    assert!(text.contains("2 of 30 episodes cannot be played"), "{text}");
    assert!(text.contains(&format!("episode {e3}: start")) && text.contains(&format!("{e7}: ")), "{text}");
    assert!(text.contains("no-such-house.json"), "{text}");
    assert!(!out.join("episodes.jsonl").exists());
    // The refusal names the command that writes the playable part, and that command does.
    let cmd = format!("topvnav episodes --split {} --out playable.json", split.display());
    assert!(text.contains(&cmd), "{text}");
    let playable = dir.join("playable.json");
    let (ok, text) = topvnav(&["episodes", "--split", split.to_str().unwrap(), "--out", playable.to_str().unwrap()]);
    assert!(ok && text.contains("wrote 28 episodes") && text.contains("left out 1 episode: start"), "{text}");
    let written: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&playable).unwrap()).unwrap();
    assert_eq!(written["episodes"].as_array().unwrap().len(), 28);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_second_run_into_a_folder_in_use_is_refused_and_a_dead_runs_lock_is_taken_over() {
    let dir = tmp("lock");
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.to_str().unwrap();
    // A live process (this test) holds the folder: the run refuses, names it, writes nothing.
    std::fs::write(dir.join(".lock"), format!("{}\n", std::process::id())).unwrap();
    let args = ["eval", "--split", "val-mini", "--limit", "1", "--reasoner", "frontier", "--out", out, "--quiet"];
    let (ok, text) = topvnav(&args);
    assert!(!ok);
    assert!(text.contains(&format!("in use by process {}", std::process::id())), "{text}");
    assert!(!dir.join("episodes.jsonl").exists());
    // A process that has ended left it (killed): the run takes it over, says so, releases it.
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    std::fs::write(dir.join(".lock"), format!("{dead}\n")).unwrap();
    let (ok, text) = topvnav(&args);
    assert!(ok, "{text}");
    assert!(text.contains(&format!("process {dead}) is no longer running")), "{text}");
    assert!(!dir.join(".lock").exists());
    assert_eq!(lines(&dir.join("episodes.jsonl")).len(), 1);
    // --concurrency (alias --jobs) is bounded.
    let (ok, text) = topvnav(&["eval", "--split", "val-mini", "--jobs", "10000", "--out", out]);
    assert!(!ok && text.contains("--concurrency 10000"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn oracle_walk_round_trips_through_render() {
    let dir = tmp("walk");
    let poses = dir.join("poses.json");
    let (ok, text) = topvnav(&[
        "episodes",
        "--split",
        "val-mini",
        "--oracle-walk",
        "val-mini/000-0",
        "--poses-out",
        poses.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(text.contains("success true"), "{text}");
    let walk: Vec<[f64; 3]> = serde_json::from_str(&std::fs::read_to_string(&poses).unwrap()).unwrap();
    assert!(walk.len() > 5);
    let split = dir.join("split.json");
    let (ok, text) = topvnav(&["episodes", "--split", "val-mini", "--out", split.to_str().unwrap()]);
    assert!(ok, "{text}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&split).unwrap()).unwrap();
    let seed = v["episodes"][0]["scene"]["seed"].as_u64().unwrap().to_string();
    let (ok, text) =
        topvnav(&["render", "--seed", &seed, "--poses", poses.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert!(ok, "{text}");
    assert!(dir.join(format!("{:03}.rgb.png", walk.len() - 1)).exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn demo_takes_a_configuration_file() {
    let dir = tmp("demo");
    let cfg = dir.join("short.toml");
    // The episode is cut after 5 actions (the initial look-around alone takes 12): a forced
    // stop of the environment, never a success.
    std::fs::write(&cfg, "[sim.body]\nmax_steps = 5\n").unwrap();
    let out = dir.join("out");
    let (ok, text) = topvnav(&[
        "demo",
        "--split",
        "val-mini",
        "--episode",
        "0",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    let recs = lines(&out.join("episodes.jsonl"));
    assert_eq!(recs.len(), 1);
    assert_eq!(recs[0]["steps"], 5, "{}", recs[0]);
    assert_eq!((recs[0]["end_reason"].as_str(), recs[0]["success"].as_bool()), (Some("step_limit"), Some(false)));
    // A misspelt key is named with its file.
    std::fs::write(&cfg, "[sim.body]\nmax_stepz = 5\n").unwrap();
    let (ok, text) = topvnav(&["demo", "--config", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!ok);
    assert!(text.contains("short.toml") && text.contains("max_stepz"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_ground_truth_detector_is_spelt_as_in_the_configuration_file() {
    let dir = tmp("gt");
    for (spelling, out) in [("ground_truth", "a"), ("ground-truth", "b")] {
        let out = dir.join(out);
        let (ok, text) = topvnav(&[
            "eval",
            "--split",
            "val-mini",
            "--limit",
            "1",
            "--reasoner",
            "frontier",
            "--detector",
            spelling,
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{spelling}: {text}");
        let cfg = std::fs::read_to_string(out.join("config.toml")).unwrap();
        assert!(cfg.contains("kind = \"ground_truth\""), "{spelling}: {cfg}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn map_takes_the_configuration_and_presets_as_eval_does() {
    let dir = tmp("map");
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec!["map", "--split", "val-mini", "--episode", "0", "--steps", "30", "--out"];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        topvnav(&args)
    };
    // The paper's setup: the whole 50 m map on the 1000 x 1000 image, 20 px/m.
    let out = dir.join("paper");
    let (ok, text) = run(&out, &["--preset", "paper"]);
    assert!(ok, "{text}");
    let first = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "json"))
        .expect("a layout record");
    let layout: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(first).unwrap()).unwrap();
    assert_eq!(layout["scale"].as_f64(), Some(20.0), "{layout}");
    assert_eq!(layout["drawn"]["view"], "full");
    // A configuration file's AVPG settings count, and the flags switch elements off on top.
    let cfg = dir.join("small.toml");
    std::fs::write(
        &cfg,
        "[topvnav.avpg]
width = 400
height = 300
",
    )
    .unwrap();
    let out = dir.join("small");
    let (ok, text) = run(&out, &["--config", cfg.to_str().unwrap(), "--no-grid"]);
    assert!(ok, "{text}");
    let png = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "png"))
        .unwrap();
    let img = image::open(png).unwrap();
    assert_eq!((img.width(), img.height()), (400, 300));
    // An unknown preset is named with the ones there are.
    let (ok, text) = run(&out, &["--preset", "paper,nope"]);
    assert!(!ok && text.contains("nope") && text.contains("no-grid"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_simulated_detector_gives_the_same_episodes_whatever_the_order_and_the_jobs() {
    // Episodes 0–3 with one job, then shard 0/2 of them (episodes 0 and 2) with two jobs:
    // each episode's detections are keyed on its id, so they act the same either way.
    let dir = tmp("determinism");
    let (a, b) = (dir.join("a"), dir.join("b"));
    let run = |out: &Path, limit: &str, jobs: &str, shard: Option<&str>| {
        let mut args = vec!["eval", "--split", "val-mini", "--reasoner", "frontier", "--limit", limit, "--jobs", jobs];
        if let Some(s) = shard {
            args.extend(["--shard", s]);
        }
        args.extend(["--out", out.to_str().unwrap(), "--quiet"]);
        let (ok, text) = topvnav(&args);
        assert!(ok, "{text}");
    };
    run(&a, "4", "1", None);
    run(&b, "4", "2", Some("0/2"));
    let by_id = |p: &Path| -> std::collections::BTreeMap<String, serde_json::Value> {
        lines(&p.join("episodes.jsonl"))
            .into_iter()
            .map(|r| (r["episode_id"].as_str().unwrap().to_string(), r))
            .collect()
    };
    let (ra, rb) = (by_id(&a), by_id(&b));
    assert_eq!(rb.len(), 2);
    for (id, r) in &rb {
        for key in ["success", "steps", "spl", "path_length", "stopped_at_false_detection", "goals_forgotten"] {
            assert_eq!(r[key], ra[id][key], "{id} {key}");
        }
        let actions = |p: &Path| {
            let t: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(p.join("maps").join(id.replace('/', "_")).join("trajectory.json")).unwrap(),
            )
            .unwrap();
            t["actions"].clone()
        };
        assert_eq!(actions(&a), actions(&b), "{id}: the same actions");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn episodes_on_your_own_scenes_skip_a_sealed_goal_say_why_and_run() {
    // Two copies of the example house, one with the bathroom's door walled up: its toilet
    // cannot be reached.
    let dir = tmp("own-scenes");
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = std::fs::read_to_string(root.join("examples/house.json")).unwrap();
    std::fs::write(scenes.join("a-open.json"), &text).unwrap();
    let mut sealed: serde_json::Value = serde_json::from_str(&text).unwrap();
    sealed["doors"].as_array_mut().unwrap().retain(|d| d["center"] != serde_json::json!([6, 1.5]));
    std::fs::write(scenes.join("b-sealed.json"), sealed.to_string()).unwrap();
    std::fs::write(scenes.join("c-broken.json"), "{ not a scene").unwrap();
    let out = dir.join("split.json");
    let args = ["episodes", "--scenes", scenes.to_str().unwrap(), "--goals", "toilet,bed", "--per-scene", "4"];
    let (ok, text) = topvnav(&[&args[..], &["--out", out.to_str().unwrap()]].concat());
    assert!(ok, "{text}");
    assert!(text.contains("b-sealed.json: no toilet episode: no toilet is reachable"), "{text}");
    assert!(text.contains("skipped") && text.contains("c-broken.json"), "{text}");
    let split: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let eps = split["episodes"].as_array().unwrap();
    assert_eq!(eps.len(), 8, "4 per readable scene");
    let in_file = |e: &serde_json::Value, f: &str| e["scene"]["file"].as_str().is_some_and(|p| p.ends_with(f));
    assert!(eps.iter().any(|e| in_file(e, "a-open.json") && e["goal"] == "toilet"));
    assert!(eps.iter().filter(|e| in_file(e, "b-sealed.json")).all(|e| e["goal"] == "bed"));
    assert!(eps.iter().all(|e| e["geodesic_distance"].as_f64().unwrap() >= 1.0), "{eps:?}");
    // The same seed and files give the same split; the split runs.
    let again = dir.join("again.json");
    let (ok, _) = topvnav(&[&args[..], &["--out", again.to_str().unwrap()]].concat());
    assert!(ok);
    assert_eq!(std::fs::read_to_string(&out).unwrap(), std::fs::read_to_string(&again).unwrap());
    let run = dir.join("run");
    let (ok, text) = topvnav(&[
        "eval",
        "--split",
        out.to_str().unwrap(),
        "--limit",
        "2",
        "--reasoner",
        "frontier",
        "--out",
        run.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(ok, "{text}");
    assert_eq!(lines(&run.join("episodes.jsonl")).len(), 2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_split_of_scenes_depends_on_the_files_not_their_folder_and_other_json_is_named_once() {
    let dir = tmp("scene-folders");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text = std::fs::read_to_string(root.join("examples/house.json")).unwrap();
    let split_of = |folder: &str, extra: bool| -> (Vec<serde_json::Value>, String) {
        let scenes = dir.join(folder);
        std::fs::create_dir_all(&scenes).unwrap();
        std::fs::write(scenes.join("a.json"), &text).unwrap();
        std::fs::write(scenes.join("b.json"), text.replace("\"name\": \"example:", "\"name\": \"b:")).unwrap();
        if extra {
            std::fs::write(scenes.join("labels.json"), "{\"chair\": 3}").unwrap();
            std::fs::write(scenes.join("meta.json"), "[1, 2]").unwrap();
        }
        let out = dir.join(format!("{folder}.json"));
        let (ok, said) = topvnav(&["episodes", "--scenes", scenes.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(ok, "{said}");
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
        (v["episodes"].as_array().unwrap().clone(), said)
    };
    let (a, _) = split_of("fa", false);
    let (b, said) = split_of("fb", true);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            (&x["goal"], &x["start"], &x["geodesic_distance"]),
            (&y["goal"], &y["start"], &y["geodesic_distance"])
        );
    }
    assert_eq!(said.matches("not scenes").count(), 1, "{said}");
    assert!(said.contains("labels.json, meta.json") && !said.contains("skipped"), "{said}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_semantic_map_imports_into_scenes_a_split_and_an_evaluation() {
    use topvnav_semmap::npz::{map_arrays, write_npz};
    let dir = tmp("import");
    std::fs::create_dir_all(&dir).unwrap();
    // Two 3 × 4 m rooms (60 × 80 cells of 5 cm) 0.25 m apart, a 1 m door between them; a
    // chair in one, a sofa and a vase in the other.
    let (rows, cols) = (140usize, 90usize);
    let mut sem = vec![0u8; 4 * rows * cols];
    let mut set = |ch: usize, r: std::ops::Range<usize>, c: std::ops::Range<usize>| {
        for y in r {
            for x in c.clone() {
                sem[ch * rows * cols + y * cols + x] = 1;
            }
        }
    };
    set(0, 5..65, 5..85);
    set(0, 70..130, 5..85);
    set(0, 65..70, 35..55);
    set(1, 20..30, 20..28);
    set(2, 110..125, 30..70);
    set(3, 80..82, 60..62);
    let map = dir.join("two_rooms.npz");
    write_npz(&map, &map_arrays(&sem, [4, rows, cols], &["chair", "couch", "vase"], [0.0, -5.0])).unwrap();
    let scenes = dir.join("homes");
    let split = dir.join("homes.json");
    let (ok, text) = topvnav(&[
        "scenes",
        "import-semantic-maps",
        map.to_str().unwrap(),
        "--out",
        scenes.to_str().unwrap(),
        "--split-out",
        split.to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(text.contains("two_rooms_0.json") && text.contains("1 chair, 1 sofa"), "{text}");
    assert!(text.contains("no name of ours") && text.contains("vase (1 parts)"), "{text}");
    assert!(text.contains("episodes drawn on the scenes"), "{text}");
    assert!(scenes.join("two_rooms_0.json").is_file());
    let (ok, text) = topvnav(&[
        "eval",
        "--split",
        split.to_str().unwrap(),
        "--limit",
        "1",
        "--reasoner",
        "frontier",
        "--quiet",
        "--out",
        dir.join("run").to_str().unwrap(),
    ]);
    assert!(ok, "{text}");
    assert!(text.contains("SPL"), "{text}");
    // A map that is not one is named.
    std::fs::write(dir.join("bad.npz"), b"not a zip").unwrap();
    let (ok, text) = topvnav(&[
        "scenes",
        "import-semantic-maps",
        dir.join("bad.npz").to_str().unwrap(),
        "--out",
        scenes.to_str().unwrap(),
    ]);
    assert!(!ok && text.contains("bad.npz"), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}
