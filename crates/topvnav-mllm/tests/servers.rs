//! The model client against stand-ins for the four servers a user brings, on 127.0.0.1:
//! each answers as that server's own source or documentation says it does (named at each
//! stand-in), and every request any of them receives is checked against OpenAI's published
//! chat-completions request schema (`CreateChatCompletionRequest` of the openai-openapi
//! specification, vendored under `tests/fixtures` with its source and license).
//!
//! No real model server was contacted: these are the servers' documented behaviours, not
//! recordings of them.

mod common;

use common::{fixture, query, H};
use serde_json::{json, Value};
use std::sync::{Arc, Mutex};
use topvnav_core::reasoning::reasoner::{Reasoner, ReasonerError};
use topvnav_core::Category;
use topvnav_mllm::openai::preflight::PreflightError;
use topvnav_mllm::openai::structured_refusal;
use topvnav_mllm::{OpenAiConfig, OpenAiReasoner, Prompts, Temperature, TokenLimitField, WithFallback};
use topvnav_testkit::{Reply, Server};

/// OpenAI's request schema, compiled once.
fn request_schema() -> &'static jsonschema::Validator {
    static V: std::sync::OnceLock<jsonschema::Validator> = std::sync::OnceLock::new();
    V.get_or_init(|| {
        let text = include_str!("fixtures/create_chat_completion_request.schema.json");
        let schema: Value = serde_json::from_str(text).expect("the vendored schema is JSON");
        jsonschema::options().with_draft(jsonschema::Draft::Draft202012).build(&schema).expect("the schema compiles")
    })
}

/// Every request `server` received is a valid `CreateChatCompletionRequest`.
fn all_valid(server: &Server) {
    let bodies = server.bodies();
    assert!(!bodies.is_empty(), "no request was received");
    for b in bodies {
        let v: Value = serde_json::from_str(&b).expect("the request is JSON");
        let errors: Vec<String> =
            request_schema().iter_errors(&v).map(|e| format!("{e} at {}", e.instance_path())).collect();
        assert!(errors.is_empty(), "the request breaks OpenAI's schema: {errors:?}");
    }
}

/// A chat completion in the form every server here sends: `id`, `object`, `created`,
/// `model`, one choice with its `message` (extra fields merged in) and `finish_reason`.
fn completion(model: &str, message: Value, finish: &str) -> String {
    let mut m = json!({ "role": "assistant" });
    for (k, v) in message.as_object().cloned().unwrap_or_default() {
        m[k] = v;
    }
    json!({
        "id": "chatcmpl-0", "object": "chat.completion", "created": 0, "model": model,
        "choices": [{ "index": 0, "message": m, "finish_reason": finish }],
        "usage": { "prompt_tokens": 900, "completion_tokens": 100, "total_tokens": 1000 },
    })
    .to_string()
}

/// An answer to the request under its schema, as a model held to it writes one: its
/// `reasoning`, then each point at the middle of its allowed range and each score 0.5.
fn schema_answer(request: &Value, reasoning: &str) -> String {
    let schema = &request["response_format"]["json_schema"]["schema"];
    let mut out = serde_json::Map::new();
    for (key, prop) in schema["properties"].as_object().expect("the schema has properties") {
        let mid = |a: &str| {
            let axis = &prop["properties"][a];
            (axis["minimum"].as_f64().unwrap() + axis["maximum"].as_f64().unwrap()) / 2.0
        };
        let v = match prop["type"].as_str() {
            Some("string") => json!(reasoning),
            Some("boolean") => json!(true),
            _ if prop["properties"].get("x").is_some() => json!({ "x": mid("x"), "y": mid("y") }),
            // Scores: 0.5 for each marker.
            _ => {
                let ids = prop["required"].as_array().cloned().unwrap_or_default();
                Value::Object(ids.iter().map(|id| (id.as_str().unwrap().to_string(), json!(0.5))).collect())
            }
        };
        out.insert(key.clone(), v);
    }
    Value::Object(out).to_string()
}

fn parsed(body: &str) -> Value {
    serde_json::from_str(body).unwrap_or(Value::Null)
}

/// A client of `url` for `model`, with quick retries.
fn client(url: &str, model: &str) -> OpenAiReasoner {
    let mut c = OpenAiConfig::new(url, model);
    c.timeout_s = 2.0;
    c.backoff_s = 0.01;
    c.retries = 1;
    OpenAiReasoner::new(c, Prompts::default())
}

