//! `topvnav eval --reasoner openai` end to end against a model server started on 127.0.0.1:
//! the whole TopV-Nav pipeline asks it, and a broken model is survived and counted.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// A server answering every chat-completions request with `content`; counts requests.
fn serve(content: &'static str) -> (String, Arc<AtomicUsize>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", listener.local_addr().unwrap());
    let hits = Arc::new(AtomicUsize::new(0));
    let h = hits.clone();
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { return };
            let mut reader = BufReader::new(stream.try_clone().unwrap());
            let mut len = 0usize;
            loop {
                let mut line = String::new();
                if reader.read_line(&mut line).unwrap_or(0) == 0 || line == "\r\n" {
                    break;
                }
                if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
                    len = v.trim().parse().unwrap_or(0);
                }
            }
            let mut buf = vec![0u8; len];
            let _ = reader.read_exact(&mut buf);
            h.fetch_add(1, Ordering::SeqCst);
            let body = serde_json::json!({ "choices": [{ "message": { "content": content } }] }).to_string();
            let _ = write!(stream, "HTTP/1.1 200 OK\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}", body.len());
        }
    });
    (url, hits)
}

fn eval(url: &str, out: &std::path::Path, extra: &[&str]) -> serde_json::Value {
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
    let o = Command::new(env!("CARGO_BIN_EXE_topvnav")).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    let recs: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    recs.into_iter().find(|r| r["episode_id"] == "val-mini/000-2").unwrap()
}

#[test]
fn a_model_server_answers_the_pipeline_and_a_broken_one_is_counted() {
    let dir = std::env::temp_dir().join(format!("topvnav-openai-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    // A model that always points at the map's middle and likes marker 1.
    let (url, hits) = serve(
        "The layout suggests a bedroom. {\"center\": [25.0, 25.0], \"target\": [25.5, 25.5], \"scores\": {\"1\": 0.9}}",
    );
    let r = eval(&url, &dir.join("good"), &["--cache", "off"]);
    let calls = r["reasoner_calls"].as_u64().unwrap();
    assert!(calls >= 2, "{r}");
    assert!(hits.load(Ordering::SeqCst) as u64 >= calls);
    assert!(r["fallbacks"].as_object().unwrap().is_empty(), "{r}");
    // A model that answers nonsense: every question falls back to the prior, counted.
    let (url, _) = serve("I cannot help with that.");
    let r = eval(&url, &dir.join("bad"), &["--cache", "off"]);
    let unusable = r["fallbacks"]["unusable_reply"].as_u64().unwrap();
    assert_eq!(unusable, r["reasoner_calls"].as_u64().unwrap(), "{r}");
    // The cache makes a rerun free: the second run sends nothing.
    let (url, hits) =
        serve("{\"center\": [25.0, 25.0], \"target\": [24.5, 25.5], \"scores\": {\"1\": 0.4, \"2\": 0.6}}");
    eval(&url, &dir.join("cached"), &[]);
    let first = hits.load(Ordering::SeqCst);
    assert!(first > 0);
    let cache_dir = dir.join("cached").join("cache");
    eval(&url, &dir.join("cached2"), &["--cache", "read"]);
    // The second run has its own OUT (no cache there): point it at the first run's cache.
    let cfg = dir.join("cfg.toml");
    std::fs::write(&cfg, format!("[reasoner]\ncache = \"read\"\ncache_dir = \"{}\"\n", cache_dir.display())).unwrap();
    let before = hits.load(Ordering::SeqCst);
    eval(&url, &dir.join("cached3"), &["--config", cfg.to_str().unwrap()]);
    assert_eq!(hits.load(Ordering::SeqCst), before, "a cached rerun sent requests");
    std::fs::remove_dir_all(&dir).ok();
}
