//! What the model client and the detector client share about talking HTTP: how a client is
//! built (a timeout, and redirects never followed: a server that answers 3xx could send the
//! question, the image and the key anywhere), which addresses are accepted, and how a key
//! is kept out of every text the program stores or prints.

use std::time::Duration;

/// An HTTP client with `timeout` per request that follows no redirect.
pub fn client(timeout: Duration) -> ureq::Agent {
    ureq::AgentBuilder::new().timeout(timeout).redirects(0).build()
}

/// Checks a server address given by a user: `http://` or `https://`, a host, an optional
/// numeric port. The error says what is wrong in words (the caller names the setting).
pub fn check_url(url: &str) -> Result<(), String> {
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
pub fn location(resp: &ureq::Response) -> String {
    resp.header("Location").unwrap_or("").chars().take(500).collect()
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
            ("http://[::1/", "closing"),
        ] {
            let e = check_url(bad).unwrap_err();
            assert!(e.contains(says), "{bad}: {e}");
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
