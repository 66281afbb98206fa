//! Whole episodes against hostile model and detection servers on 127.0.0.1 (started and
//! stopped by the tests, every request bounded in time and size): garbage, server errors,
//! 429 with Retry-After, stalls, a byte a second, 2 MB and endless bodies, invalid UTF-8,
//! NaN and 1e999, unknown and negative marker ids, an echoed API key; for the detector also
//! 10,000 detections and full-frame masks. Each case asserts that the episode finishes, that
//! the failure is counted under its cause, that nothing panicked, and that the process's peak
//! memory stays under [`PEAK_RSS_LIMIT_KB`].

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;
use topvnav_eval::config::{DetectorKind, EvalConfig, ReasonerKind};
use topvnav_eval::{assemble, stats::BOOTSTRAP_SEED};
use topvnav_sim::{Env, House, Split};
use topvnav_testkit::{Body, Reply, Server};

/// The most memory (peak resident set, all tests of this file together) the hostile replies
/// may cost: a 2 MB reply, an endless one cut at 4 MiB, 10,000 detections, 1,000 full-frame
/// masks must all stay far below it.
const PEAK_RSS_LIMIT_KB: u64 = 1024 * 1024;

/// The process's peak resident set, kB (Linux; elsewhere 0).
fn peak_rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

/// What one episode left: questions asked, fallbacks and detector failures by cause, steps.
struct Outcome {
    calls: u32,
    fallbacks: BTreeMap<String, u32>,
    http_statuses: BTreeMap<String, u32>,
    detector: BTreeMap<String, u32>,
    steps: usize,
    raw_replies: Vec<String>,
}

/// A short episode (at most `steps` steps, a decision every 5) of `val-mini` with `cfg`'s
/// reasoner and detector.
fn episode_of(mut cfg: EvalConfig, steps: usize) -> Outcome {
    cfg.sim.body.max_steps = steps;
    cfg.agent.decision_interval = 5;
    let split = Split::named_or_file("val-mini").unwrap();
    let ep = split.episodes[1].clone();
    let house = Arc::new(House::new(ep.scene.load(Path::new("")).unwrap(), &cfg.sim.body));
    let mut env = Env::new(house, cfg.sim, ep.clone()).unwrap();
    let out = std::env::temp_dir().join(format!("topvnav-hostile-{}-{BOOTSTRAP_SEED}", std::process::id()));
    let mut agent = assemble::agent(&cfg, ep.goal, &ep.id, &out).unwrap();
    let mut raw_replies = Vec::new();
    while env.end().is_none() {
        let before = agent.decisions;
        let a = agent.act(env.observation());
        if agent.decisions > before {
            if let Some(log) = agent.selector().last_log() {
                raw_replies.extend(log.target.iter().filter_map(|t| t.raw.clone()));
            }
        }
        env.step(a);
    }
    let stats = agent.selector().stats();
    Outcome {
        calls: stats.calls,
        fallbacks: stats.fallbacks,
        http_statuses: stats.http_statuses,
        detector: agent.detector_failures.clone(),
        steps: env.metrics().steps,
        raw_replies,
    }
}

/// [`episode_of`] with at most 60 steps.
fn episode(cfg: EvalConfig) -> Outcome {
    episode_of(cfg, 60)
}

/// A model at `server`, asked with short timeouts and one retry, the circuit opened after
/// three failed questions.
fn model(server: &Server) -> EvalConfig {
    let mut cfg = EvalConfig::default();
    let r = &mut cfg.reasoner;
    r.kind = ReasonerKind::Openai;
    r.openai.base_url = Some(server.url("/v1"));
    r.openai.model = Some("hostile".into());
    r.openai.timeout_s = 0.4;
    r.openai.retries = 1;
    r.openai.max_backoff_s = 0.05;
    r.openai.breaker_failures = 3;
    r.cache = topvnav_mllm::CacheMode::Off;
    cfg
}

/// Asserts the episode ran to its end and every question fell back under `cause` (or, once
/// the circuit opened, `circuit_open`).
fn all_fell_back(o: &Outcome, cause: &str) {
    assert!((1..=60).contains(&o.steps), "the episode ends within its budget: {}", o.steps);
    assert!(o.calls > 0, "the agent asked questions");
    let by_cause = o.fallbacks.get(cause).copied().unwrap_or(0);
    let open = o.fallbacks.get("circuit_open").copied().unwrap_or(0);
    assert!(by_cause > 0, "{cause}: {:?}", o.fallbacks);
    assert_eq!(by_cause + open, o.calls, "{cause}: {:?} of {}", o.fallbacks, o.calls);
    assert!(peak_rss_kb() < PEAK_RSS_LIMIT_KB, "peak RSS {} kB", peak_rss_kb());
}

