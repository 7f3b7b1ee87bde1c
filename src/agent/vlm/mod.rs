//! Chat clients for vision-language and language models: Ollama native and
//! OpenAI-compatible, both streaming, with timeouts and retries before the first byte.

pub mod endpoint;
pub mod ollama;
pub mod openai;
pub mod retry;
pub mod stream;

use std::sync::Arc;
use std::time::{Duration, Instant};

use futures_util::StreamExt;
use tokio::time::timeout_at;

pub use endpoint::{Api, Endpoint};
pub use retry::RetryPolicy;
pub use stream::{Token, TokenSink};

use stream::{Lines, WireParser};

/// Who speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The system prompt.
    System,
    /// The user turn (prompt and images).
    User,
}

impl Role {
    /// The wire spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::System => "system",
            Role::User => "user",
        }
    }
}

/// An image to send, encoded once (JPEG frame, PNG depth map).
#[derive(Debug, Clone)]
pub struct Image {
    /// `image/jpeg` or `image/png`.
    pub mime: &'static str,
    /// The encoded file.
    pub data: Arc<Vec<u8>>,
}

/// One chat message.
#[derive(Debug, Clone)]
pub struct Message {
    /// System or user.
    pub role: Role,
    /// The text.
    pub text: String,
    /// Images (user messages only).
    pub images: Vec<Image>,
}

/// Sampling and server options.
#[derive(Debug, Clone)]
pub struct ChatOptions {
    /// Sampling temperature (the paper: effectively greedy, 1e-4).
    pub temperature: f64,
    /// Ollama context length (`options.num_ctx`).
    pub num_ctx: Option<u32>,
    /// Ollama `keep_alive`, e.g. `30m`.
    pub keep_alive: Option<String>,
    /// Completion length limit.
    pub max_tokens: Option<u32>,
}

impl Default for ChatOptions {
    fn default() -> Self {
        ChatOptions {
            temperature: 1e-4,
            num_ctx: None,
            keep_alive: None,
            max_tokens: None,
        }
    }
}

/// Time limits for one call.
#[derive(Debug, Clone, Copy)]
pub struct Timeouts {
    /// TCP/TLS connect.
    pub connect: Duration,
    /// From sending the request to the first byte of the reply body (per try).
    pub first_token: Duration,
    /// The whole call, retries included.
    pub reply: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Timeouts {
            connect: Duration::from_secs(10),
            first_token: Duration::from_secs(300),
            reply: Duration::from_secs(900),
        }
    }
}

/// A whole reply.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChatReply {
    /// The reply text.
    pub content: String,
    /// Reasoning sent apart from the text (empty when none).
    pub reasoning: String,
    /// Prompt tokens, when the server counted them.
    pub prompt_tokens: Option<u64>,
    /// Completion tokens, when the server counted them.
    pub completion_tokens: Option<u64>,
    /// How many times the request was re-sent before it got through.
    pub retries: u32,
}

/// What went wrong inside a reply stream.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Fault {
    /// The server sent an error object after starting the reply.
    MidStream(String),
    /// The stream ended early.
    Cut(String),
    /// A line that is not the protocol.
    Garbage(String),
}

/// Why a call failed: one sentence naming the URL (never the key) and what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChatError {
    /// No connection after every retry.
    #[error(
        "cannot reach {url} after {tries} tries ({last}); check that the server is running and the address and port are right"
    )]
    Unreachable {
        /// The chat URL.
        url: String,
        /// Tries made.
        tries: u32,
        /// The last error.
        last: String,
    },
    /// Still 429/5xx after every retry.
    #[error("{url} still answered HTTP {status} after {tries} tries: {message}")]
    Overloaded {
        /// The chat URL.
        url: String,
        /// The last status.
        status: u16,
        /// Tries made.
        tries: u32,
        /// The server's message.
        message: String,
    },
    /// A non-retryable HTTP error, e.g. 404 for an unknown model.
    #[error("{url} refused the request with HTTP {status}: {message}{hint}")]
    Refused {
        /// The chat URL.
        url: String,
        /// The status.
        status: u16,
        /// The server's message.
        message: String,
        /// What to do.
        hint: &'static str,
    },
    /// A time limit passed.
    #[error(
        "{url} gave no {what} within {secs} s; raise --timeout-{flag} or check the server load"
    )]
    Timeout {
        /// The chat URL.
        url: String,
        /// `first token` or `complete reply`.
        what: &'static str,
        /// The limit.
        secs: f64,
        /// The flag that sets it.
        flag: &'static str,
    },
    /// The reply broke off; not retried so a generation never runs twice unseen.
    #[error("the reply from {url} broke off: {reason} (the step was not retried)")]
    Stream {
        /// The chat URL.
        url: String,
        /// What happened.
        reason: String,
    },
}

