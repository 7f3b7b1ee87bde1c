//! Streaming plumbing: the token channel the viewer reads while a reply is written, and the
//! line splitter both wire formats (NDJSON, SSE) are read through.

use std::cell::RefCell;

use tokio::sync::mpsc;

use super::redact::{Pieces, Redactor};

/// A piece of a reply as it streams in.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Token {
    /// Reply text (what the tags are parsed from).
    Content(String),
    /// Reasoning text some servers send apart (`reasoning`, `reasoning_content`, `thinking`).
    Reasoning(String),
}

/// Where tokens go; unbounded so a slow reader never stalls a generation.
pub type TokenSink = mpsc::UnboundedSender<Token>;

/// The longest line of a reply stream: one NDJSON object or SSE field. A token is a few
/// bytes and a final line a few hundred, so 1 MiB only stops a server that never sends a
/// newline (docs/run.md, "Limits on what a server sends").
pub(crate) const MAX_LINE: usize = 1 << 20;

/// The most a reply stream may carry in all: 16 MiB, far above any reply a step can use.
pub(crate) const MAX_STREAM: usize = 16 << 20;

/// Splits a byte stream into lines (`\n`, with an optional `\r` before it), in time linear
/// in the bytes: each byte is looked at once, however the stream is cut into chunks.
#[derive(Debug, Default)]
pub struct Lines {
    buf: Vec<u8>,
    /// `buf[..scanned]` holds no newline.
    scanned: usize,
    /// Bytes taken in so far.
    total: usize,
}

/// Why the splitter gave up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Overflow {
    /// A line passed [`MAX_LINE`].
    Line,
    /// The stream passed [`MAX_STREAM`].
    Stream,
}

impl Overflow {
    /// The sentence for the step's error.
    pub fn describe(self) -> String {
        match self {
            Overflow::Line => format!(
                "a line of the reply passed {} MiB without a newline",
                MAX_LINE >> 20
            ),
            Overflow::Stream => format!("the reply passed {} MiB", MAX_STREAM >> 20),
        }
    }
}

impl Lines {
    /// Adds bytes and returns every complete line they finish.
    pub fn push(&mut self, bytes: &[u8]) -> Result<Vec<String>, Overflow> {
        self.total = self.total.saturating_add(bytes.len());
        if self.total > MAX_STREAM {
            return Err(Overflow::Stream);
        }
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        let mut start = 0;
        let mut from = self.scanned;
        while let Some(i) = self.buf[from..].iter().position(|&b| b == b'\n') {
            let end = from + i;
            if end - start > MAX_LINE {
                return Err(Overflow::Line);
            }
            let line = &self.buf[start..end];
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            out.push(String::from_utf8_lossy(line).into_owned());
            start = end + 1;
            from = start;
        }
        self.buf.drain(..start);
        self.scanned = self.buf.len();
        if self.buf.len() > MAX_LINE {
            return Err(Overflow::Line);
        }
        Ok(out)
    }

    /// The text after the last newline, when the stream ends.
    pub fn rest(&mut self) -> Option<String> {
        self.scanned = 0;
        let s = String::from_utf8_lossy(&std::mem::take(&mut self.buf))
            .trim()
            .to_string();
        (!s.is_empty()).then_some(s)
    }
}

/// Where a parser hands the pieces of a reply: to the viewer's channel, with the
/// endpoint's secrets taken out first, also when a key is cut across pieces (see
/// `redact.rs`).
pub(crate) struct Emit<'a> {
    sink: Option<&'a TokenSink>,
    redactor: &'a Redactor,
    content: RefCell<Pieces>,
    reasoning: RefCell<Pieces>,
}

impl<'a> Emit<'a> {
    /// Pieces for `sink`, cleaned by `redactor`.
    pub fn new(sink: Option<&'a TokenSink>, redactor: &'a Redactor) -> Self {
        Emit {
            sink,
            redactor,
            content: RefCell::default(),
            reasoning: RefCell::default(),
        }
    }
    /// A piece of reply text.
    pub fn content(&self, t: &str) {
        self.send(&self.content, t, Token::Content);
    }
    /// A piece of reasoning.
    pub fn reasoning(&self, t: &str) {
        self.send(&self.reasoning, t, Token::Reasoning);
    }
    /// Hands on what was held back (the reply is complete).
    pub fn finish(&self) {
        if let Some(s) = self.sink {
            for (p, make) in [
                (&self.reasoning, Token::Reasoning as fn(String) -> Token),
                (&self.content, Token::Content),
            ] {
                let rest = p.borrow_mut().finish(self.redactor);
                if !rest.is_empty() {
                    let _ = s.send(make(rest));
                }
            }
        }
    }
    fn send(&self, pieces: &RefCell<Pieces>, t: &str, make: fn(String) -> Token) {
        if let Some(s) = self.sink {
            let out = pieces.borrow_mut().push(self.redactor, t);
            if !out.is_empty() {
                let _ = s.send(make(out));
            }
        }
    }
}

/// What a wire parser makes of the streamed lines.
pub(crate) trait WireParser: Send {
    /// One line; `Ok(true)` when the reply is complete.
    fn line(&mut self, line: &str, emit: &Emit<'_>) -> Result<bool, super::Fault>;
    /// The stream ended; `complete` says whether the parser saw its end marker.
    fn end(&mut self) -> Result<(), super::Fault>;
    /// The reply gathered so far.
    fn reply(&mut self) -> super::ChatReply;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splits_lines_across_chunks() {
        let mut l = Lines::default();
        assert_eq!(l.push(b"ab"), Ok(Vec::<String>::new()));
        assert_eq!(
            l.push(b"c\r\nde\n\nf"),
            Ok(vec!["abc".into(), "de".into(), String::new()])
        );
        assert_eq!(l.push(b"g\nh"), Ok(vec!["fg".to_string()]));
        assert_eq!(l.rest().as_deref(), Some("h"));
    }

    #[test]
    fn refuses_a_line_or_a_stream_past_its_cap() {
        let mut l = Lines::default();
        let mb = vec![b'x'; 1 << 19];
        assert!(l.push(&mb).is_ok() && l.push(&mb).is_ok());
        assert_eq!(l.push(b"x"), Err(Overflow::Line));
        let mut l = Lines::default();
        let line = [vec![b'y'; 1023], vec![b'\n']].concat();
        let mut pushed = 0;
        let err = loop {
            match l.push(&line) {
                Ok(v) => assert_eq!(v.len(), 1),
                Err(e) => break e,
            }
            pushed += line.len();
        };
        assert_eq!((err, pushed), (Overflow::Stream, MAX_STREAM));
    }
}
