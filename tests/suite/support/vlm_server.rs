//! A scripted chat server on 127.0.0.1 speaking Ollama `/api/chat` (NDJSON) and
//! OpenAI-compatible `/v1/chat/completions` (SSE), with injectable faults. Hand-written
//! HTTP/1.1 so faults (cut streams, slow first bytes) are exact.
#![allow(dead_code)]

use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde_json::{Value, json};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};

/// What the server does wrong for one request.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// Nothing.
    None,
    /// HTTP 500 with an error body.
    Status500,
    /// HTTP 429 with `Retry-After` seconds.
    TooMany(u64),
    /// HTTP 404 for an unknown model (Ollama's body).
    UnknownModel,
    /// Wait this long before the status line.
    SlowFirstByte(Duration),
    /// Close the connection halfway through the reply.
    Cut,
    /// Send an error object halfway through the reply.
    MidStreamError,
    /// Send a line that is not the protocol.
    GarbageLine,
    /// Leave out token usage.
    MissingUsage,
    /// This status with this body (a 401 echoing the key, a LiteLLM-style 400).
    Status(u16, String),
    /// This error message halfway through the reply (in the protocol's error object).
    MidStreamMessage(String),
    /// HTTP 500 whose body is this many bytes (sent 1 MiB at a time).
    HugeErrorBody(usize),
    /// HTTP 200 and then 1 MiB chunks without a newline, up to 256 MiB.
    NoNewline,
    /// A valid token line every interval, never ending (up to 10 minutes).
    Trickle(Duration),
}

/// What the check before the first episode gets (`POST /api/show`, `GET /v1/models`).
#[derive(Debug, Clone, PartialEq)]
pub enum Probe {
    /// These models are served; an empty list serves any (and `/v1/models` lists nothing).
    Serve(Vec<String>),
    /// This status with this body on both paths.
    Status(u16, String),
    /// `/v1/models` answers 404, as proxies that do not list models do.
    NotListed,
    /// No answer for ten minutes.
    Hang,
}

/// One scripted answer.
#[derive(Debug, Clone)]
pub struct Answer {
    /// The reply text.
    pub reply: String,
    /// The fault.
    pub fault: Fault,
    /// Delay before the first byte (the "model time").
    pub delay: Duration,
}

impl Answer {
    /// A reply without faults.
    pub fn ok(reply: &str) -> Self {
        Answer {
            reply: reply.into(),
            fault: Fault::None,
            delay: Duration::ZERO,
        }
    }
    /// A fault with a default reply.
    pub fn fault(f: Fault) -> Self {
        Answer {
            reply: FORWARD.into(),
            fault: f,
            delay: Duration::ZERO,
        }
    }
}

/// A well-formed step reply.
pub const FORWARD: &str = "<thought> The path ahead is clear. </thought>\n<action> [FORWARD] </action>\n<state> Subtask NO.1 changes from pending to doing. </state>";

/// A request as received.
#[derive(Debug, Clone)]
pub struct Request {
    /// The path.
    pub path: String,
    /// Header lines, lower-case names.
    pub headers: Vec<(String, String)>,
    /// The JSON body.
    pub body: Value,
}

impl Request {
    /// A header's value.
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    /// All message text in the request.
    pub fn text(&self) -> String {
        self.body.to_string()
    }
}

type Responder = Arc<dyn Fn(&Request) -> Answer + Send + Sync>;

/// The running server.
#[derive(Clone)]
pub struct Server {
    /// Where it listens.
    pub addr: SocketAddr,
    script: Arc<Mutex<VecDeque<Answer>>>,
    default: Arc<Mutex<Responder>>,
    /// Every request, in arrival order.
    pub requests: Arc<Mutex<Vec<Request>>>,
    /// Keep requests in `requests` (benchmarks turn it off to measure the runner alone).
    pub record: Arc<std::sync::atomic::AtomicBool>,
    /// Chat requests served.
    pub served: Arc<std::sync::atomic::AtomicUsize>,
    /// What model checks get.
    pub probe: Arc<Mutex<Probe>>,
    /// Model checks, in arrival order (not in `requests` nor `served`).
    pub probes: Arc<Mutex<Vec<Request>>>,
    /// Bytes of huge bodies the client took (what the kernel accepted, buffers included).
    pub huge_sent: Arc<std::sync::atomic::AtomicUsize>,
}