/// vLLM serving `Qwen/Qwen3-VL-8B-Thinking` with `--reasoning-parser qwen3`, as
/// vllm/entrypoints/openai/serving_chat.py answers: an unknown model is a 404
/// `ErrorResponse` (`{"error": {"message", "type", "param", "code"}}`, the code a number),
/// `response_format` is enforced by its structured-output backend, the reasoning comes in
/// `reasoning_content` (renamed `reasoning` in later releases; both are read), and a request
/// over the context length is a 400 `BadRequestError`.
fn vllm() -> Server {
    Server::answering(|body| {
        let r = parsed(body);
        let model = "Qwen/Qwen3-VL-8B-Thinking";
        if r["model"] != model {
            let e = json!({"error": {"message": format!("The model `{}` does not exist.", r["model"].as_str().unwrap_or("")), "type": "NotFoundError", "param": "model", "code": 404}});
            return Reply::status(404, e.to_string());
        }
        if r["max_tokens"].as_u64().unwrap_or(0) > 30_000 {
            let e = json!({"error": {"message": "This model's maximum context length is 32768 tokens. However, you requested 41000 tokens (1000 in the messages, 40000 in the completion). Please reduce the length of the messages or completion.", "type": "BadRequestError", "param": null, "code": 400}});
            return Reply::status(400, e.to_string());
        }
        let thought = "The sink suggests a bathroom to the east; a toilet is usually beside it.";
        let content = match r.get("response_format") {
            Some(_) => schema_answer(&r, "A bathroom lies east."),
            None => "{\"target\": [27.0, 25.5]}".to_string(),
        };
        Reply::ok(completion(
            model,
            json!({"content": content, "reasoning_content": thought, "tool_calls": []}),
            "stop",
        ))
    })
}

#[test]
fn vllm_answers_under_the_schema_its_reasoning_is_kept_and_its_errors_are_its_words() {
    let f = fixture();
    let server = vllm();
    let url = server.url("/v1");
    let mut r = client(&url, "Qwen/Qwen3-VL-8B-Thinking");
    let q = query(&f, Category::Toilet, H);
    let reply = r.predict_target(&q).unwrap();
    // The middle of the schema's range is the middle of the view.
    let want = q.layout.map.from_map_coords({
        let (lo, hi) = q.layout.map_range();
        topvnav_core::WorldPoint::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0)
    });
    assert!(reply.answer.target.distance(want) < 1e-9, "{:?} vs {want:?}", reply.answer.target);
    assert_eq!(
        reply.reasoning.as_deref(),
        Some("The sink suggests a bathroom to the east; a toilet is usually beside it.")
    );
    let (ts, sc) = r.target_and_scores(&q).unwrap();
    assert!(ts.answer.target.distance(want) < 1e-9);
    assert_eq!(sc.answer.scores, vec![(1, 0.5), (2, 0.5)]);
    let sent = parsed(&server.bodies()[1]);
    let schema = &sent["response_format"]["json_schema"];
    assert_eq!(schema["name"], "target_and_scores");
    assert_eq!(schema["schema"]["required"], json!(["reasoning", "target", "scores"]));
    assert!(sent["messages"][1]["content"][0]["text"].as_str().unwrap().contains("\"reasoning\" first"));
    // A model name the server does not serve: its words, counted by status.
    let mut wrong = client(&url, "qwen3-vl");
    let e = wrong.predict_target(&q).unwrap_err();
    assert_eq!(e, ReasonerError::Http { status: 404, message: "The model `qwen3-vl` does not exist. (404)".into() });
    assert!(e.to_string().starts_with("HTTP status 404: The model `qwen3-vl` does not exist."), "{e}");
    let mut fb = WithFallback::new(Box::new(client(&url, "qwen3-vl")));
    let backup = fb.predict_target(&q).unwrap();
    assert!(backup.fallback.as_deref().unwrap().contains("does not exist"), "{:?}", backup.fallback);
    assert_eq!(fb.stats().http_statuses.get("404"), Some(&1));
    all_valid(&server);
}

