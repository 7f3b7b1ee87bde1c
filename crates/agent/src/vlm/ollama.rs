//! Ollama's native `/api/chat`: images as plain base64, NDJSON streaming, token counts on
//! the final `done` line (absent when the prompt was cached).

use serde::Serialize;
use serde_json::Value;

use super::stream::{Emit, WireParser};
use super::{ChatOptions, ChatReply, Fault, Message};

/// Image bytes written as base64 straight into the JSON text (no intermediate string: a
/// 1280×720 frame is about a megabyte of base64).
pub(crate) struct B64<'a>(pub &'a [u8]);

impl Serialize for B64<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(&base64::display::Base64Display::new(
            self.0,
            &base64::engine::general_purpose::STANDARD,
        ))
    }
}

#[derive(Serialize)]
struct Msg<'a> {
    role: &'a str,
    content: &'a str,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    images: Vec<B64<'a>>,
}

#[derive(Serialize)]
struct Body<'a> {
    model: &'a str,
    messages: Vec<Msg<'a>>,
    stream: bool,
    #[serde(skip_serializing_if = "Value::is_null")]
    options: Value,
    #[serde(skip_serializing_if = "Option::is_none")]
    keep_alive: Option<&'a str>,
}

/// The request body as JSON bytes.
pub fn body(model: &str, messages: &[Message], o: &ChatOptions) -> Vec<u8> {
    let mut options = serde_json::Map::new();
    if let Some(t) = o.temperature {
        options.insert("temperature".into(), t.into());
    }
    if let Some(n) = o.num_ctx {
        options.insert("num_ctx".into(), n.into());
    }
    if let Some(n) = o.max_tokens {
        options.insert("num_predict".into(), n.into());
    }
    // No options at all when none is set: the server's own sampling, as the reference asks
    // for its subtask lists.
    let options = if options.is_empty() {
        Value::Null
    } else {
        Value::Object(options)
    };
    let b = Body {
        model,
        messages: messages
            .iter()
            .map(|m| Msg {
                role: m.role.as_str(),
                content: &m.text,
                images: m.images.iter().map(|i| B64(&i.data[..])).collect(),
            })
            .collect(),
        stream: true,
        options,
        keep_alive: o.keep_alive.as_deref(),
    };
    serde_json::to_vec(&b).unwrap_or_default()
}

/// Reads NDJSON lines.
#[derive(Debug, Default)]
pub struct Parser {
    reply: ChatReply,
    done: bool,
}

impl WireParser for Parser {
    fn line(&mut self, line: &str, emit: &Emit<'_>) -> Result<bool, Fault> {
        let line = line.trim();
        if line.is_empty() {
            return Ok(false);
        }
        let v: Value = serde_json::from_str(line).map_err(|_| Fault::Garbage(clip(line)))?;
        if let Some(e) = v.get("error") {
            return Err(Fault::MidStream(error_text(e)));
        }
        let msg = &v["message"];
        if let Some(t) = msg["thinking"].as_str().filter(|t| !t.is_empty()) {
            self.reply.reasoning.push_str(t);
            emit.reasoning(t);
        }
        if let Some(t) = msg["content"].as_str().filter(|t| !t.is_empty()) {
            self.reply.content.push_str(t);
            emit.content(t);
        }
        if v["done"].as_bool() == Some(true) {
            self.reply.prompt_tokens = v["prompt_eval_count"].as_u64();
            self.reply.completion_tokens = v["eval_count"].as_u64();
            self.done = true;
            return Ok(true);
        }
        Ok(false)
    }

    fn end(&mut self) -> Result<(), Fault> {
        if self.done {
            Ok(())
        } else {
            Err(Fault::Cut(
                "the stream ended before Ollama's final `done` line".into(),
            ))
        }
    }

    fn reply(&mut self) -> ChatReply {
        std::mem::take(&mut self.reply)
    }
}

/// The message of an `error` field (a string, or an object with `message`).
pub(crate) fn error_text(e: &Value) -> String {
    match e {
        Value::String(s) => s.clone(),
        Value::Object(m) => m
            .get("message")
            .and_then(Value::as_str)
            .map_or_else(|| e.to_string(), str::to_string),
        other => other.to_string(),
    }
}

/// The first 120 characters of a line, for error messages.
pub fn clip(s: &str) -> String {
    clip_to(s, 120)
}

/// The first `n` characters of a text, with `…` when there was more.
pub(crate) fn clip_to(s: &str, n: usize) -> String {
    let mut c: String = s.chars().take(n).collect();
    if c.len() < s.len() {
        c.push('…');
    }
    c
}
