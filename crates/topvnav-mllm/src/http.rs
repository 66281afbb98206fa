//! What the model client and the detector client share about talking HTTP: how a client is
//! built (a timeout, and redirects never followed: a server that answers 3xx could send the
//! question, the image and the key anywhere), which addresses are accepted, and how a key
//! is kept out of every text the program stores or prints.

use std::sync::Arc;
use std::time::Duration;

/// A server's reply: its status, headers and body.
pub type Response = ureq::http::Response<ureq::Body>;

/// An HTTP client with `timeout` per request, from the first byte sent to the last read of
/// the body, that follows no redirect (a 3xx is handed back as it came) and hands back
/// every status as a reply (4xx and 5xx too, for their bodies); TLS by rustls on ring.
/// Informational 1xx replies a server sends before its answer are skipped.
pub fn client(timeout: Duration) -> ureq::Agent {
    // ring, as before, rather than aws-lc-rs (a C library built with cmake): rustls marks
    // ring's provider deprecated for its lack of post-quantum key exchange, which the
    // servers this client talks to (a model server, mostly on the same machine) do not need.
    #[allow(deprecated)]
    let tls = ureq::tls::TlsConfig::builder()
        .provider(ureq::tls::TlsProvider::Rustls)
        .unversioned_rustls_crypto_provider(Arc::new(rustls::crypto::ring::default_provider()))
        .build();
    ureq::Agent::config_builder()
        .timeout_global(Some(timeout))
        .max_redirects(0)
        .http_status_as_error(false)
        .tls_config(tls)
        .build()
        .into()
}

/// A header of a reply, as text (None when missing or not text).
pub fn header<'a>(resp: &'a Response, name: &str) -> Option<&'a str> {
    resp.headers().get(name).and_then(|v| v.to_str().ok())
}

/// The body of a reply, read as it comes (bounded by the caller and the client's timeout).
pub fn body(resp: Response) -> impl std::io::Read {
    resp.into_body().into_reader()
}

/// Whether a failure of the client is its timeout.
pub fn timed_out(e: &ureq::Error) -> bool {
    match e {
        ureq::Error::Timeout(_) => true,
        ureq::Error::Io(io) => io_timed_out(io),
        _ => false,
    }
}

/// Whether a failure to read a body is the client's timeout (the body's reader hands the
/// client's own error back inside an I/O error).
pub fn io_timed_out(e: &std::io::Error) -> bool {
    matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock)
        || e.get_ref().and_then(|inner| inner.downcast_ref::<ureq::Error>()).is_some_and(timed_out)
}

/// `url` as it may be printed: whatever stands before an `@` of its authority (a user and
/// password) written `[credentials]`.
pub fn shown_url(url: &str) -> String {
    let Some((scheme, rest)) = url.split_once("://") else { return url.to_string() };
    let end = rest.find(['/', '?', '#']).unwrap_or(rest.len());
    match rest[..end].rfind('@') {
        Some(at) => format!("{scheme}://[credentials]{}", &rest[at..]),
        None => url.to_string(),
    }
}

/// Checks a server address given by a user: `http://` or `https://`, a host, an optional
/// numeric port. The error says what is wrong in words (the caller names the setting), and
/// never shows a password the address holds.
pub fn check_url(url: &str) -> Result<(), String> {
    let shown = shown_url(url);
    let url = shown.as_str();
    let lower = url.to_ascii_lowercase();
    let Some(rest) = lower.strip_prefix("http://").or_else(|| lower.strip_prefix("https://")) else {
        let scheme = url.split_once("://").map_or("none", |(s, _)| s);
        return Err(format!("{url:?} is not an http:// or https:// address (scheme: {scheme})"));
    };
    let authority = rest.split(['/', '?', '#']).next().unwrap_or("");
    if authority.contains('@') {
        return Err(format!("{url:?} holds credentials before the host; give the key through its variable instead"));
    }
    // An IPv6 literal keeps its colons inside brackets.
    let (host, port) = match authority.strip_prefix('[') {
        Some(v6) => match v6.split_once(']') {
            Some((h, after)) => (h, after.strip_prefix(':')),
            None => return Err(format!("{url:?}: an IPv6 host needs its closing ']'")),
        },
        None => match authority.split_once(':') {
            Some((h, p)) => (h, Some(p)),
            None => (authority, None),
        },
    };
    if host.is_empty() {
        return Err(format!("{url:?} has no host"));
    }
    if let Some(p) = port {
        if p.parse::<u16>().map_or(true, |p| p == 0) {
            return Err(format!("{url:?}: the port {p:?} is not a number from 1 to 65535"));
        }
    }
    Ok(())
}