#[test]
fn a_request_over_the_context_is_a_400_whose_hint_names_the_context() {
    let f = fixture();
    let server = vllm();
    let mut cfg = OpenAiConfig::new(&server.url("/v1"), "Qwen/Qwen3-VL-8B-Thinking");
    cfg.max_tokens = 40_000;
    cfg.retries = 0;
    let mut r = OpenAiReasoner::new(cfg.clone(), Prompts::default());
    let e = r.predict_target(&query(&f, Category::Toilet, H)).unwrap_err();
    assert!(
        matches!(&e, ReasonerError::Http { status: 400, message } if message.contains("maximum context length")),
        "{e}"
    );
    let hint = topvnav_mllm::openai::preflight::hint(&e, &cfg).unwrap();
    assert!(hint.contains("context") && hint.contains("--max-model-len"), "{hint}");
    all_valid(&server);
}

/// Ollama's OpenAI endpoint (`ollama serve`, then `ollama pull qwen2.5vl:7b`), as its
/// openai/openai.go answers: errors as `{"error": {"message", "type", "param": null,
/// "code": null}}` (`not_found_error` for a model not pulled), the token cap read only from
/// `max_tokens` (as `num_predict`), a thinking model's reasoning in `message.reasoning`.
fn ollama(seen_caps: Arc<Mutex<Vec<Option<u64>>>>) -> Server {
    Server::answering(move |body| {
        let r = parsed(body);
        seen_caps.lock().unwrap().push(r["max_tokens"].as_u64());
        if r["model"] != "qwen2.5vl:7b" {
            let e = json!({"error": {"message": format!("model \"{}\" not found, try pulling it first", r["model"].as_str().unwrap_or("")), "type": "not_found_error", "param": null, "code": null}});
            return Reply::status(404, e.to_string());
        }
        let content = if r.get("response_format").is_some() {
            schema_answer(&r, "Beds are in bedrooms.")
        } else {
            "{\"center\": [25, 25]}".into()
        };
        Reply::ok(completion(
            "qwen2.5vl:7b",
            json!({"content": content, "reasoning": "Thinking about bedrooms."}),
            "stop",
        ))
    })
}

#[test]
fn ollama_reads_max_tokens_sends_reasoning_and_a_model_not_pulled_stops_the_preflight() {
    let f = fixture();
    let caps = Arc::new(Mutex::new(Vec::new()));
    let server = ollama(caps.clone());
    let url = server.url("/v1");
    let mut r = client(&url, "qwen2.5vl:7b");
    r.preflight().unwrap();
    let reply = r.select_region(&query(&f, Category::Bed, H)).unwrap();
    assert_eq!(reply.reasoning.as_deref(), Some("Thinking about bedrooms."));
    // The default sends the cap as max_tokens, the only field Ollama reads: 16 for the
    // preflight, the configured 1024 for the question.
    assert_eq!(*caps.lock().unwrap(), vec![Some(16), Some(1024)]);
    let e: PreflightError = client(&url, "qwen2.5vl").preflight().unwrap_err();
    let text = e.to_string();
    assert!(text.contains("HTTP status 404: model \"qwen2.5vl\" not found, try pulling it first"), "{text}");
    assert!(text.contains("hint:") && text.contains("ollama pull qwen2.5vl"), "{text}");
    all_valid(&server);
}

/// llama.cpp's `llama-server`, as tools/server/server.cpp answers: errors as
/// `{"error": {"code", "message", "type"}}`; started without `--mmproj`, a request with an
/// image is a 500 "image input is not supported - hint: if this is unexpected, you may need
/// to provide the mmproj"; while loading, 503 "Loading model"; with `--reasoning-format
/// deepseek` the reasoning in `reasoning_content`; a reply stopped at `max_tokens` has
/// `finish_reason: "length"`.
fn llama_server(mmproj: bool, loading: bool) -> Server {
    Server::answering(move |body| {
        let r = parsed(body);
        if loading {
            return Reply::status(
                503,
                json!({"error": {"code": 503, "message": "Loading model", "type": "unavailable_error"}}).to_string(),
            );
        }
        let has_image =
            r["messages"][1]["content"].as_array().is_some_and(|parts| parts.iter().any(|p| p["type"] == "image_url"));
        if has_image && !mmproj {
            let e = json!({"error": {"code": 500, "message": "image input is not supported - hint: if this is unexpected, you may need to provide the mmproj", "type": "server_error"}});
            return Reply::status(500, e.to_string());
        }
        // A cap this small cuts the reply inside its reasoning.
        if r["max_tokens"].as_u64().unwrap_or(0) == 64 {
            return Reply::ok(completion(
                "gguf",
                json!({"content": "Let me look. The robot is at (25.0, 25.0) and a draft target is (30.0, 30.0"}),
                "length",
            ));
        }
        let content =
            if r.get("response_format").is_some() { schema_answer(&r, "ok") } else { "{\"ok\": true}".into() };
        Reply::ok(completion("gguf", json!({"content": content, "reasoning_content": "short"}), "stop"))
    })
}