impl Server {
    /// Starts on a free port, on its own thread and runtime.
    pub fn start() -> Server {
        let std_listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        std_listener.set_nonblocking(true).unwrap();
        let addr = std_listener.local_addr().unwrap();
        let server = Server {
            addr,
            script: Arc::default(),
            default: Arc::new(Mutex::new(Arc::new(|r: &Request| default_answer(r)))),
            requests: Arc::default(),
            record: Arc::new(std::sync::atomic::AtomicBool::new(true)),
            served: Arc::default(),
            probe: Arc::new(Mutex::new(Probe::Serve(Vec::new()))),
            probes: Arc::default(),
            huge_sent: Arc::default(),
        };
        let s = server.clone();
        std::thread::spawn(move || {
            // One thread: its timer keeps the scripted delays exact on a loaded machine.
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .unwrap();
            rt.block_on(async move {
                let listener = TcpListener::from_std(std_listener).unwrap();
                loop {
                    let Ok((sock, _)) = listener.accept().await else {
                        continue;
                    };
                    // As Ollama (Go) and vLLM (uvicorn) do: without it, Nagle's algorithm holds
                    // each streamed piece until the client's delayed ACK (40 ms) comes back.
                    let _ = sock.set_nodelay(true);
                    let s = s.clone();
                    tokio::spawn(async move {
                        let _ = s.serve(sock).await;
                    });
                }
            });
        });
        server
    }

    /// Queues answers for the next requests (then the default applies).
    pub fn script(&self, answers: impl IntoIterator<Item = Answer>) {
        self.script.lock().unwrap().extend(answers);
    }

    /// Replaces the default answer.
    pub fn set_default(&self, f: impl Fn(&Request) -> Answer + Send + Sync + 'static) {
        *self.default.lock().unwrap() = Arc::new(f);
    }

    /// `ollama://127.0.0.1:PORT/MODEL`.
    pub fn ollama(&self, model: &str) -> String {
        format!("ollama://{}/{model}", self.addr)
    }

    /// `openai://127.0.0.1:PORT/v1/MODEL`.
    pub fn openai(&self, model: &str) -> String {
        format!("openai://{}/v1/{model}", self.addr)
    }

    /// Sets what model checks get.
    pub fn set_probe(&self, p: Probe) {
        *self.probe.lock().unwrap() = p;
    }

    /// Model checks received so far.
    pub fn probe_count(&self) -> usize {
        self.probes.lock().unwrap().len()
    }

    /// Chat requests received so far.
    pub fn count(&self) -> usize {
        self.served.load(std::sync::atomic::Ordering::Relaxed)
    }

    async fn serve(&self, mut sock: TcpStream) -> std::io::Result<()> {
        let mut buf = Vec::new();
        loop {
            let Some(req) = read_request(
                &mut sock,
                &mut buf,
                self.record.load(std::sync::atomic::Ordering::Relaxed),
            )
            .await?
            else {
                return Ok(());
            };
            if req.path == "/api/show" || req.path.ends_with("/models") {
                self.probes.lock().unwrap().push(req.clone());
                let p = self.probe.lock().unwrap().clone();
                answer_probe(&mut sock, &req, &p).await?;
                continue;
            }
            self.served
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            if self.record.load(std::sync::atomic::Ordering::Relaxed) {
                self.requests.lock().unwrap().push(req.clone());
            }
            let next = self.script.lock().unwrap().pop_front();
            let answer = match next {
                Some(a) => a,
                None => {
                    let f = self.default.lock().unwrap().clone();
                    f(&req)
                }
            };
            if !respond(&mut sock, &req, &answer, &self.huge_sent).await? {
                return Ok(());
            }
        }
    }
}

/// Subtask lists for subtask-list prompts, a FORWARD step otherwise.
pub fn default_answer(r: &Request) -> Answer {
    if r.text().contains("<instruction>") {
        Answer::ok(STL_REPLY)
    } else {
        Answer::ok(FORWARD)
    }
}

/// A two-subtask list.
pub const STL_REPLY: &str = "<thought> Two parts. </thought>\n<subtask_list>\n[{\"step\": 1, \"subtask\": \"Walk to the gate\", \"start_condition\": \"always\", \"end_condition\": \"at the gate\"}, {\"step\": 2, \"subtask\": \"Stop when at the gate\", \"start_condition\": \"at the gate\", \"end_condition\": \"stopped\"}]\n</subtask_list>";

