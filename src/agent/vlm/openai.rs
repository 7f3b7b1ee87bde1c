//! OpenAI-compatible `/v1/chat/completions` (vLLM, llama.cpp, Ollama `/v1`, hosted APIs):
//! `image_url` data URIs, SSE streaming ending in `data: [DONE]`, usage from
//! `stream_options.include_usage`, reasoning from `reasoning` or `reasoning_content`.

use base64::Engine;
use serde_json::{Value, json};

use super::ollama::{clip, error_text};
use super::stream::{Token, TokenSink, WireParser};
use super::{ChatOptions, ChatReply, Fault, Message};

/// The request body.
pub fn body(model: &str, messages: &[Message], o: &ChatOptions) -> Value {
    let b64 = base64::engine::general_purpose::STANDARD;
    let msgs: Vec<Value> = messages
        .iter()
        .map(|m| {
            if m.images.is_empty() {
                return json!({"role": m.role.as_str(), "content": m.text});
            }
            let mut parts = vec![json!({"type": "text", "text": m.text})];
            for i in &m.images {
                let url = format!("data:{};base64,{}", i.mime, b64.encode(&i.data[..]));
                parts.push(json!({"type": "image_url", "image_url": {"url": url}}));
            }
            json!({"role": m.role.as_str(), "content": parts})
        })
        .collect();
    let mut b = json!({
        "model": model,
        "messages": msgs,
        "stream": true,
        "stream_options": {"include_usage": true},
        "temperature": o.temperature,
    });
    if let Some(n) = o.max_tokens {
        b["max_tokens"] = n.into();
    }
    b
}

/// Reads SSE lines.
#[derive(Debug, Default)]
pub struct Parser {
    reply: ChatReply,
    done: bool,
    finished: bool,
}

impl WireParser for Parser {
    fn line(&mut self, line: &str, sink: Option<&TokenSink>) -> Result<bool, Fault> {
        // Comments (`:`), `event:`/`id:` fields and blank separators carry nothing we need.
        let Some(data) = line.strip_prefix("data:") else {
            return Ok(false);
        };
        let data = data.trim();
        if data == "[DONE]" {
            self.done = true;
            return Ok(true);
        }
        if data.is_empty() {
            return Ok(false);
        }
        let v: Value = serde_json::from_str(data).map_err(|_| Fault::Garbage(clip(data)))?;
        if let Some(e) = v.get("error") {
            return Err(Fault::MidStream(error_text(e)));
        }
        if let Some(u) = v.get("usage").filter(|u| u.is_object()) {
            self.reply.prompt_tokens = u["prompt_tokens"].as_u64().or(self.reply.prompt_tokens);
            self.reply.completion_tokens = u["completion_tokens"]
                .as_u64()
                .or(self.reply.completion_tokens);
        }
        if let Some(c) = v["choices"].get(0) {
            let d = &c["delta"];
            for key in ["reasoning_content", "reasoning"] {
                if let Some(t) = d[key].as_str().filter(|t| !t.is_empty()) {
                    self.reply.reasoning.push_str(t);
                    if let Some(s) = sink {
                        let _ = s.send(Token::Reasoning(t.to_string()));
                    }
                }
            }
            if let Some(t) = d["content"].as_str().filter(|t| !t.is_empty()) {
                self.reply.content.push_str(t);
                if let Some(s) = sink {
                    let _ = s.send(Token::Content(t.to_string()));
                }
            }
            if !c["finish_reason"].is_null() {
                self.finished = true;
            }
        }
        Ok(false)
    }

    fn end(&mut self) -> Result<(), Fault> {
        // Some servers close after the finish_reason without `[DONE]`; that reply is whole.
        if self.done || self.finished {
            Ok(())
        } else {
            Err(Fault::Cut(
                "the stream ended before `data: [DONE]` or a finish_reason".into(),
            ))
        }
    }

    fn reply(&mut self) -> ChatReply {
        std::mem::take(&mut self.reply)
    }
}