impl ChatError {
    /// True when every later call to the endpoint would fail the same way (no server, an
    /// unknown model, a bad key), so a batch should stop instead of failing each episode.
    pub fn is_fatal(&self) -> bool {
        match self {
            ChatError::Unreachable { .. } => true,
            ChatError::Refused { status, .. } => matches!(status, 401 | 403 | 404),
            _ => false,
        }
    }
}

/// A client for one endpoint.
#[derive(Debug, Clone)]
pub struct ChatClient {
    /// Where requests go.
    pub endpoint: Endpoint,
    /// Sampling options.
    pub options: ChatOptions,
    /// Limits.
    pub timeouts: Timeouts,
    /// Retry rules.
    pub retry: RetryPolicy,
    http: reqwest::Client,
}

impl ChatClient {
    /// A client with its own connection pool.
    pub fn new(
        endpoint: Endpoint,
        options: ChatOptions,
        timeouts: Timeouts,
        retry: RetryPolicy,
    ) -> anyhow::Result<Self> {
        let http = reqwest::Client::builder()
            .connect_timeout(timeouts.connect)
            .tcp_nodelay(true)
            .pool_idle_timeout(Duration::from_secs(90))
            .build()
            .map_err(|e| anyhow::anyhow!("cannot set up the HTTP client ({e})"))?;
        Ok(ChatClient {
            endpoint,
            options,
            timeouts,
            retry,
            http,
        })
    }

    /// Sends one chat and streams the reply, handing tokens to `sink` as they arrive.
    pub async fn chat(
        &self,
        messages: &[Message],
        sink: Option<&TokenSink>,
    ) -> Result<ChatReply, ChatError> {
        let e = &self.endpoint;
        let url = e.chat_url();
        let body = match e.api {
            Api::Ollama => ollama::body(&e.model, messages, &self.options),
            Api::Openai => openai::body(&e.model, messages, &self.options),
        };
        // Serialised once: retries re-send the same bytes.
        let bytes = body;
        let deadline = tokio::time::Instant::now() + self.timeouts.reply;
        let mut retries = 0u32;
        loop {
            let started = Instant::now();
            let mut req = self
                .http
                .post(&url)
                .header(reqwest::header::CONTENT_TYPE, "application/json")
                .body(bytes.clone());
            if let Some(k) = &e.key {
                req = req.bearer_auth(k);
            }
            let first =
                tokio::time::Instant::from_std(started + self.timeouts.first_token).min(deadline);
            let resp = match timeout_at(first, req.send()).await {
                Err(_) => return Err(self.timeout(first == deadline)),
                Ok(Err(err)) => {
                    let last = describe(&err);
                    if retries < self.retry.max_retries && (err.is_connect() || err.is_request()) {
                        retries += 1;
                        tokio::time::sleep(self.retry.delay(retries, None)).await;
                        continue;
                    }
                    return Err(ChatError::Unreachable {
                        url,
                        tries: retries + 1,
                        last,
                    });
                }
                Ok(Ok(r)) => r,
            };
            let status = resp.status();
            if status.as_u16() == 429 || status.is_server_error() {
                let after = retry::parse_retry_after(
                    resp.headers()
                        .get(reqwest::header::RETRY_AFTER)
                        .and_then(|v| v.to_str().ok()),
                );
                let message = timeout_at(deadline, error_body(resp))
                    .await
                    .unwrap_or_else(|_| "(no body in time)".into());
                if retries < self.retry.max_retries {
                    retries += 1;
                    tokio::time::sleep(self.retry.delay(retries, after)).await;
                    continue;
                }
                return Err(ChatError::Overloaded {
                    url,
                    status: status.as_u16(),
                    tries: retries + 1,
                    message,
                });
            }
            if !status.is_success() {
                let message = timeout_at(deadline, error_body(resp))
                    .await
                    .unwrap_or_else(|_| "(no body in time)".into());
                let hint = match status.as_u16() {
                    404 => "; check the model name (ollama list / GET /v1/models) and the address",
                    401 | 403 => "; set AGRIVLN_API_KEY (or OPENAI_API_KEY) to a valid key",
                    _ => "",
                };
                return Err(ChatError::Refused {
                    url,
                    status: status.as_u16(),
                    message,
                    hint,
                });
            }
            let mut parser: Box<dyn WireParser> = match e.api {
                Api::Ollama => Box::new(ollama::Parser::default()),
                Api::Openai => Box::new(openai::Parser::default()),
            };
            let mut reply = self
                .read_stream(resp, parser.as_mut(), first, deadline, sink)
                .await?;
            reply.retries = retries;
            return Ok(reply);
        }
    }

