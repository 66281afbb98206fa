//! One tiny question before a run (`[reasoner.openai] preflight`): a 16 × 16 image and a
//! request for `{"ok": true}`, sent with the run's own settings. A server that cannot answer
//! it (no server at the address, a wrong key, an unknown model, a model that takes no
//! images, a setting the model refuses) stops the run before its first episode, with the
//! server's own words and what to change; what the reply says is not judged, only that the
//! server answered as an OpenAI-compatible one.
//!
//! The hints follow what these servers say: vLLM's `{"error": {"message": "The model `m`
//! does not exist.", "code": 404}}`; Ollama's `{"error": "model \"m\" not found, try pulling
//! it first"}`; llama.cpp's HTTP 500 "image input is not supported - hint: if this is
//! unexpected, you may need to provide the mmproj" and 503 "Loading model"; OpenAI's 400
//! `unsupported_parameter` for `max_tokens` and `unsupported_value` for `temperature`.

use super::{refuse_structured, refuses_response_format, reply, request, OpenAiConfig, OpenAiReasoner, Reasoning};
use crate::prompts::AnswerForm;
use serde_json::json;
use topvnav_core::reasoning::reasoner::ReasonerError;
use topvnav_core::RgbImage;

/// A server that did not pass the preflight question.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the model server at {url} did not answer a first test question: {error}{}", hint.as_ref().map(|h| format!("\n  hint: {h}")).unwrap_or_default())]
pub struct PreflightError {
    /// The chat-completions address asked.
    pub url: String,
    /// What went wrong (for HTTP errors, with the server's words).
    pub error: ReasonerError,
    /// What to change, when the failure says.
    pub hint: Option<String>,
}

/// The side of the preflight image, pixels.
pub const PREFLIGHT_IMAGE_SIDE: u32 = 16;

/// The preflight reply's token cap (the run's, if smaller).
pub const PREFLIGHT_TOKENS: u32 = 16;

impl OpenAiReasoner {
    /// Asks the preflight question (see the module doc); a server that refuses the answer
    /// schema is asked again without it, and its questions are asked for free text.
    pub fn preflight(&mut self) -> Result<(), PreflightError> {
        loop {
            let form = self.form();
            match self.preflight_in(form) {
                Err(ReasonerError::Http { status, message })
                    if form == AnswerForm::Structured && refuses_response_format(status, &message) =>
                {
                    refuse_structured(&self.config, &message);
                }
                Err(error) => {
                    let hint = hint(&error, &self.config);
                    return Err(PreflightError { url: self.config.url(), error, hint });
                }
                Ok(()) => return Ok(()),
            }
        }
    }

    fn preflight_in(&mut self, form: AnswerForm) -> Result<(), ReasonerError> {
        let prompt = "This is a connection test. Reply with the JSON object {\"ok\": true}.";
        let png = self.encode_image(&RgbImage::new(PREFLIGHT_IMAGE_SIDE, PREFLIGHT_IMAGE_SIDE));
        let with_image = self.config.reasoning == Reasoning::Image;
        let user = request::user_content(prompt, with_image.then_some(png.as_slice()));
        let schema = (form == AnswerForm::Structured).then(|| {
            let s = json!({"type": "object", "properties": {"ok": {"type": "boolean"}}, "required": ["ok"], "additionalProperties": false});
            ("preflight", s)
        });
        let tokens = self.config.max_tokens.min(PREFLIGHT_TOKENS);
        let body = request::body(&self.config, &self.prompts.system, user, tokens, schema);
        let secret = self.config.api_key.clone();
        let text = self.send(&body).map_err(|e| super::redacted(e, secret.as_deref()))?;
        // Any reply in the chat-completions form passes, cut or empty (a thinking model may
        // spend 16 tokens thinking): the server works.
        match reply::message_of(&text) {
            Ok(_) | Err(ReasonerError::Truncated | ReasonerError::ReasoningOnly) => Ok(()),
            Err(_) if serde_json::from_str::<serde_json::Value>(&text).is_ok_and(|v| v["choices"].is_array()) => Ok(()),
            Err(e) => Err(ReasonerError::Unusable(format!(
                "the reply is not a chat-completions response ({e}); is this an OpenAI-compatible /v1 address?"
            ))),
        }
    }
}

/// What to change after `error` from the server of `config`, when the error says.
pub fn hint(error: &ReasonerError, config: &OpenAiConfig) -> Option<String> {
    let model = config.model_name();
    let key_var = &config.api_key_env;
    let key_set = if config.api_key.is_some() { "it is set" } else { "it is not set" };
    Some(match error {
        ReasonerError::Http { status, message } => {
            let m = message.to_ascii_lowercase();
            match status {
                401 | 403 => format!("the server refused the key: it is read from ${key_var} ({key_set}; reasoner.openai.api_key_env names another variable)"),
                404 if m.contains("model") => format!("the server does not serve a model named {model:?}: GET {}/models lists the names it serves (--model); with Ollama, `ollama pull {model}` first", config.root()),
                404 => format!("nothing answers at {}: the base URL is the API root, usually ending in /v1 (--base-url)", config.url()),
                500..=599 if m.contains("mmproj") => "llama-server was started without the model's vision projector: start it with --mmproj FILE (the mmproj GGUF of the same model)".to_string(),
                503 if m.contains("loading") => "the server is still loading the model; run again when it is ready".to_string(),
                429 => "the server is rate-limiting; lower --jobs, or raise reasoner.openai.retries and max_backoff_s".to_string(),
                _ if m.contains("max_tokens") && m.contains("max_completion_tokens") => "this model takes its token cap as max_completion_tokens: set reasoner.openai.token_limit_field = \"max_completion_tokens\"".to_string(),
                _ if m.contains("temperature") => "this model accepts only its default temperature: set reasoner.openai.temperature = \"default\"".to_string(),
                _ if m.contains("image") || m.contains("multimodal") || m.contains("vision") => format!("{model:?} seems to take no images: serve a vision-language model (e.g. Qwen2.5-VL), or ask about the map in words with --reasoning text"),
                _ if m.contains("context") || m.contains("too long") || m.contains("maximum") && m.contains("token") => "the question does not fit the model's context: serve it with a longer one (vLLM --max-model-len, llama-server -c, Ollama num_ctx) or lower reasoner.openai.max_image_side".to_string(),
                _ => return None,
            }
        }
        ReasonerError::Transport(_) | ReasonerError::Timeout => format!(
            "is the server running at {}? (vLLM: `vllm serve MODEL`; Ollama: `ollama serve`; llama.cpp: `llama-server -m MODEL.gguf --mmproj MMPROJ.gguf`); a first answer can take long while the model loads: raise reasoner.openai.timeout_s",
            config.root()
        ),
        _ => return None,
    })
}
