//! Chat clients for vision-language and language models: Ollama native and
//! OpenAI-compatible, both streaming, with timeouts and retries before the first byte.

pub mod endpoint;
pub mod ollama;
pub mod openai;
pub mod probe;
pub(crate) mod redact;
pub mod retry;
pub mod stream;

use std::sync::Arc;
use std::time::{Duration, Instant};

use futures_util::StreamExt;
use tokio::time::timeout_at;

pub use endpoint::{Api, Endpoint};
pub use retry::RetryPolicy;
pub use stream::{Token, TokenSink};

use redact::Redactor;
use stream::{Emit, Lines, WireParser};

/// The most of an error reply's body that is read: 64 KiB (a proxy's HTML page or a
/// stack trace fits; a 200 MB body is cut off there and the connection dropped).
pub(crate) const MAX_ERROR_BODY: usize = 64 << 10;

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
    pub text: String,
    /// Images (user messages only).
    pub images: Vec<Image>,
}

/// Sampling and server options.
#[derive(Debug, Clone)]
pub struct ChatOptions {
    /// Sampling temperature (the paper: effectively greedy, 1e-4, for the VLM); `None`
    /// sends none, so the server samples as it is set up to (the reference sends no options
    /// to the subtask-list LLM).
    pub temperature: Option<f64>,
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
            temperature: Some(1e-4),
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

/// Why a call failed: one sentence naming the URL (never the key) and what to do. Every
/// text in it that came from the server has been through [`Redactor::clean`].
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
    /// The wait before the next try (the server's `Retry-After`, or the backoff) would end
    /// after `--timeout-reply`: the step fails at once instead of sleeping into a timeout.
    #[error(
        "{url} answered HTTP {status} ({message}) and {wait_from} {wait:.1} s, past the {secs} s --timeout-reply, so the step failed at once after {tries} tries; raise --timeout-reply or lower the server's load"
    )]
    WaitPastDeadline {
        /// The chat URL.
        url: String,
        /// The last status.
        status: u16,
        /// The server's message.
        message: String,
        /// `asked (Retry-After) for a wait of` or `the next retry would wait`.
        wait_from: &'static str,
        wait: f64,
        /// The limit.
        secs: f64,
        /// Tries made.
        tries: u32,
    },
    /// A non-retryable HTTP error, e.g. 404 for an unknown model.
    #[error("{url} refused the request with HTTP {status}: {message}{hint}")]
    Refused {
        /// The chat URL.
        url: String,
        status: u16,
        /// The server's message.
        message: String,
        /// What to do.
        hint: &'static str,
        /// Requests re-sent before the refusal.
        retries: u32,
    },
    /// The server's model list does not hold the model (found before the first episode).
    #[error(
        "{url} does not serve the model {model:?} (it lists {listed}); check the model name at the end of the --vlm/--llm address"
    )]
    UnknownModel {
        /// The model-list URL.
        url: String,
        /// The model asked for.
        model: String,
        /// The first names the server lists.
        listed: String,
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
        /// Requests re-sent before the limit passed.
        retries: u32,
    },
    /// The reply broke off; not retried so a generation never runs twice unseen.
    #[error("the reply from {url} broke off: {reason} (the step was not retried)")]
    Stream {
        /// The chat URL.
        url: String,
        /// What happened.
        reason: String,
        /// Requests re-sent before this reply began.
        retries: u32,
    },
}

impl ChatError {
    /// True when every later call to the endpoint would fail the same way (no server, an
    /// unknown model, a bad key), so a batch should stop instead of failing each episode.
    pub fn is_fatal(&self) -> bool {
        match self {
            ChatError::Unreachable { .. } | ChatError::UnknownModel { .. } => true,
            ChatError::Refused { status, .. } => matches!(status, 401 | 403 | 404),
            _ => false,
        }
    }

    /// Requests re-sent before the call failed (the batch summary counts them).
    pub fn retries(&self) -> u32 {
        match self {
            ChatError::Unreachable { tries, .. }
            | ChatError::Overloaded { tries, .. }
            | ChatError::WaitPastDeadline { tries, .. } => tries.saturating_sub(1),
            ChatError::Refused { retries, .. }
            | ChatError::Timeout { retries, .. }
            | ChatError::Stream { retries, .. } => *retries,
            ChatError::UnknownModel { .. } => 0,
        }
    }