async fn read_request(
    sock: &mut TcpStream,
    buf: &mut Vec<u8>,
    parse: bool,
) -> std::io::Result<Option<Request>> {
    let head_end = loop {
        if let Some(i) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break i;
        }
        let mut tmp = [0u8; 65536];
        let n = sock.read(&mut tmp).await?;
        if n == 0 {
            return Ok(None);
        }
        buf.extend_from_slice(&tmp[..n]);
    };
    let head = String::from_utf8_lossy(&buf[..head_end]).into_owned();
    let mut lines = head.split("\r\n");
    let path = lines
        .next()
        .unwrap_or("")
        .split(' ')
        .nth(1)
        .unwrap_or("")
        .to_string();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let len: usize = headers
        .iter()
        .find(|(k, _)| k == "content-length")
        .and_then(|(_, v)| v.parse().ok())
        .unwrap_or(0);
    let start = head_end + 4;
    while buf.len() < start + len {
        let mut tmp = [0u8; 65536];
        let n = sock.read(&mut tmp).await?;
        if n == 0 {
            return Ok(None);
        }
        buf.extend_from_slice(&tmp[..n]);
    }
    let body = if parse {
        serde_json::from_slice(&buf[start..start + len]).unwrap_or(Value::Null)
    } else {
        Value::Null
    };
    buf.drain(..start + len);
    Ok(Some(Request {
        path,
        headers,
        body,
    }))
}

