//! Test support: a real HTTP/1.1 server on 127.0.0.1 that answers from a script, so the
//! model and detector clients are tested against a socket, not a mock.
//!
//! Each connection is one request (`Connection: close`), read whole (headers and a
//! `Content-Length` body), recorded, and answered after an optional delay (on a thread of
//! its own, so a slow answer does not hold up the next). The server
//! thread lives until its script runs out (or, for [`Server::repeating`], until the test
//! process ends); it only ever listens on loopback.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpListener;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// One scripted answer.
#[derive(Debug, Clone)]
pub struct Reply {
    /// HTTP status.
    pub status: u16,
    /// JSON body.
    pub body: String,
    /// Wait before answering (to provoke client timeouts).
    pub delay: Duration,
}

impl Reply {
    /// `200 OK` with `body`, at once.
    pub fn ok(body: impl Into<String>) -> Self {
        Self { status: 200, body: body.into(), delay: Duration::ZERO }
    }

    /// `status` with `body`, at once.
    pub fn status(status: u16, body: impl Into<String>) -> Self {
        Self { status, body: body.into(), delay: Duration::ZERO }
    }

    /// This reply, after `delay`.
    pub fn after(mut self, delay: Duration) -> Self {
        self.delay = delay;
        self
    }

    /// An OpenAI chat-completions reply whose assistant message is `content`.
    pub fn chat(content: &str) -> Self {
        let body = serde_json::json!({ "choices": [{ "message": { "role": "assistant", "content": content } }] });
        Self::ok(body.to_string())
    }
}

/// A running loopback server.
#[derive(Debug, Clone)]
pub struct Server {
    root: String,
    bodies: Arc<Mutex<Vec<String>>>,
    hits: Arc<AtomicUsize>,
}

impl Server {
    /// Answers the first request with `script[0]`, the second with `script[1]`, … and then
    /// stops listening (later connections are refused).
    pub fn scripted(script: Vec<Reply>) -> Self {
        let n = script.len();
        let mut it = script.into_iter();
        Self::start(Some(n), move |_| it.next().unwrap_or_else(|| Reply::status(500, "{}")))
    }

    /// Answers every request with `reply`, for the rest of the test process.
    pub fn repeating(reply: Reply) -> Self {
        Self::start(None, move |_| reply.clone())
    }

    /// Answers every request with what `answer` makes of its body.
    pub fn answering(answer: impl FnMut(&str) -> Reply + Send + 'static) -> Self {
        Self::start(None, answer)
    }

    fn start(limit: Option<usize>, mut answer: impl FnMut(&str) -> Reply + Send + 'static) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind 127.0.0.1");
        let root = format!("http://{}", listener.local_addr().expect("local address"));
        let bodies = Arc::new(Mutex::new(Vec::new()));
        let hits = Arc::new(AtomicUsize::new(0));
        let (rec, count) = (bodies.clone(), hits.clone());
        std::thread::spawn(move || {
            let mut served = 0;
            while limit.is_none_or(|n| served < n) {
                let Ok((mut stream, _)) = listener.accept() else { return };
                served += 1;
                let Ok(read_half) = stream.try_clone() else { continue };
                let mut reader = BufReader::new(read_half);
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
                let body = String::from_utf8_lossy(&buf).into_owned();
                let reply = answer(&body);
                rec.lock().unwrap_or_else(|p| p.into_inner()).push(body);
                count.fetch_add(1, Ordering::SeqCst);
                // A slow answer must not hold up the next connection's.
                std::thread::spawn(move || {
                    std::thread::sleep(reply.delay);
                    let reason = if reply.status == 200 { "OK" } else { "Error" };
                    let _ = write!(
                        stream,
                        "HTTP/1.1 {} {reason}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{}",
                        reply.status,
                        reply.body.len(),
                        reply.body
                    );
                });
            }
        });
        Self { root, bodies, hits }
    }

    /// The server's address followed by `path`, e.g. `url("/v1")`.
    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.root)
    }

    /// The request bodies received so far, in order.
    pub fn bodies(&self) -> Vec<String> {
        self.bodies.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// Requests received so far.
    pub fn hits(&self) -> usize {
        self.hits.load(Ordering::SeqCst)
    }
}