/// Checks an API key read from the environment variable `var`: printable ASCII without
/// spaces, as an HTTP header carries it. The error names the variable, never the value.
pub fn check_api_key(var: &str, key: &str) -> Result<(), String> {
    if let Some((i, c)) = key.char_indices().find(|(_, c)| !c.is_ascii_graphic()) {
        let what = match c {
            '\r' | '\n' => "a line break",
            ' ' | '\t' => "a space or tab",
            c if c.is_control() => "a control character",
            _ => "a character that is not printable ASCII",
        };
        return Err(format!(
            "{var} holds {what} at character {} of {}; an API key goes into an HTTP header as printable ASCII with no spaces (a stray newline from `echo` or a file is the usual cause)",
            i + 1,
            key.chars().count()
        ));
    }
    Ok(())
}

/// Replaces every occurrence of `secret` in `text` (when there is a secret) by `[redacted]`.
pub fn redact(text: &str, secret: Option<&str>) -> String {
    match secret.map(str::trim).filter(|s| !s.is_empty()) {
        Some(s) => text.replace(s, "[redacted]"),
        None => text.to_string(),
    }
}

/// The `Location` a 3xx reply points to, as sent (empty when it sends none).
pub fn location(resp: &Response) -> String {
    header(resp, "Location").unwrap_or("").chars().take(500).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_checked_for_scheme_host_and_port() {
        for ok in ["http://localhost:8000/v1", "https://api.openai.com/v1", "http://[::1]:8001/detect", "HTTP://a"] {
            check_url(ok).unwrap();
        }
        for (bad, says) in [
            ("ftp://127.0.0.1/x", "scheme: ftp"),
            ("localhost:8000", "scheme: none"),
            ("http:///v1", "has no host"),
            ("http://:80/v1", "has no host"),
            ("http://host:80x/v1", "port \"80x\""),
            ("http://host:0/", "port \"0\""),
            ("http://user:pw@host/", "credentials"),
            ("http://admin:hunter2@localhost:8000/v1", "\"http://[credentials]@localhost:8000/v1\" holds credentials"),
            ("http://[::1/", "closing"),
        ] {
            let e = check_url(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
            assert!(!e.contains("hunter2") && !e.contains(":pw@"), "a password leaked: {e}");
        }
    }

    #[test]
    fn a_key_that_cannot_be_a_header_is_named_by_its_variable_never_shown() {
        check_api_key("OPENAI_API_KEY", "sk-abc_DEF.123").unwrap();
        for (key, says) in [
            ("sk-secret-test\r", "a line break at character 15 of 15"),
            ("sk secret", "a space or tab"),
            ("sk-\u{1}", "a control character"),
            ("sk-é", "not printable ASCII"),
        ] {
            let e = check_api_key("OPENAI_API_KEY", key).unwrap_err();
            assert!(e.starts_with("OPENAI_API_KEY holds ") && e.contains(says), "{e}");
            assert!(!e.contains("secret") && !e.contains("sk-"), "the value leaked: {e}");
        }
        assert_eq!(redact("Bearer sk-1 and sk-1", Some("sk-1")), "Bearer [redacted] and [redacted]");
        assert_eq!(redact("Bearer sk-1\r", Some("sk-1\r")), "Bearer [redacted]\r");
        assert_eq!(redact("nothing", None), "nothing");
    }
}