const GOOD: &str = "{\"center\": [25.0, 25.0], \"target\": [25.0, 25.0], \"scores\": {\"1\": 0.5}}";

/// A good answer to the question in `request`: the middle of the range its image covers (the
/// prompt says "The image covers x from A to B and y from C to D") and a score for every
/// marker number a map can show, so that it is usable wherever the episode has led the
/// agent; `prefix` comes before it.
fn good_for(request: &str, prefix: &str) -> String {
    let range = request.split("The image covers x from ").nth(1).and_then(|rest| {
        let nums: Vec<f64> = rest
            .split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
            .filter(|t| !t.is_empty() && *t != "-" && *t != ".")
            .take(4)
            .filter_map(|t| t.parse().ok())
            .collect();
        (nums.len() == 4).then(|| ((nums[0] + nums[1]) / 2.0, (nums[2] + nums[3]) / 2.0))
    });
    let (x, y) = range.unwrap_or((25.0, 25.0));
    let scores: Vec<String> = (1..=40).map(|i| format!("\"{i}\": 0.5")).collect();
    format!(
        "{prefix}{{\"center\": [{x:.2}, {y:.2}], \"target\": [{x:.2}, {y:.2}], \"scores\": {{{}}}}}",
        scores.join(", ")
    )
}

#[test]
fn a_model_server_answering_garbage_errors_or_nonsense_numbers_is_survived_and_counted() {
    for (reply, cause) in [
        (Reply::ok("<<< not json >>>"), "unusable_reply"),
        (Reply::status(500, "{}"), "http_error"),
        (Reply::status(302, ""), "redirect"),
        (Reply::status(401, "{\"error\": \"bad key\"}"), "http_error"),
        (Reply::ok("x").sent(Body::Raw(vec![b'{', 0xFF, 0xFE, b'}'])), "unusable_reply"),
        (Reply::chat("{\"target\": [NaN, 1e999], \"scores\": {\"1\": 1e999}}"), "unusable_reply"),
    ] {
        let status = reply.status;
        let server = Server::repeating(reply);
        let o = episode(model(&server));
        all_fell_back(&o, cause);
        // HTTP errors are counted by status too, one per question that reached the server.
        let by_status = o.http_statuses.get(&status.to_string()).copied();
        assert_eq!(
            by_status,
            (cause == "http_error").then(|| o.fallbacks["http_error"]),
            "{status}: {:?}",
            o.http_statuses
        );
    }
    // Scores only for markers that do not exist: the PTD question falls back wherever its
    // view shows a marker (at most one per decision; a zoomed view that shows none asks for
    // no scores, and its target is usable), while the DMS question's point, [25, 25], is.
    let ids = "{\"target\": [25, 25], \"scores\": {\"-3\": 0.5, \"99\": 0.4, \"1e9\": 0.2}}";
    let server = Server::repeating(Reply::chat(ids));
    let o = episode(model(&server));
    assert!(o.calls >= 2 && o.calls.is_multiple_of(2));
    let unusable = o.fallbacks.get("unusable_reply").copied().unwrap_or(0);
    assert!(unusable >= 1 && unusable <= o.calls / 2, "{:?} of {} calls", o.fallbacks, o.calls);
    assert_eq!(o.fallbacks.len(), 1);
}

#[test]
fn stalling_trickling_huge_and_endless_model_replies_cost_a_bounded_wait() {
    let huge = Reply::chat(&"{".repeat(2 * 1024 * 1024));
    for (reply, cause) in [
        (Reply::chat(GOOD).after(Duration::from_secs(3)), "timeout"),
        (Reply::chat(GOOD).sent(Body::Drip(Duration::from_secs(1))), "timeout"),
        (huge, "unusable_reply"),
        (Reply::ok("").sent(Body::Endless { limit: 64 * 1024 * 1024 }), "unusable_reply"),
    ] {
        let server = Server::repeating(reply);
        let o = episode(model(&server));
        all_fell_back(&o, cause);
        // Once three questions failed on the server's side, it is left alone.
        if cause == "timeout" {
            assert!(o.fallbacks.get("circuit_open").copied().unwrap_or(0) > 0, "{:?}", o.fallbacks);
            assert!(server.hits() <= 3 * 2, "{} requests to a hung server", server.hits());
        }
    }
}