    /// Sets the retry count of the variants that do not count tries themselves.
    fn with_retries(mut self, n: u32) -> ChatError {
        if let ChatError::Refused { retries, .. }
        | ChatError::Timeout { retries, .. }
        | ChatError::Stream { retries, .. } = &mut self
        {
            *retries = n;
        }
        self
    }

    /// The same error with the endpoint's secrets taken out of every text.
    fn redacted(mut self, r: &Redactor) -> ChatError {
        match &mut self {
            ChatError::Unreachable { url, last, .. } => {
                r.clean_in_place(url);
                r.clean_in_place(last);
            }
            ChatError::Overloaded { url, message, .. }
            | ChatError::WaitPastDeadline { url, message, .. }
            | ChatError::Refused { url, message, .. } => {
                r.clean_in_place(url);
                r.clean_in_place(message);
            }
            ChatError::UnknownModel { url, listed, .. } => {
                r.clean_in_place(url);
                r.clean_in_place(listed);
            }
            ChatError::Timeout { url, .. } => r.clean_in_place(url),
            ChatError::Stream { url, reason, .. } => {
                r.clean_in_place(url);
                r.clean_in_place(reason);
            }
        }
        self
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
    redactor: Redactor,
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
            redactor: Redactor::new(endpoint.key.as_deref()),
            endpoint,
            options,
            timeouts,
            retry,
            http,
        })
    }

    /// Server text with this endpoint's secrets taken out: every string that came from the
    /// server passes through here before the program keeps it.
    pub(crate) fn server_text(&self, s: &str) -> String {
        self.redactor.clean(s).into_owned()
    }

    /// Sends one chat and streams the reply, handing tokens to `sink` as they arrive. The
    /// whole exchange (tries, waits between them, the stream) ends by `--timeout-reply`.
    pub async fn chat(
        &self,
        messages: &[Message],
        sink: Option<&TokenSink>,
    ) -> Result<ChatReply, ChatError> {
        match self.exchange(messages, sink).await {
            Ok(mut reply) => {
                // Line by line the stream was already clean; a key cut across two tokens
                // is whole again here.
                self.redactor.clean_in_place(&mut reply.content);
                self.redactor.clean_in_place(&mut reply.reasoning);
                Ok(reply)
            }
            Err(e) => Err(e.redacted(&self.redactor)),
        }
    }

    async fn exchange(
        &self,
        messages: &[Message],
        sink: Option<&TokenSink>,
    ) -> Result<ChatReply, ChatError> {
        let e = &self.endpoint;
        let url = e.chat_url();
        // Serialised once: retries re-send the same bytes.
        let bytes = match e.api {
            Api::Ollama => ollama::body(&e.model, messages, &self.options),
            Api::Openai => openai::body(&e.model, messages, &self.options),
        };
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
                Err(_) => return Err(self.timeout(first == deadline, retries)),
                Ok(Err(err)) => {
                    let last = self.server_text(&describe(&err));
                    let wait = self.retry.delay(retries + 1, None);
                    if retries < self.retry.max_retries
                        && (err.is_connect() || err.is_request())
                        && tokio::time::Instant::now() + wait < deadline
                    {
                        retries += 1;
                        tokio::time::sleep(wait).await;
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
                let message = self.error_body(resp, deadline).await;
                if retries < self.retry.max_retries {
                    let wait = self.retry.delay(retries + 1, after);
                    if tokio::time::Instant::now() + wait >= deadline {
                        return Err(ChatError::WaitPastDeadline {
                            url,
                            status: status.as_u16(),
                            message,
                            wait_from: if after.is_some() {
                                "asked (Retry-After) for a wait of"
                            } else {
                                "the next retry would wait"
                            },
                            wait: wait.as_secs_f64(),
                            secs: self.timeouts.reply.as_secs_f64(),
                            tries: retries + 1,
                        });
                    }
                    retries += 1;
                    tokio::time::sleep(wait).await;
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
                return Err(self
                    .refused(status.as_u16(), resp, deadline, retries, false)
                    .await);
            }
            let mut parser: Box<dyn WireParser> = match e.api {
                Api::Ollama => Box::new(ollama::Parser::default()),
                Api::Openai => Box::new(openai::Parser::default()),
            };
            let mut reply = self
                .read_stream(resp, parser.as_mut(), first, deadline, sink)
                .await
                .map_err(|e| e.with_retries(retries))?;
            reply.retries = retries;
            return Ok(reply);
        }
    }

    /// A non-retryable status as an error, with the server's message and what to do
    /// (`probing`: the check before the first episode).
    async fn refused(
        &self,
        status: u16,
        resp: reqwest::Response,
        deadline: tokio::time::Instant,
        retries: u32,
        probing: bool,
    ) -> ChatError {
        let url = resp.url().to_string();
        let message = self.error_body(resp, deadline).await;
        let hint = match (status, probing) {
            (404, _) => "; check the model name (ollama list / GET /v1/models) and the address",
            (401 | 403, _) => "; set AGRIVLN_API_KEY (or OPENAI_API_KEY) to a valid key",
            // Some proxies (LiteLLM) answer an unknown model and a bad key with 400.
            (400, true) => {
                "; no episode was started: check the model name and the key (AGRIVLN_API_KEY or OPENAI_API_KEY)"
            }
            _ => "",
        };
        ChatError::Refused {
            url: self.server_text(&url),
            status,
            message,
            hint,
            retries,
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
            retries: 0,
        };
        let emit = Emit::new(sink, &self.redactor);
        let mut body = resp.bytes_stream();
        let mut lines = Lines::default();
        let mut got_bytes = false;
        loop {
            let limit = if got_bytes { deadline } else { first };
            let chunk = match timeout_at(limit, body.next()).await {
                Err(_) => return Err(self.timeout(got_bytes || limit == deadline, 0)),
                Ok(None) => break,
                Ok(Some(Err(err))) => {
                    return Err(fault(Fault::Cut(format!(
                        "the connection broke mid-reply ({})",
                        self.server_text(&describe(&err))
                    ))));
                }
                Ok(Some(Ok(c))) => c,
            };
            got_bytes |= !chunk.is_empty();
            let got = lines
                .push(&chunk)
                .map_err(|o| fault(Fault::Cut(o.describe())))?;
            for line in got {
                if parser
                    .line(&self.server_text(&line), &emit)
                    .map_err(fault)?
                {
                    // Read the end of the body (the closing chunk) so the connection goes
                    // back to the pool instead of being closed; a server that keeps the
                    // stream open after its end marker only costs this short wait.
                    let drain = async { while let Some(Ok(_)) = body.next().await {} };
                    let _ = tokio::time::timeout(Duration::from_millis(50), drain).await;
                    emit.finish();
                    return Ok(parser.reply());
                }
            }
            // A server may stream faster than it is read: the limit holds between chunks
            // too, not only while waiting for one.
            if tokio::time::Instant::now() >= deadline {
                return Err(self.timeout(true, 0));
            }
        }
        if let Some(line) = lines.rest()
            && parser
                .line(&self.server_text(&line), &emit)
                .map_err(fault)?
        {
            emit.finish();
            return Ok(parser.reply());
        }
        parser.end().map_err(fault)?;
        emit.finish();
        Ok(parser.reply())
    }

    fn timeout(&self, whole: bool, retries: u32) -> ChatError {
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
            retries,
        }
    }

    /// The error message in a failed reply's body: `{"error": "…"}`, `{"error": {"message":
    /// …}}`, `{"detail": …}`, else the text itself, clipped. At most [`MAX_ERROR_BODY`]
    /// bytes are read, and none after the deadline.
    async fn error_body(&self, resp: reqwest::Response, deadline: tokio::time::Instant) -> String {
        let Ok(buf) = timeout_at(deadline, read_capped(resp, MAX_ERROR_BODY)).await else {
            return "(no body in time)".into();
        };
        // Cleaned before it is cut, so that no part of a secret survives the cut.
        let text = self.server_text(&String::from_utf8_lossy(&buf));
        let msg = serde_json::from_str::<serde_json::Value>(&text)
            .ok()
            .and_then(|v| {
                v.get("error")
                    .or_else(|| v.get("detail"))
                    .map(ollama::error_text)
            });
        let m = match msg {
            Some(m) => ollama::clip_to(m.trim(), 400),
            None => ollama::clip(text.trim()),
        };
        if m.is_empty() {
            "(empty body)".into()
        } else {
            m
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

/// At most `cap` bytes of a body; the rest is never read (the connection is dropped).
async fn read_capped(resp: reqwest::Response, cap: usize) -> Vec<u8> {
    let mut body = resp.bytes_stream();
    let mut buf = Vec::new();
    while let Some(Ok(c)) = body.next().await {
        let room = cap - buf.len();
        buf.extend_from_slice(&c[..c.len().min(room)]);
        if buf.len() >= cap {
            break;
        }
    }
    buf
}