async fn answer_probe(sock: &mut TcpStream, req: &Request, p: &Probe) -> std::io::Result<bool> {
    let status = |code: u16| match code {
        400 => "400 Bad Request",
        401 => "401 Unauthorized",
        403 => "403 Forbidden",
        404 => "404 Not Found",
        500 => "500 Internal Server Error",
        _ => "418 I'm a teapot",
    };
    match p {
        Probe::Hang => {
            tokio::time::sleep(Duration::from_secs(600)).await;
            Ok(false)
        }
        Probe::Status(code, body) => plain(sock, status(*code), "", body).await,
        Probe::NotListed if req.path.ends_with("/models") => {
            plain(sock, "404 Not Found", "", r#"{"detail":"Not Found"}"#).await
        }
        Probe::Serve(models) if req.path.ends_with("/models") => {
            let data: Vec<Value> = models
                .iter()
                .map(|m| json!({"id": m, "object": "model"}))
                .collect();
            plain(
                sock,
                "200 OK",
                "",
                &json!({"object": "list", "data": data}).to_string(),
            )
            .await
        }
        Probe::Serve(models) => {
            let model = req.body["model"].as_str().unwrap_or("");
            if models.is_empty() || models.iter().any(|m| m == model) {
                plain(sock, "200 OK", "", r#"{"modelfile":"","details":{}}"#).await
            } else {
                plain(
                    sock,
                    "404 Not Found",
                    "",
                    &json!({"error": format!("model '{model}' not found")}).to_string(),
                )
                .await
            }
        }
        Probe::NotListed => plain(sock, "200 OK", "", r#"{"modelfile":"","details":{}}"#).await,
    }
}

async fn plain(
    sock: &mut TcpStream,
    status: &str,
    extra: &str,
    body: &str,
) -> std::io::Result<bool> {
    let msg = format!(
        "HTTP/1.1 {status}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n{extra}\r\n{body}",
        body.len()
    );
    sock.write_all(msg.as_bytes()).await?;
    Ok(true)
}

async fn chunk(sock: &mut TcpStream, data: &str) -> std::io::Result<()> {
    sock.write_all(format!("{:x}\r\n{data}\r\n", data.len()).as_bytes())
        .await?;
    sock.flush().await
}

/// Writes the answer; returns whether the connection stays usable.
async fn respond(
    sock: &mut TcpStream,
    req: &Request,
    a: &Answer,
    huge_sent: &std::sync::atomic::AtomicUsize,
) -> std::io::Result<bool> {
    tokio::time::sleep(a.delay).await;
    match &a.fault {
        Fault::Status500 => {
            return plain(
                sock,
                "500 Internal Server Error",
                "",
                r#"{"error":"the GPU fell over"}"#,
            )
            .await;
        }
        Fault::TooMany(s) => {
            return plain(
                sock,
                "429 Too Many Requests",
                &format!("Retry-After: {s}\r\n"),
                r#"{"error":{"message":"slow down"}}"#,
            )
            .await;
        }
        Fault::UnknownModel => {
            let model = req.body["model"].as_str().unwrap_or("");
            return plain(
                sock,
                "404 Not Found",
                "",
                &json!({"error": format!("model \"{model}\" not found, try pulling it first")})
                    .to_string(),
            )
            .await;
        }
        Fault::Status(code, body) => {
            let line = match code {
                400 => "400 Bad Request",
                401 => "401 Unauthorized",
                403 => "403 Forbidden",
                404 => "404 Not Found",
                _ => "500 Internal Server Error",
            };
            return plain(sock, line, "", body).await;
        }
        Fault::HugeErrorBody(n) => {
            sock.write_all(
                format!("HTTP/1.1 500 Internal Server Error\r\nContent-Type: text/plain\r\nContent-Length: {n}\r\n\r\n")
                    .as_bytes(),
            )
            .await?;
            let mb = vec![b'x'; 1 << 20];
            let mut left = *n;
            while left > 0 {
                let k = left.min(mb.len());
                sock.write_all(&mb[..k]).await?;
                huge_sent.fetch_add(k, std::sync::atomic::Ordering::Relaxed);
                left -= k;
            }
            return Ok(true);
        }
        Fault::SlowFirstByte(d) => tokio::time::sleep(*d).await,
        _ => {}
    }
    let openai = req.path.starts_with("/v1/");
    let ctype = if openai {
        "text/event-stream"
    } else {
        "application/x-ndjson"
    };
    sock.write_all(
        format!("HTTP/1.1 200 OK\r\nContent-Type: {ctype}\r\nTransfer-Encoding: chunked\r\n\r\n")
            .as_bytes(),
    )
    .await?;
    if a.fault == Fault::NoNewline {
        let mb = "x".repeat(1 << 20);
        for _ in 0..256 {
            chunk(sock, &mb).await?;
        }
        return Ok(false);
    }
    if let Fault::Trickle(every) = a.fault {
        let started = std::time::Instant::now();
        while started.elapsed() < Duration::from_secs(600) {
            let line = if openai {
                format!(
                    "data: {}\n\n",
                    json!({"choices": [{"index": 0, "delta": {"content": "."}, "finish_reason": null}]})
                )
            } else {
                format!(
                    "{}\n",
                    json!({"message": {"role": "assistant", "content": "."}, "done": false})
                )
            };
            chunk(sock, &line).await?;
            tokio::time::sleep(every).await;
        }
        return Ok(false);
    }
    let pieces: Vec<String> = a
        .reply
        .chars()
        .collect::<Vec<_>>()
        .chunks(16)
        .map(|c| c.iter().collect())
        .collect();
    let half = pieces.len() / 2;
    for (i, p) in pieces.iter().enumerate() {
        if i == half {
            match &a.fault {
                Fault::Cut => return Ok(false), // dropped socket: no terminating chunk
                Fault::MidStreamMessage(m) => {
                    let line = if openai {
                        format!("data: {}\n\n", json!({"error": {"message": m}}))
                    } else {
                        format!("{}\n", json!({"error": m}))
                    };
                    chunk(sock, &line).await?;
                    chunk(sock, "").await?;
                    return Ok(true);
                }
                Fault::MidStreamError => {
                    let line = if openai {
                        "data: {\"error\":{\"message\":\"model runner crashed\"}}\n\n".to_string()
                    } else {
                        "{\"error\":\"model runner crashed\"}\n".to_string()
                    };
                    chunk(sock, &line).await?;
                    chunk(sock, "").await?;
                    return Ok(true);
                }
                Fault::GarbageLine => {
                    chunk(
                        sock,
                        if openai {
                            "data: <html>bad gateway</html>\n\n"
                        } else {
                            "<html>bad gateway</html>\n"
                        },
                    )
                    .await?;
                    chunk(sock, "").await?;
                    return Ok(true);
                }
                _ => {}
            }
        }
        let line = if openai {
            format!(
                "data: {}\n\n",
                json!({"choices": [{"index": 0, "delta": {"content": p}, "finish_reason": null}]})
            )
        } else {
            format!(
                "{}\n",
                json!({"message": {"role": "assistant", "content": p}, "done": false})
            )
        };
        chunk(sock, &line).await?;
    }
    let usage = a.fault != Fault::MissingUsage;
    if openai {
        chunk(
            sock,
            &format!(
                "data: {}\n\n",
                json!({"choices": [{"index": 0, "delta": {}, "finish_reason": "stop"}]})
            ),
        )
        .await?;
        if usage {
            chunk(sock, &format!("data: {}\n\n", json!({"choices": [], "usage": {"prompt_tokens": 1234, "completion_tokens": 56}}))).await?;
        }
        chunk(sock, "data: [DONE]\n\n").await?;
    } else {
        let done = if usage {
            json!({"message": {"role": "assistant", "content": ""}, "done": true, "prompt_eval_count": 1234, "eval_count": 56})
        } else {
            json!({"message": {"role": "assistant", "content": ""}, "done": true})
        };
        chunk(sock, &format!("{done}\n")).await?;
    }
    chunk(sock, "").await?;
    Ok(true)
}