#[test]
fn llama_server_without_mmproj_loading_or_cut_short_says_so() {
    let f = fixture();
    let q = query(&f, Category::Toilet, H);
    // No vision projector: the preflight stops with the server's words and the flag to add.
    let server = llama_server(false, false);
    let e = client(&server.url("/v1"), "gguf").preflight().unwrap_err();
    let text = e.to_string();
    assert!(text.contains("HTTP status 500: image input is not supported"), "{text}");
    assert!(text.contains("--mmproj"), "{text}");
    all_valid(&server);
    // Still loading (retried, then given up on).
    let server = llama_server(true, true);
    let e = client(&server.url("/v1"), "gguf").preflight().unwrap_err();
    assert_eq!(server.hits(), 2, "one retry");
    assert!(e.to_string().contains("Loading model") && e.hint.unwrap().contains("still loading"));
    // With the projector it answers; a reply cut at the cap is `truncated`, never read for the
    // last pair of numbers in it (the robot's position, a draft).
    let server = llama_server(true, false);
    let mut c = client(&server.url("/v1"), "gguf");
    c.preflight().unwrap();
    let mut cfg = OpenAiConfig::new(&server.url("/v1"), "gguf");
    cfg.max_tokens = 64;
    let mut cut = WithFallback::new(Box::new(OpenAiReasoner::new(cfg, Prompts::default())));
    let backup = cut.predict_target(&q).unwrap();
    assert!(
        backup.fallback.as_deref().unwrap().starts_with("truncated: the reply was cut at the token limit"),
        "{:?}",
        backup.fallback
    );
    assert_eq!(cut.stats().fallbacks.get("truncated"), Some(&1));
    all_valid(&server);
}

/// OpenAI's API with a reasoning model (`o4-mini`), as its API reference and error
/// responses describe: `max_tokens` is refused with 400 `unsupported_parameter` (it takes
/// `max_completion_tokens`), any temperature but the default with 400 `unsupported_value`,
/// a missing or wrong key with 401 `invalid_api_key`.
fn openai() -> Server {
    Server::answering(|body| {
        let r = parsed(body);
        let bad = |param: &str, code: &str, message: &str| {
            Reply::status(
                400,
                json!({"error": {"message": message, "type": "invalid_request_error", "param": param, "code": code}})
                    .to_string(),
            )
        };
        if r.get("max_tokens").is_some() {
            return bad("max_tokens", "unsupported_parameter", "Unsupported parameter: 'max_tokens' is not supported with this model. Use 'max_completion_tokens' instead.");
        }
        if r.get("temperature").is_some_and(|t| t.as_f64() != Some(1.0)) {
            return bad("temperature", "unsupported_value", "Unsupported value: 'temperature' does not support 0.0 with this model. Only the default (1) value is supported.");
        }
        let content = if r.get("response_format").is_some() {
            schema_answer(&r, "Bathroom east.")
        } else {
            "{\"ok\": true}".into()
        };
        Reply::ok(completion("o4-mini", json!({"content": content, "refusal": null, "annotations": []}), "stop"))
    })
}

