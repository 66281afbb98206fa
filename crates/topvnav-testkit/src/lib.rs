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

/// How a scripted answer's body is sent.
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// `body` at once, with its length.
    Whole,
    /// These bytes instead of `body` (e.g. invalid UTF-8), at once, with their length.
    Raw(Vec<u8>),
    /// `body` one byte at a time, this long apart (a server that trickles).
    Drip(Duration),
    /// Bytes without end (no length, no close) until the client hangs up or `limit` bytes
    /// are sent: a runaway server, bounded so the test process always ends.
    Endless {
        /// The most bytes sent.
        limit: usize,
    },
}

/// One scripted answer.
#[derive(Debug, Clone)]
pub struct Reply {
    /// HTTP status.
    pub status: u16,
    /// JSON body.
    pub body: String,
    /// Wait before answering (to provoke client timeouts).
    pub delay: Duration,
    /// Extra response headers, e.g. `Retry-After`.
    pub headers: Vec<(String, String)>,
    /// How the body is sent.
    pub mode: Body,
    /// Informational replies (`100 Continue`, `103 Early Hints`) sent before this one, as
    /// servers behind some proxies do unasked.
    pub interim: Vec<u16>,
}

impl Reply {
    /// `200 OK` with `body`, at once.
    pub fn ok(body: impl Into<String>) -> Self {
        Self::status(200, body)
    }

    /// `status` with `body`, at once.
    pub fn status(status: u16, body: impl Into<String>) -> Self {
        Self {
            status,
            body: body.into(),
            delay: Duration::ZERO,
            headers: Vec::new(),
            mode: Body::Whole,
            interim: Vec::new(),
        }
    }

    /// This reply, after `delay`.
    pub fn after(mut self, delay: Duration) -> Self {
        self.delay = delay;
        self
    }

    /// This reply with a header added.
    pub fn header(mut self, name: &str, value: &str) -> Self {
        self.headers.push((name.to_string(), value.to_string()));
        self
    }

    /// This reply, preceded by an informational reply of `status` (1xx).
    pub fn after_interim(mut self, status: u16) -> Self {
        self.interim.push(status);
        self
    }

    /// This reply with its body sent as `mode`.
    pub fn sent(mut self, mode: Body) -> Self {
        self.mode = mode;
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
    most: Arc<AtomicUsize>,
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
        let (pending, most) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
        let (rec, count, open, peak) = (bodies.clone(), hits.clone(), pending.clone(), most.clone());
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
                let now = open.fetch_add(1, Ordering::SeqCst) + 1;
                peak.fetch_max(now, Ordering::SeqCst);
                let open = open.clone();
                std::thread::spawn(move || {
                    std::thread::sleep(reply.delay);
                    let _ = respond(&mut stream, &reply);
                    open.fetch_sub(1, Ordering::SeqCst);
                });
            }
        });
        Self { root, bodies, hits, most }
    }

    /// The most requests that were waiting for their answer at the same time.
    pub fn most_in_flight(&self) -> usize {
        self.most.load(Ordering::SeqCst)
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

/// Writes `reply` on `stream` as its mode says.
fn respond(stream: &mut std::net::TcpStream, reply: &Reply) -> std::io::Result<()> {
    let reason = match reply.status {
        200 => "OK",
        300..=399 => "Redirect",
        _ => "Error",
    };
    for code in &reply.interim {
        let words = if *code == 100 { "Continue" } else { "Early Hints" };
        stream.write_all(format!("HTTP/1.1 {code} {words}\r\n\r\n").as_bytes())?;
        stream.flush()?;
    }
    let mut head =
        format!("HTTP/1.1 {} {reason}\r\nContent-Type: application/json\r\nConnection: close\r\n", reply.status);
    for (k, v) in &reply.headers {
        head.push_str(&format!("{k}: {v}\r\n"));
    }
    let body: &[u8] = match &reply.mode {
        Body::Raw(b) => b,
        _ => reply.body.as_bytes(),
    };
    if !matches!(reply.mode, Body::Endless { .. }) {
        head.push_str(&format!("Content-Length: {}\r\n", body.len()));
    }
    head.push_str("\r\n");
    stream.write_all(head.as_bytes())?;
    match &reply.mode {
        Body::Whole | Body::Raw(_) => stream.write_all(body),
        Body::Drip(gap) => {
            for b in body {
                stream.write_all(std::slice::from_ref(b))?;
                stream.flush()?;
                std::thread::sleep(*gap);
            }
            Ok(())
        }
        Body::Endless { limit } => {
            let chunk = [b'x'; 8192];
            let mut sent = 0;
            while sent < *limit {
                stream.write_all(&chunk)?;
                sent += chunk.len();
            }
            Ok(())
        }
    }
}

/// A hostile model reply of about 2 MB, of one of six kinds (`kind % 6`): a run of `{`, of
/// nested keys, of `(`, of open strings, of prose with stray quotes and braces, and the same
/// answer repeated. The reply parser's tests and its benchmark read the same texts.
pub fn hostile_reply(kind: usize) -> String {
    let n = 2 * 1024 * 1024;
    match kind % 6 {
        0 => "{".repeat(n),
        1 => "{\"a\":".repeat(n / 5),
        2 => "(".repeat(n),
        3 => "{\"x\": \"".repeat(n / 7) + "\"}",
        4 => "say \"hi { ".repeat(n / 10),
        _ => "[1, 2] (3, 4) {\"target\": [21, 22]} ".repeat(n / 36),
    }
}
