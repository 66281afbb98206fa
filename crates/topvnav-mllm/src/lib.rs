//! TopV-Nav's reasoners: every answerer of the questions the agent asks about its map
//! image, behind `topvnav_core::reasoning::reasoner::Reasoner`.
//!
//! * [`openai::OpenAiReasoner`]: a real OpenAI-compatible MLLM client (vLLM, Ollama,
//!   llama.cpp, OpenAI) with the paper's prompts, retries, an image cap and a reply cache;
//!   in text mode, the paper's text-only LLM baseline.
//! * [`prior::PriorReasoner`]: the built-in commonsense reasoner, offline and deterministic.
//! * [`reader::ReaderReasoner`]: a built-in reasoner that reads the picture and the prompt
//!   only, the way a model must (a stand-in for a model's reading, not a model).
//! * [`fallback::WithFallback`]: any reasoner backed by the prior one, failures counted.
//! * [`detector::HttpDetector`]: the client of the HTTP detector protocol, for real images.

pub mod breaker;
pub mod cache;
pub mod detector;
pub mod fallback;
pub mod gate;
pub mod http;
pub mod openai;
pub mod parse;
pub mod prior;
pub mod prompts;
pub mod reader;

pub use cache::{CacheMode, ReplyCache};
pub use detector::{HttpDetector, HttpDetectorConfig};
pub use fallback::WithFallback;
pub use openai::{OpenAiConfig, OpenAiReasoner, Reasoning, Structured, Temperature, TokenLimitField};
pub use prior::PriorReasoner;
pub use prompts::{AnswerForm, Prompts};
pub use reader::ReaderReasoner;
