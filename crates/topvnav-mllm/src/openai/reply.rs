//! Reading what an OpenAI-compatible server sends back: the answer and a thinking model's
//! reasoning out of a chat-completions response, and the server's own words out of an
//! error body.
//!
//! * **The answer** is `choices[0].message.content` (a string, or a list of text parts) with
//!   every `<think>…</think>` block taken out: Qwen3- and DeepSeek-R1-style models write
//!   their reasoning there, and a chat template that opens the block in the prompt leaves
//!   only its closing tag in the reply, so everything before a lone `</think>` is reasoning.
//! * **The reasoning** is `message.reasoning_content` (vLLM before 0.10, llama.cpp's
//!   server, DeepSeek's API) or `message.reasoning` (vLLM since, Ollama), and the think
//!   blocks; it is kept for the decision log (at most [`MAX_REASONING_BYTES`]) and never
//!   parsed.
//! * **A cut reply** (`finish_reason: "length"`) is never read: what it holds may be a draft.
//! * **An error body** is JSON `{"error": {"message": …}}` (OpenAI, vLLM, llama.cpp),
//!   `{"error": "…"}` (Ollama) or `{"detail": …}` (FastAPI servers), or anything else; its
//!   message, or its first 500 bytes, is what the user is shown.

use topvnav_core::reasoning::reasoner::ReasonerError;

/// The most of a thinking model's reasoning kept in a decision's log, bytes.
pub const MAX_REASONING_BYTES: usize = 16 * 1024;

/// The most of an error body kept and shown, bytes.
pub const MAX_ERROR_BYTES: usize = 500;

/// The assistant's message of a response.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Message {
    /// The answer: the content without think blocks, trimmed.
    pub content: String,
    /// The reasoning sent beside it or inside think blocks, if any.
    pub reasoning: Option<String>,
}

/// The message of a chat-completions response body: an error when it is not one, when it
/// was cut at the token limit, or when it holds reasoning but no answer.
pub fn message_of(body: &str) -> Result<Message, ReasonerError> {
    let v: serde_json::Value =
        serde_json::from_str(body).map_err(|e| ReasonerError::Unusable(format!("response is not JSON: {e}")))?;
    let choice = v.pointer("/choices/0").ok_or_else(|| ReasonerError::Unusable("response has no choices[0]".into()))?;
    if choice.get("finish_reason").and_then(|f| f.as_str()) == Some("length") {
        return Err(ReasonerError::Truncated);
    }
    let message =
        choice.get("message").ok_or_else(|| ReasonerError::Unusable("response has no choices[0].message".into()))?;
    let raw = match message.get("content") {
        Some(serde_json::Value::String(s)) => s.clone(),
        // A list of parts: their text, in order.
        Some(serde_json::Value::Array(parts)) => {
            parts.iter().filter_map(|p| p.get("text").and_then(|t| t.as_str())).collect::<Vec<_>>().join("")
        }
        Some(serde_json::Value::Null) | None => String::new(),
        Some(_) => return Err(ReasonerError::Unusable("choices[0].message.content is not text".into())),
    };
    let (content, thought) = without_think(&raw);
    let separate = ["reasoning_content", "reasoning"]
        .iter()
        .find_map(|k| message.get(*k).and_then(|r| r.as_str()))
        .map(str::trim)
        .filter(|r| !r.is_empty());
    let reasoning: Vec<&str> = separate.into_iter().chain(thought.iter().map(String::as_str)).collect();
    let reasoning = (!reasoning.is_empty()).then(|| capped(&reasoning.join("\n\n"), MAX_REASONING_BYTES));
    if content.is_empty() {
        return Err(match reasoning {
            Some(_) => ReasonerError::ReasoningOnly,
            None => ReasonerError::Unusable("choices[0].message.content is empty".into()),
        });
    }
    Ok(Message { content, reasoning })
}

/// `text` without its think blocks (trimmed), and what they held (`None` when there were
/// none). An unclosed `<think>` runs to the end; text before a lone `</think>` is reasoning.
pub fn without_think(text: &str) -> (String, Option<String>) {
    const OPEN: &str = "<think>";
    const CLOSE: &str = "</think>";
    let (mut answer, mut thought) = (String::new(), Vec::<&str>::new());
    let mut rest = text;
    // A template that opened the block in the prompt: the reply starts inside it.
    if let Some(end) = rest.find(CLOSE) {
        if !rest[..end].contains(OPEN) {
            thought.push(&rest[..end]);
            rest = &rest[end + CLOSE.len()..];
        }
    }
    while let Some(start) = rest.find(OPEN) {
        answer.push_str(&rest[..start]);
        let inner = &rest[start + OPEN.len()..];
        match inner.find(CLOSE) {
            Some(end) => {
                thought.push(&inner[..end]);
                rest = &inner[end + CLOSE.len()..];
            }
            None => {
                thought.push(inner);
                rest = "";
            }
        }
    }
    answer.push_str(rest);
    let thought: Vec<&str> = thought.into_iter().map(str::trim).filter(|t| !t.is_empty()).collect();
    (answer.trim().to_string(), (!thought.is_empty()).then(|| thought.join("\n\n")))
}

