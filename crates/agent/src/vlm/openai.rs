//! OpenAI-compatible `/v1/chat/completions` (vLLM, llama.cpp, Ollama `/v1`, hosted APIs):
//! `image_url` data URIs, SSE streaming ending in `data: [DONE]`, usage from
//! `stream_options.include_usage`, reasoning from `reasoning` or `reasoning_content`.

use std::fmt;

use serde::Serialize;
use serde_json::{Value, json};

use super::ollama::{clip, error_text};
use super::stream::{Emit, WireParser};
use super::{ChatOptions, ChatReply, Fault, Message};

/// `data:MIME;base64,…` written straight into the JSON text.
struct DataUri<'a> {
    mime: &'a str,
    data: &'a [u8],
}

impl fmt::Display for DataUri<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let b64 = base64::display::Base64Display::new(
            self.data,
            &base64::engine::general_purpose::STANDARD,
        );
        write!(f, "data:{};base64,{b64}", self.mime)
    }
}

impl Serialize for DataUri<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

#[derive(Serialize)]
struct ImageUrl<'a> {
    url: DataUri<'a>,
}

#[derive(Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum Part<'a> {
    Text { text: &'a str },
    ImageUrl { image_url: ImageUrl<'a> },
}

#[derive(Serialize)]
#[serde(untagged)]
enum Content<'a> {
    Text(&'a str),
    Parts(Vec<Part<'a>>),
}

#[derive(Serialize)]
struct Msg<'a> {
    role: &'a str,
    content: Content<'a>,
}

/// The request body as JSON bytes.
pub fn body(model: &str, messages: &[Message], o: &ChatOptions) -> Vec<u8> {
    let msgs: Vec<Msg<'_>> = messages
        .iter()
        .map(|m| {
            let content = if m.images.is_empty() {
                Content::Text(&m.text)
            } else {
                let mut parts = vec![Part::Text { text: &m.text }];
                parts.extend(m.images.iter().map(|i| Part::ImageUrl {
                    image_url: ImageUrl {
                        url: DataUri {
                            mime: i.mime,
                            data: &i.data[..],
                        },
                    },
                }));
                Content::Parts(parts)
            };
            Msg {
                role: m.role.as_str(),
                content,
            }
        })
        .collect();
    let mut rest = json!({
        "model": model,
        "stream": true,
        "stream_options": {"include_usage": true},
    });
    if let Some(t) = o.temperature {
        rest["temperature"] = t.into();
    }
    if let Some(n) = o.max_tokens {
        rest["max_tokens"] = n.into();
    }
    #[derive(Serialize)]
    struct Body<'a> {
        messages: Vec<Msg<'a>>,
        #[serde(flatten)]
        rest: Value,
    }
    serde_json::to_vec(&Body {
        messages: msgs,
        rest,
    })
    .unwrap_or_default()
}

/// Reads SSE lines.
#[derive(Debug, Default)]
pub struct Parser {
    reply: ChatReply,
    done: bool,
    finished: bool,
}

impl WireParser for Parser {
    fn line(&mut self, line: &str, emit: &Emit<'_>) -> Result<bool, Fault> {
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
                    emit.reasoning(t);
                }
            }
            if let Some(t) = d["content"].as_str().filter(|t| !t.is_empty()) {
                self.reply.content.push_str(t);
                emit.content(t);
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
