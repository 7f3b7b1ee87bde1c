//! Streaming plumbing: the token channel the viewer reads while a reply is written, and the
//! line splitter both wire formats (NDJSON, SSE) are read through.

use tokio::sync::mpsc;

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

/// Splits a byte stream into lines (`\n`, with an optional `\r` before it).
#[derive(Debug, Default)]
pub struct Lines {
    buf: Vec<u8>,
}

impl Lines {
    /// Adds bytes and returns every complete line they finish.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<String> {
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        let mut start = 0;
        while let Some(i) = self.buf[start..].iter().position(|&b| b == b'\n') {
            let end = start + i;
            let line = &self.buf[start..end];
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            out.push(String::from_utf8_lossy(line).into_owned());
            start = end + 1;
        }
        self.buf.drain(..start);
        out
    }

    /// The text after the last newline, when the stream ends.
    pub fn rest(&mut self) -> Option<String> {
        let s = String::from_utf8_lossy(&std::mem::take(&mut self.buf))
            .trim()
            .to_string();
        (!s.is_empty()).then_some(s)
    }
}

/// What a wire parser makes of the streamed lines.
pub trait WireParser: Send {
    /// One line; `Ok(true)` when the reply is complete.
    fn line(&mut self, line: &str, sink: Option<&TokenSink>) -> Result<bool, super::Fault>;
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
        assert_eq!(l.push(b"ab"), Vec::<String>::new());
        assert_eq!(l.push(b"c\r\nde\n\nf"), vec!["abc", "de", ""]);
        assert_eq!(l.rest().as_deref(), Some("f"));
    }
}