/// The server's words in an error body: its `error.message`, `error` or `detail` (with the
/// error's `type` or `code` when it has them), or the body itself; at most
/// [`MAX_ERROR_BYTES`], on one line.
pub fn server_words(body: &str) -> String {
    let words = serde_json::from_str::<serde_json::Value>(body).ok().and_then(|v| {
        let e = v.get("error").or_else(|| v.get("detail"))?;
        Some(match e {
            serde_json::Value::String(s) => s.clone(),
            serde_json::Value::Object(o) => {
                let message = o.get("message").and_then(|m| m.as_str()).map(str::to_string)?;
                let kind = ["code", "type"].iter().find_map(|k| match o.get(*k)? {
                    serde_json::Value::String(s) if !s.is_empty() => Some(s.clone()),
                    serde_json::Value::Number(n) => Some(n.to_string()),
                    _ => None,
                });
                match kind {
                    Some(k) if !message.contains(&k) => format!("{message} ({k})"),
                    _ => message,
                }
            }
            other => other.to_string(),
        })
    });
    let words = words.unwrap_or_else(|| body.to_string());
    capped(&words.split_whitespace().collect::<Vec<_>>().join(" "), MAX_ERROR_BYTES)
}

/// `text` cut to at most `max` bytes at a character boundary, with `…` when cut.
pub fn capped(text: &str, max: usize) -> String {
    if text.len() <= max {
        return text.to_string();
    }
    let mut cut = max.saturating_sub('…'.len_utf8());
    while !text.is_char_boundary(cut) {
        cut -= 1;
    }
    format!("{}…", &text[..cut])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn response(message: serde_json::Value, finish: &str) -> String {
        serde_json::json!({ "choices": [{ "index": 0, "message": message, "finish_reason": finish }] }).to_string()
    }

    #[test]
    fn think_blocks_are_taken_out_of_the_answer_and_kept_as_reasoning() {
        let (a, t) = without_think("<think>\nThe sink suggests a bathroom.\n</think>\n\n{\"target\": [1, 2]}");
        assert_eq!(a, "{\"target\": [1, 2]}");
        assert_eq!(t.as_deref(), Some("The sink suggests a bathroom."));
        // The template opened the block: only its end is in the reply.
        let (a, t) = without_think("draft (3, 4)</think>{\"target\": [1, 2]}");
        assert_eq!((a.as_str(), t.as_deref()), ("{\"target\": [1, 2]}", Some("draft (3, 4)")));
        // Unclosed: all of it is reasoning.
        assert_eq!(without_think("ok <think> (5, 6) and on"), ("ok".to_string(), Some("(5, 6) and on".to_string())));
        assert_eq!(without_think("  plain  "), ("plain".to_string(), None));
    }

    #[test]
    fn a_reply_is_its_content_its_reasoning_or_a_named_failure() {
        let m = message_of(&response(
            serde_json::json!({"role": "assistant", "content": "{\"center\": [1, 1]}", "reasoning_content": " r "}),
            "stop",
        ))
        .unwrap();
        assert_eq!(m, Message { content: "{\"center\": [1, 1]}".into(), reasoning: Some("r".into()) });
        let m = message_of(&response(serde_json::json!({"content": "<think>a</think>x", "reasoning": "b"}), "stop"))
            .unwrap();
        assert_eq!(m.reasoning.as_deref(), Some("b\n\na"));
        let parts =
            serde_json::json!({"content": [{"type": "text", "text": "{\"t\""}, {"type": "text", "text": ": 1}"}]});
        assert_eq!(message_of(&response(parts, "stop")).unwrap().content, "{\"t\": 1}");
        for (msg, finish, cause) in [
            (serde_json::json!({"content": "Let me think. The robot is at (3.0, 4.0)"}), "length", "truncated"),
            (serde_json::json!({"content": null, "reasoning_content": "thinking..."}), "stop", "reasoning_only"),
            (serde_json::json!({"content": "<think>only this</think>\n"}), "stop", "reasoning_only"),
            (serde_json::json!({"content": ""}), "stop", "unusable_reply"),
            (serde_json::json!({"content": 5}), "stop", "unusable_reply"),
        ] {
            assert_eq!(message_of(&response(msg.clone(), finish)).unwrap_err().cause(), cause, "{msg}");
        }
        assert_eq!(message_of("{\"choices\": []}").unwrap_err().cause(), "unusable_reply");
        let long = "x".repeat(100_000);
        let m = message_of(&response(serde_json::json!({"content": "a", "reasoning": long}), "stop")).unwrap();
        assert!(m.reasoning.unwrap().len() <= MAX_REASONING_BYTES);
    }

    #[test]
    fn an_error_body_gives_the_servers_words() {
        // vLLM (vllm/entrypoints/openai/protocol.py ErrorResponse).
        let vllm = r#"{"error":{"message":"The model `qwen` does not exist.","type":"NotFoundError","param":"model","code":404}}"#;
        assert_eq!(server_words(vllm), "The model `qwen` does not exist. (404)");
        // OpenAI.
        let openai = r#"{"error":{"message":"Unsupported parameter: 'max_tokens' is not supported with this model. Use 'max_completion_tokens' instead.","type":"invalid_request_error","param":"max_tokens","code":"unsupported_parameter"}}"#;
        assert!(server_words(openai).ends_with("instead. (unsupported_parameter)"));
        // Ollama.
        assert_eq!(
            server_words(r#"{"error":"model \"qwen2.5vl\" not found, try pulling it first"}"#),
            "model \"qwen2.5vl\" not found, try pulling it first"
        );
        assert_eq!(server_words("<html>\n<b>Bad   Gateway</b></html>"), "<html> <b>Bad Gateway</b></html>");
        let long = server_words(&"é".repeat(1000));
        assert!(long.len() <= MAX_ERROR_BYTES && long.ends_with('…'), "{}", long.len());
    }
}