    async fn read_stream(
        &self,
        resp: reqwest::Response,
        parser: &mut dyn WireParser,
        first: tokio::time::Instant,
        deadline: tokio::time::Instant,
        sink: Option<&TokenSink>,
    ) -> Result<ChatReply, ChatError> {
        let url = self.endpoint.chat_url();
        let fault = |f: Fault| ChatError::Stream {
            url: url.clone(),
            reason: match f {
                Fault::MidStream(m) => format!("the server reported an error mid-reply: {m}"),
                Fault::Cut(m) => m,
                Fault::Garbage(l) => {
                    format!("the server sent something that is not the protocol: {l:?}")
                }
            },
        };
        let mut body = resp.bytes_stream();
        let mut lines = Lines::default();
        let mut got_bytes = false;
        loop {
            let limit = if got_bytes { deadline } else { first };
            let chunk = match timeout_at(limit, body.next()).await {
                Err(_) => return Err(self.timeout(got_bytes || limit == deadline)),
                Ok(None) => break,
                Ok(Some(Err(err))) => {
                    return Err(fault(Fault::Cut(format!(
                        "the connection broke mid-reply ({})",
                        describe(&err)
                    ))));
                }
                Ok(Some(Ok(c))) => c,
            };
            got_bytes |= !chunk.is_empty();
            for line in lines.push(&chunk) {
                if parser.line(&line, sink).map_err(fault)? {
                    // Read the end of the body (the closing chunk) so the connection goes
                    // back to the pool instead of being closed; a server that keeps the
                    // stream open after its end marker only costs this short wait.
                    let drain = async { while let Some(Ok(_)) = body.next().await {} };
                    let _ = tokio::time::timeout(Duration::from_millis(50), drain).await;
                    return Ok(parser.reply());
                }
            }
        }
        if let Some(line) = lines.rest()
            && parser.line(&line, sink).map_err(fault)?
        {
            return Ok(parser.reply());
        }
        parser.end().map_err(fault)?;
        Ok(parser.reply())
    }

    fn timeout(&self, whole: bool) -> ChatError {
        let (what, secs, flag) = if whole {
            ("complete reply", self.timeouts.reply, "reply")
        } else {
            ("first token", self.timeouts.first_token, "first-token")
        };
        ChatError::Timeout {
            url: self.endpoint.chat_url(),
            what,
            secs: secs.as_secs_f64(),
            flag,
        }
    }
}

/// A reqwest error as a short phrase (its source chain, without the URL it prints).
fn describe(e: &reqwest::Error) -> String {
    use std::error::Error;
    let mut parts = Vec::new();
    let mut src = e.source();
    while let Some(s) = src {
        parts.push(s.to_string());
        src = s.source();
    }
    let kind = if e.is_connect() {
        "connection failed"
    } else if e.is_timeout() {
        "timed out"
    } else if e.is_body() || e.is_decode() {
        "the body could not be read"
    } else {
        "request failed"
    };
    match parts.last() {
        Some(root) => format!("{kind}: {root}"),
        None => kind.to_string(),
    }
}

/// The error message in a failed reply's body: `{"error": "…"}`, `{"error": {"message": …}}`,
/// `{"detail": …}`, else the text itself (clipped).
async fn error_body(resp: reqwest::Response) -> String {
    let text = resp.text().await.unwrap_or_default();
    let msg = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| {
            v.get("error")
                .or_else(|| v.get("detail"))
                .map(ollama::error_text)
        });
    let m = msg.unwrap_or_else(|| ollama::clip(text.trim()));
    if m.is_empty() {
        "(empty body)".into()
    } else {
        m
    }
}
