//! `topvnav eval --reasoner openai` end to end against a model server started on 127.0.0.1:
//! the whole TopV-Nav pipeline asks it, and a broken model is survived and counted.

mod common;

use topvnav_testkit::{Reply, Server};

/// A server answering every chat-completions request with `content`.
fn serve(content: &str) -> (String, Server) {
    let server = Server::repeating(Reply::chat(content));
    (server.url("/v1"), server)
}

fn eval(url: &str, out: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    eval_with_output(url, out, extra).0
}

/// `topvnav eval` of three `val-mini` episodes with the model at `url`, as it ends.
fn run_eval(url: &str, out: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "eval",
        "--split",
        "val-mini",
        "--limit",
        "3",
        "--reasoner",
        "openai",
        "--base-url",
        url,
        "--model",
        "fake-vlm",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--fresh",
    ];
    args.extend_from_slice(extra);
    common::bin().args(&args).output().unwrap()
}

/// [`eval`], with the run's standard error and summary.
fn eval_with_output(
    url: &str,
    out: &std::path::Path,
    extra: &[&str],
) -> (serde_json::Value, String, serde_json::Value) {
    let o = run_eval(url, out, extra);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    let recs: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let summary = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    (
        recs.into_iter().find(|r| r["episode_id"] == "val-mini/000-2").unwrap(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
        summary,
    )
}

/// A model's answer to every question: `prose`, then the map's middle as the region, this
/// target, marker 1 scored `first` and markers 2 to 20 scored 0.5 (a zoomed view lists only
/// the markers it shows, and a reply that scores none of them is unusable).
fn answer(prose: &str, target: [f64; 2], first: f64) -> String {
    let others: String = (2..=20).map(|i| format!(", \"{i}\": 0.5")).collect();
    format!(
        "{prose} {{\"center\": [25.0, 25.0], \"target\": [{}, {}], \"scores\": {{\"1\": {first}{others}}}}}",
        target[0], target[1]
    )
}

#[test]
fn a_model_server_answers_the_pipeline_and_a_broken_one_is_counted() {
    let dir = std::env::temp_dir().join(format!("topvnav-openai-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    // A model that always points at the map's middle and likes marker 1.
    let (url, hits) = serve(&answer("The layout suggests a bedroom.", [25.5, 25.5], 0.9));
    let (r, err, summary) = eval_with_output(&url, &dir.join("good"), &["--cache", "off"]);
    let calls = r["reasoner_calls"].as_u64().unwrap();
    assert!(calls >= 2, "{r}");
    assert!(hits.hits() as u64 >= calls);
    // No question fell back because of the model (TopV-Nav's own hand-overs to the nearest
    // frontier, when every key area was visited, may happen: they are the method's).
    let failures = topvnav_eval::record::MODEL_FAILURES;
    assert!(r["fallbacks"].as_object().unwrap().keys().all(|k| !failures.contains(&k.as_str())), "{r}");
    assert!(!err.contains("warning"), "{err}");
    assert_eq!(summary["fallback_share"].as_f64(), Some(0.0));
    assert_eq!(summary["model_answered"], true, "{summary}");
    // Every question was asked under its answer's schema; the server did not refuse it.
    assert!(summary.get("structured_refused").is_none(), "{summary}");
    // A model that answers nonsense: every question falls back to the prior, counted, and
    // the run says loudly that its numbers are not the model's; no bad answer is cached.
    let (url, _) = serve("I cannot help with that.");
    let (r, err, summary) = eval_with_output(&url, &dir.join("bad"), &[]);
    let unusable = r["fallbacks"]["unusable_reply"].as_u64().unwrap();
    assert_eq!(unusable, r["reasoner_calls"].as_u64().unwrap(), "{r}");
    assert!(
        err.contains("were answered by the built-in reasoner because the model failed; mostly unusable_reply"),
        "{err}"
    );
    assert_eq!(summary["fallback_share"].as_f64(), Some(1.0));
    assert_eq!(summary["model_answered"], false, "{summary}");
    let cached = std::fs::read_dir(dir.join("bad").join("cache")).map(|d| d.count()).unwrap_or(0);
    assert_eq!(cached, 0, "an unusable reply was cached");
    // The saved decision says why the model was not used, with the prompt that was sent.
    let bad = dir.join("bad2");
    eval(&url, &bad, &["--cache", "off", "--save-maps"]);
    let decision = std::fs::read_dir(bad.join("maps"))
        .unwrap()
        .flat_map(|e| std::fs::read_dir(e.unwrap().path()).unwrap())
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|e| e == "json") && p.to_string_lossy().contains("decision-"))
        .expect("a saved decision");
    let d: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(decision).unwrap()).unwrap();
    let why = d["target"]["fallback"].as_str().unwrap_or_default();
    assert!(why.starts_with("unusable_reply"), "{d}");
    assert!(d["target"]["prompt"].as_str().is_some_and(|p| p.contains("looking for a")), "{d}");
    // The cache makes a rerun free: the second run sends nothing.
    let (url, hits) = serve(&answer("", [24.5, 25.5], 0.4));
    eval(&url, &dir.join("cached"), &[]);
    let first = hits.hits();
    assert!(first > 0);
    let cache_dir = dir.join("cached").join("cache");
    eval(&url, &dir.join("cached2"), &["--cache", "read"]);
    // The second run has its own OUT (no cache there): point it at the first run's cache.
    let cfg = dir.join("cfg.toml");
    std::fs::write(&cfg, format!("[reasoner]\ncache = \"read\"\ncache_dir = \"{}\"\n", cache_dir.display())).unwrap();
    let before = hits.hits();
    eval(&url, &dir.join("cached3"), &["--config", cfg.to_str().unwrap()]);
    assert_eq!(hits.hits(), before, "a cached rerun sent requests");
    // The cache is keyed on the server too: the same questions to another server are asked.
    let (other_url, other) = serve(&answer("", [24.5, 25.5], 0.4));
    eval(&other_url, &dir.join("cached4"), &["--config", cfg.to_str().unwrap()]);
    assert!(other.hits() > 0, "another server's answers came from the cache");
    // --fresh starts a new cache in OUT: the same run again asks the server again.
    let before = hits.hits();
    eval(&url, &dir.join("cached"), &[]);
    assert!(hits.hits() > before, "--fresh kept the old cache");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_server_that_cannot_answer_stops_the_run_before_its_first_episode() {
    let dir = std::env::temp_dir().join(format!("topvnav-preflight-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    // vLLM's answer to a model name it does not serve.
    let body = r#"{"error":{"message":"The model `fake-vlm` does not exist.","type":"NotFoundError","param":"model","code":404}}"#;
    let server = Server::repeating(Reply::status(404, body));
    let o = run_eval(&server.url("/v1"), &dir, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("did not answer a first test question: HTTP status 404: The model `fake-vlm` does not exist."),
        "{err}"
    );
    assert!(err.contains("hint:") && err.contains("/models lists the names"), "{err}");
    assert_eq!(server.hits(), 1, "one question, not one per step");
    let records = std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap_or_default();
    assert!(records.is_empty(), "{records}");
    // Without the preflight, the first questions of an episode failing alike stop the run.
    let cfg = dir.join("no-preflight.toml");
    std::fs::write(&cfg, "[reasoner.openai]\npreflight = false\nretries = 0\n").unwrap();
    let o = run_eval(&server.url("/v1"), &dir, &["--config", cfg.to_str().unwrap(), "--cache", "off"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains(
            "answered the first 3 questions of an episode with HTTP 404: The model `fake-vlm` does not exist."
        ),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_server_that_refuses_the_answer_schema_is_asked_for_free_text_and_the_run_says_so() {
    let dir = std::env::temp_dir().join(format!("topvnav-free-text-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let good = Reply::chat(&answer("", [25.5, 25.5], 0.9));
    let server = Server::answering(move |body| {
        if body.contains("\"response_format\"") {
            Reply::status(
                400,
                r#"{"error":{"message":"response_format json_schema is not supported by this server","type":"BadRequestError","param":null,"code":400}}"#,
            )
        } else {
            good.clone()
        }
    });
    let (_, err, summary) = eval_with_output(&server.url("/v1"), &dir, &["--cache", "off"]);
    assert_eq!(err.matches("refused structured answers").count(), 1, "said once: {err}");
    assert!(summary["structured_refused"].as_str().unwrap().contains("json_schema is not supported"), "{summary}");
    assert_eq!(summary["model_answered"], true, "{summary}");
    assert_eq!(summary["fallback_share"].as_f64(), Some(0.0), "no question fell back for it");
    let with_schema = server.bodies().iter().filter(|b| b.contains("\"response_format\"")).count();
    assert_eq!(with_schema, 1, "only the preflight was asked under the schema");
    std::fs::remove_dir_all(&dir).ok();
}

/// `topvnav eval --detector http` against a detection server that answers 503 to every
/// frame: the run finishes, and every frame is counted, as an HTTP failure or, once the
/// circuit opened, as `circuit_open`.
#[test]
fn an_eval_with_a_dead_detection_server_finishes_and_counts_every_frame() {
    let dir = std::env::temp_dir().join(format!("topvnav-detector-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    let server = Server::repeating(Reply::status(503, "{\"error\": \"no GPU\"}"));
    let url = server.url("/detect");
    let args = [
        "eval",
        "--split",
        "val-mini",
        "--limit",
        "1",
        "--reasoner",
        "frontier",
        "--detector",
        "http",
        "--detector-url",
        &url,
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ];
    let o = common::bin().args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap();
    let r: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    let failures = r["detector_failures"]["http_error"].as_u64().unwrap();
    let open = r["detector_failures"]["circuit_open"].as_u64().unwrap_or(0);
    // One frame per observation the agent saw (every step's, the start's included, not the
    // frame after the final stop): the first five asked the server and failed, after which
    // the circuit breaker left it alone for its cool-down (60 s, longer than the episode).
    let steps = r["steps"].as_u64().unwrap();
    assert_eq!((failures, failures + open), (5, steps), "{r}");
    assert_eq!(server.hits() as u64, failures);
    assert!(!r["success"].as_bool().unwrap(), "no detections, no goal: {r}");
    // Without a URL the flag is refused with a message that says what is missing.
    let o = common::bin().args(["eval", "--detector", "http", "--out", dir.to_str().unwrap()]).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--detector-url"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_model_bound_run_keeps_several_questions_in_flight_and_its_results_do_not_depend_on_how_many() {
    // A server that answers every question after 30 ms.
    let content = answer("East.", [27.0, 25.5], 0.9);
    let run = |concurrency: &str, name: &str| {
        let server = Server::repeating(Reply::chat(&content).after(std::time::Duration::from_millis(30)));
        let out = common::tmp(name);
        let args = ["--concurrency", concurrency];
        let (_, _, summary) = eval_with_output(&server.url("/v1"), &out, &args);
        // episodes.jsonl is in the order episodes finished.
        let mut recs = common::records(&out);
        recs.sort_by_key(|r| r["episode_id"].as_str().unwrap_or_default().to_string());
        (recs, summary, server.most_in_flight())
    };
    let (one, s1, most1) = run("1", "concurrency-1");
    let (four, s4, most4) = run("3", "concurrency-3");
    assert_eq!(most1, 1, "one episode at a time asks one question at a time");
    assert!(most4 >= 2, "three episodes in flight: at most {most4} questions were waiting at once");
    assert_eq!(one.len(), 3);
    for key in ["sr", "spl", "soft_spl", "distance_to_goal"] {
        assert_eq!(s1[key], s4[key], "{key}");
    }
    for (a, b) in one.iter().zip(&four) {
        for key in ["episode_id", "success", "steps", "spl", "decisions", "reasoner_calls", "fallbacks"] {
            assert_eq!(a[key], b[key], "{key}");
        }
        // Every request waited at least 30 ms on the server: the records say where the
        // time went.
        let waited = a["seconds_model"].as_f64().unwrap();
        assert!(
            waited >= 0.03 * a["reasoner_calls"].as_f64().unwrap() * 0.9,
            "{waited} s for {} calls",
            a["reasoner_calls"]
        );
        // The agent's computing and its waiting on the server are parts of the episode's
        // wall time, apart: each positive, together no more than the whole.
        let (computed, whole) = (a["seconds_agent"].as_f64().unwrap(), a["seconds"].as_f64().unwrap());
        assert!(computed > 0.0 && computed + waited <= whole + 1e-6, "{computed} + {waited} s of {whole} s");
    }
}