#[test]
fn a_429_with_retry_after_is_waited_out_and_the_answer_used() {
    let mut first = true;
    let server = Server::answering(move |request| {
        if std::mem::take(&mut first) {
            Reply::status(429, "{}").header("Retry-After", "0.2")
        } else {
            Reply::chat(&good_for(request, ""))
        }
    });
    let o = episode(model(&server));
    assert!(o.calls > 0 && o.fallbacks.is_empty(), "{:?}", o.fallbacks);
    assert_eq!(server.hits() as u32, o.calls + 1, "one retry after the 429");
}

#[test]
fn an_api_key_echoed_by_the_server_is_never_stored() {
    let key = "sk-topvnav-test-9f8e7d";
    let var = format!("TOPVNAV_HOSTILE_KEY_{}", std::process::id());
    std::env::set_var(&var, key);
    let prefix = format!("Your key is {key}. ");
    let server = Server::answering(move |request| Reply::chat(&good_for(request, &prefix)));
    let mut cfg = model(&server);
    cfg.reasoner.openai.api_key_env = var;
    let o = episode(cfg);
    assert!(o.fallbacks.is_empty(), "{:?}", o.fallbacks);
    assert!(!o.raw_replies.is_empty());
    assert!(o.raw_replies.iter().all(|r| !r.contains(key) && r.contains("[redacted]")), "{:?}", o.raw_replies);
}

/// A detection server at `server` with a short timeout, the circuit opened after three
/// failed frames.
fn detector(server: &Server) -> EvalConfig {
    let mut cfg = EvalConfig::default();
    cfg.detector.kind = DetectorKind::Http;
    cfg.detector.http.url = Some(server.url("/detect"));
    cfg.detector.http.timeout_s = 0.3;
    cfg.detector.http.breaker_failures = 3;
    cfg
}

#[test]
fn a_detection_server_sending_floods_garbage_or_nothing_is_survived_and_counted() {
    let flood = |n: usize, mask: &str| {
        let d = format!("{{\"category\": \"chair\", \"score\": 0.9, \"box\": [0, 0, 640, 480]{mask}}}");
        format!("{{\"detections\": [{}]}}", vec![d; n].join(","))
    };
    let full_mask = ", \"mask\": {\"rle\": {\"size\": [480, 640], \"counts\": [0, 307200]}}";
    let polygon = ", \"mask\": {\"polygon\": [[0, 0], [640, 0], [640, 480], [0, 480]]}";
    for (reply, cause) in [
        (Reply::ok(flood(10_000, "")), "detections_cut"),
        (Reply::ok(flood(10_000, polygon)), "detections_cut"),
        (Reply::ok(flood(1_000, full_mask)), "masks_cut"),
        (Reply::ok("garbage"), "unusable_reply"),
        (Reply::ok("x").sent(Body::Raw(vec![0xFF; 16])), "unusable_reply"),
        (Reply::status(503, "{}"), "http_error"),
        (Reply::ok("").sent(Body::Endless { limit: 64 * 1024 * 1024 }), "reply_too_large"),
        (Reply::ok(format!("{{\"detections\": [{}", "{".repeat(2 * 1024 * 1024))), "unusable_reply"),
        (
            Reply::ok("{\"detections\": [{\"category\": \"chair\", \"score\": NaN, \"box\": [0, 0, 1e999, 9]}]}"),
            "unusable_reply",
        ),
        (Reply::status(429, "{}").header("Retry-After", "1"), "http_error"),
        (Reply::ok("{\"detections\": []}").sent(Body::Drip(Duration::from_secs(1))), "timeout"),
        (Reply::ok("{}").after(Duration::from_secs(3)), "timeout"),
    ] {
        let server = Server::repeating(reply);
        let o = episode_of(detector(&server), 24);
        assert!((1..=24).contains(&o.steps), "{cause}: the episode ends within its budget");
        let n = o.detector.get(cause).copied().unwrap_or(0);
        assert!(n > 0, "{cause}: {:?}", o.detector);
        if matches!(cause, "timeout" | "http_error") {
            // Three failed frames open the circuit: the server is asked no more.
            assert!(o.detector.get("circuit_open").copied().unwrap_or(0) > 0, "{:?}", o.detector);
            assert!(server.hits() <= 4, "{cause}: {} requests to a failing detector", server.hits());
        }
        assert!(peak_rss_kb() < PEAK_RSS_LIMIT_KB, "{cause}: peak RSS {} kB", peak_rss_kb());
    }
}