#[test]
fn openai_reasoning_models_take_max_completion_tokens_and_their_default_temperature() {
    let f = fixture();
    let server = openai();
    let url = server.url("/v1");
    // The defaults: refused, with the setting that fixes each refusal.
    let e = client(&url, "o4-mini").preflight().unwrap_err();
    assert!(e.to_string().contains("Use 'max_completion_tokens' instead. (unsupported_parameter)"), "{e}");
    assert!(e.hint.as_deref().unwrap().contains("token_limit_field = \"max_completion_tokens\""), "{e}");
    let mut cfg = OpenAiConfig::new(&url, "o4-mini");
    cfg.token_limit_field = TokenLimitField::MaxCompletionTokens;
    let e = OpenAiReasoner::new(cfg.clone(), Prompts::default()).preflight().unwrap_err();
    assert!(e.hint.as_deref().unwrap().contains("temperature = \"default\""), "{e}");
    // Both set: it answers.
    cfg.temperature = Temperature::Default;
    let mut r = OpenAiReasoner::new(cfg, Prompts::default());
    r.preflight().unwrap();
    r.predict_target(&query(&f, Category::Toilet, H)).unwrap();
    let last = parsed(server.bodies().last().unwrap());
    assert_eq!(last["max_completion_tokens"], 1024);
    assert!(last.get("max_tokens").is_none() && last.get("temperature").is_none(), "{last}");
    all_valid(&server);
}

#[test]
fn a_server_that_refuses_response_format_is_asked_for_free_text_from_then_on() {
    let f = fixture();
    // As older vLLM and other servers do for a response_format type they do not know.
    let server = Server::answering(|body| {
        let r = parsed(body);
        if r.get("response_format").is_some() {
            let e = json!({"error": {"message": "1 validation error for ChatCompletionRequest\nresponse_format.type\n  Input should be 'text' or 'json_object'", "type": "BadRequestError", "param": null, "code": 400}});
            return Reply::status(400, e.to_string());
        }
        Reply::ok(completion("m", json!({"content": "{\"target\": [27.0, 25.5]} The sink is east."}), "stop"))
    });
    let url = server.url("/v1");
    let mut r = client(&url, "refuses-schemas");
    let q = query(&f, Category::Toilet, H);
    let got = r.predict_target(&q).unwrap();
    assert!(got.answer.target.distance(topvnav_core::WorldPoint::new(2.0, 0.5)) < 1e-9);
    assert!(got.prompt.unwrap().contains("Begin your answer with JSON"));
    r.predict_target(&q).unwrap();
    let with_format: Vec<bool> = server.bodies().iter().map(|b| parsed(b).get("response_format").is_some()).collect();
    assert_eq!(with_format, vec![true, false, false], "asked once with the schema, then free text");
    let words = structured_refusal(&OpenAiConfig::new(&url, "refuses-schemas")).unwrap();
    assert!(words.contains("response_format.type"), "{words}");
    // Another client of the same server in this process (the next episode) asks free text at once.
    client(&url, "refuses-schemas").predict_target(&q).unwrap();
    assert_eq!(server.hits(), 4);
    all_valid(&server);
}

#[test]
fn think_blocks_inside_the_content_are_reasoning_not_the_answer() {
    let f = fixture();
    // Qwen3 and DeepSeek-R1 served without a reasoning parser: <think> in the content, with
    // a pair of numbers in it that is not the answer.
    let server = Server::repeating(Reply::ok(completion(
        "qwen3",
        json!({"content": "<think>\nMaybe (30.0, 30.0)? No: the sink is east.\n</think>\n\n{\"reasoning\": \"east\", \"target\": {\"x\": 27.0, \"y\": 25.5}}"}),
        "stop",
    )));
    let got = client(&server.url("/v1"), "qwen3").predict_target(&query(&f, Category::Toilet, H)).unwrap();
    assert!(got.answer.target.distance(topvnav_core::WorldPoint::new(2.0, 0.5)) < 1e-9, "{:?}", got.answer.target);
    assert_eq!(got.reasoning.as_deref(), Some("Maybe (30.0, 30.0)? No: the sink is east."));
    assert!(!got.raw.unwrap().contains("<think>"));
    // Reasoning and nothing else: its own cause.
    let server = Server::repeating(Reply::ok(completion(
        "qwen3",
        json!({"content": "", "reasoning": "I keep thinking"}),
        "stop",
    )));
    let e = client(&server.url("/v1"), "qwen3").predict_target(&query(&f, Category::Toilet, H)).unwrap_err();
    assert_eq!(e.cause(), "reasoning_only");
}

