//! What the client sends: a chat-completions request (OpenAI's `CreateChatCompletionRequest`:
//! `model`, `messages`, the token limit under the field the server takes, `temperature`
//! unless the model's own is asked for, and `response_format`), and the JSON schema of each
//! question's answer.
//!
//! A schema puts `reasoning` first, so that a model that writes the object in order reasons
//! before it answers, then the point (an object `{x, y}` with the view's range) or the
//! scores (one entry per marker shown, each from 0 to 1). No `strict` flag: OpenAI's strict
//! mode refuses `minimum`/`maximum`, and the parser checks ranges anyway.

use super::{OpenAiConfig, Temperature, TokenLimitField};
use crate::parse::Bounds;
use crate::prompts::Question;
use serde_json::{json, Value};

/// The longest reasoning a schema allows, characters.
pub const REASONING_MAX_CHARS: u32 = 1200;

/// The user message: the prompt, with the image as a PNG data URI when there is one.
pub fn user_content(prompt: &str, png: Option<&[u8]>) -> Value {
    use base64::Engine;
    match png {
        None => json!(prompt),
        Some(png) => {
            let uri = format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(png));
            json!([{ "type": "text", "text": prompt }, { "type": "image_url", "image_url": { "url": uri } }])
        }
    }
}

/// A request body: `system` and `user` messages, the sampling settings of `config`, and,
/// when given, `schema` as the `response_format` (named `name`).
pub fn body(
    config: &OpenAiConfig,
    system: &str,
    user: Value,
    max_tokens: u32,
    schema: Option<(&str, Value)>,
) -> String {
    let mut body = json!({
        "model": config.model_name(),
        "messages": [
            { "role": "system", "content": system.trim() },
            { "role": "user", "content": user },
        ],
    });
    body[config.token_limit_field.key()] = json!(max_tokens);
    if let Temperature::Value(t) = config.temperature {
        body["temperature"] = json!(t);
    }
    if let Some((name, schema)) = schema {
        body["response_format"] = response_format(name, schema);
    }
    body.to_string()
}

/// `response_format` asking for JSON under `schema`.
pub fn response_format(name: &str, schema: Value) -> Value {
    json!({ "type": "json_schema", "json_schema": { "name": name, "schema": schema } })
}

impl TokenLimitField {
    /// The request's key.
    pub fn key(self) -> &'static str {
        match self {
            TokenLimitField::MaxTokens => "max_tokens",
            TokenLimitField::MaxCompletionTokens => "max_completion_tokens",
        }
    }
}

/// The name a question's schema is sent under.
pub fn schema_name(question: Question) -> &'static str {
    match question {
        Question::SelectRegion => "select_region",
        Question::PredictTarget => "predict_target",
        Question::ScoreMarkers => "score_markers",
        Question::TargetAndScores => "target_and_scores",
    }
}

/// The JSON schema of the answer to `question`: `reasoning`, then the point within `bounds`
/// (map metres or image pixels, as the prompt asks) and/or a score for each of `markers`.
pub fn answer_schema(question: Question, bounds: &Bounds, markers: &[u32]) -> Value {
    let point = || {
        let axis = |lo: f64, hi: f64| json!({ "type": "number", "minimum": lo, "maximum": hi });
        json!({
            "type": "object",
            "properties": { "x": axis(bounds.min.x, bounds.max.x), "y": axis(bounds.min.y, bounds.max.y) },
            "required": ["x", "y"],
            "additionalProperties": false,
        })
    };
    let scores = || {
        let ids: Vec<String> = markers.iter().map(u32::to_string).collect();
        let props: serde_json::Map<String, Value> =
            ids.iter().map(|id| (id.clone(), json!({ "type": "number", "minimum": 0.0, "maximum": 1.0 }))).collect();
        json!({ "type": "object", "properties": props, "required": ids, "additionalProperties": false })
    };
    let mut properties = serde_json::Map::new();
    properties.insert("reasoning".into(), json!({ "type": "string", "maxLength": REASONING_MAX_CHARS }));
    match question {
        Question::SelectRegion => {
            properties.insert("center".into(), point());
        }
        Question::PredictTarget => {
            properties.insert("target".into(), point());
        }
        Question::ScoreMarkers => {
            properties.insert("scores".into(), scores());
        }
        Question::TargetAndScores => {
            properties.insert("target".into(), point());
            if !markers.is_empty() {
                properties.insert("scores".into(), scores());
            }
        }
    }
    let required: Vec<&String> = properties.keys().collect();
    let required = json!(required);
    json!({ "type": "object", "properties": properties, "required": required, "additionalProperties": false })
}

#[cfg(test)]
mod tests {
    use super::*;
    use topvnav_core::WorldPoint;

    #[test]
    fn a_schema_asks_for_reasoning_first_then_the_answer_in_range() {
        let b = Bounds { min: WorldPoint::new(1.0, 2.0), max: WorldPoint::new(11.0, 12.0) };
        let s = answer_schema(Question::TargetAndScores, &b, &[3, 7]);
        let keys: Vec<&String> = s["properties"].as_object().unwrap().keys().collect();
        assert_eq!(keys, ["reasoning", "target", "scores"], "reasoning comes first");
        assert_eq!(s["required"], json!(["reasoning", "target", "scores"]));
        assert_eq!(
            s["properties"]["target"]["properties"]["x"],
            json!({"type": "number", "minimum": 1.0, "maximum": 11.0})
        );
        assert_eq!(s["properties"]["target"]["properties"]["y"]["maximum"], json!(12.0));
        assert_eq!(s["properties"]["scores"]["required"], json!(["3", "7"]));
        assert_eq!(s["properties"]["scores"]["properties"]["7"]["maximum"], json!(1.0));
        // No markers shown: the fused question asks for the target only.
        let s = answer_schema(Question::TargetAndScores, &b, &[]);
        assert_eq!(s["required"], json!(["reasoning", "target"]));
        assert_eq!(
            answer_schema(Question::SelectRegion, &b, &[]).get("required"),
            Some(&json!(["reasoning", "center"]))
        );
    }

    #[test]
    fn the_body_carries_the_token_limit_under_its_field_and_omits_a_default_temperature() {
        let mut c = OpenAiConfig::new("http://h/v1", "m");
        let v: Value = serde_json::from_str(&body(&c, " sys ", json!("hi"), 77, None)).unwrap();
        assert_eq!((v["max_tokens"].as_u64(), v["temperature"].as_f64()), (Some(77), Some(0.0)));
        assert_eq!(v["messages"][0]["content"], "sys");
        assert!(v.get("response_format").is_none() && v.get("max_completion_tokens").is_none());
        c.token_limit_field = TokenLimitField::MaxCompletionTokens;
        c.temperature = Temperature::Default;
        let v: Value = serde_json::from_str(&body(&c, "s", json!("hi"), 5, Some(("q", json!({}))))).unwrap();
        assert_eq!(v["max_completion_tokens"].as_u64(), Some(5));
        assert!(v.get("max_tokens").is_none() && v.get("temperature").is_none(), "{v}");
        assert_eq!(v["response_format"]["json_schema"]["name"], "q");
    }
}