#[test]
fn the_first_three_questions_failing_alike_ask_the_run_to_stop_and_a_success_does_not() {
    let f = fixture();
    let q = query(&f, Category::Toilet, H);
    let unauthorised = Server::repeating(Reply::status(401, json!({"error": {"message": "Incorrect API key provided: sk-abc.", "type": "invalid_request_error", "param": null, "code": "invalid_api_key"}}).to_string()));
    let mut fb = WithFallback::new(Box::new(client(&unauthorised.url("/v1"), "gpt-4o")));
    for n in 1..=3 {
        assert!(fb.stats().stop.is_none(), "stopped after {} questions", n - 1);
        fb.predict_target(&q).unwrap();
    }
    let stop = fb.stats().stop.unwrap();
    assert!(stop.contains("first 3 questions") && stop.contains("HTTP 401: Incorrect API key provided"), "{stop}");
    assert_eq!(fb.stats().http_statuses.get("401"), Some(&3));
    // The circuit opened after two (here, or by another episode's failures at the same
    // time): the third question is not asked, and the stop still comes.
    let mut cfg = OpenAiConfig::new(&Server::repeating(Reply::status(403, "{}")).url("/v1"), "m");
    (cfg.breaker_failures, cfg.retries) = (2, 0);
    let mut fb = WithFallback::new(Box::new(OpenAiReasoner::new(cfg, Prompts::default())));
    for _ in 0..3 {
        fb.predict_target(&q).unwrap();
    }
    assert_eq!(fb.stats().fallbacks.get("circuit_open"), Some(&1));
    assert!(fb.stats().stop.is_some_and(|s| s.contains("HTTP 403")));
    // One answer among the first three: no stop, whatever follows.
    let answers = Arc::new(Mutex::new(0));
    let n = answers.clone();
    let flaky = Server::answering(move |_| {
        let mut k = n.lock().unwrap();
        *k += 1;
        if *k == 2 {
            Reply::chat("{\"target\": [25, 25]}")
        } else {
            Reply::status(404, "{\"error\": \"not found\"}")
        }
    });
    let mut fb = WithFallback::new(Box::new(client(&flaky.url("/v1"), "m")));
    for _ in 0..5 {
        fb.predict_target(&q).unwrap();
    }
    assert!(fb.stats().stop.is_none());
    assert_eq!(fb.stats().http_statuses.get("404"), Some(&4));
}

#[test]
fn no_server_at_the_address_stops_the_preflight_with_how_to_start_one() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let url = format!("http://{}/v1", listener.local_addr().unwrap());
    drop(listener);
    let mut c = OpenAiConfig::new(&url, "m");
    c.retries = 0;
    let e = OpenAiReasoner::new(c, Prompts::default()).preflight().unwrap_err();
    assert_eq!(e.error.cause(), "transport", "{e}");
    assert!(e.to_string().contains("is the server running at") && e.to_string().contains("vllm serve"), "{e}");
}

#[test]
fn the_vendored_request_schema_refuses_what_openai_would() {
    let ok = json!({"model": "m", "messages": [{"role": "user", "content": "hi"}], "max_completion_tokens": 5});
    assert!(request_schema().is_valid(&ok));
    for bad in [
        json!({"messages": [{"role": "user", "content": "hi"}]}),
        json!({"model": "m", "messages": [{"role": "user", "content": "hi"}], "max_tokens": "5"}),
        json!({"model": "m", "messages": [{"role": "user", "content": "hi"}], "temperature": 3.0}),
        json!({"model": "m", "messages": [{"role": "user", "content": "hi"}], "response_format": {"type": "json_schema"}}),
        json!({"model": "m", "messages": [{"role": "user", "content": [{"type": "image_url"}]}]}),
    ] {
        assert!(!request_schema().is_valid(&bad), "accepted {bad}");
    }
}

/// A server (or a proxy before it) that sends `100 Continue`, or `103 Early Hints`, before
/// its answer unasked: RFC 9110 §15.2 asks a client to skip such informational replies, so
/// the preflight passes and the question gets its answer.
#[test]
fn informational_replies_before_the_answer_are_skipped() {
    let f = fixture();
    let answer = Reply::chat(r#"{"reasoning": "beds are in bedrooms", "center": {"x": 25.0, "y": 25.0}}"#);
    let server = Server::scripted(vec![
        Reply::chat("ok").after_interim(100),
        answer.clone().after_interim(100).after_interim(103),
    ]);
    let mut c = client(&server.url("/v1"), "m");
    c.preflight().expect("a 100 Continue before the preflight's answer is skipped");
    c.select_region(&query(&f, Category::Bed, H)).expect("1xx replies before the answer are skipped");
    assert_eq!(server.hits(), 2);
}
