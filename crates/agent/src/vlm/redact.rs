//! Secrets out of server text. A server may echo the request back (a 401 body quoting the
//! Authorization header, a proxy's debug dump, a model repeating its prompt), so every string
//! that came from a server passes through [`Redactor::clean`] in `ChatClient` before the
//! program keeps it: the configured key and any `user:password@` in a URL become
//! `<redacted>` before a reply, an error or a streamed token reaches a file, a log or the
//! terminal (docs/run.md, "Secrets").

use std::borrow::Cow;

/// What replaces a secret.
pub(crate) const REDACTED: &str = "<redacted>";

/// The secrets of one endpoint.
#[derive(Clone, Default)]
pub(crate) struct Redactor {
    key: Option<String>,
}

impl std::fmt::Debug for Redactor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Redactor")
    }
}

impl Redactor {
    /// Redacts `key` (when set and not blank) and URL userinfo.
    pub fn new(key: Option<&str>) -> Redactor {
        Redactor {
            key: key
                .map(str::trim)
                .filter(|k| !k.is_empty())
                .map(str::to_string),
        }
    }

    /// `s` without the key and without the userinfo of any URL in it.
    pub fn clean<'a>(&self, s: &'a str) -> Cow<'a, str> {
        let mut out = Cow::Borrowed(s);
        if let Some(k) = &self.key
            && out.contains(k.as_str())
        {
            out = Cow::Owned(out.replace(k.as_str(), REDACTED));
        }
        match userinfo_free(&out) {
            Some(clean) => Cow::Owned(clean),
            None => out,
        }
    }

    /// Cleans a string in place.
    pub(crate) fn clean_in_place(&self, s: &mut String) {
        if let Cow::Owned(c) = self.clean(s) {
            *s = c;
        }
    }
}

/// Redaction of text that arrives in pieces (streamed tokens): a key cut across two pieces
/// is held back until it is whole (and then replaced) or turns out not to be the key, so
/// no piece handed on ever holds part of it.
#[derive(Debug, Default)]
pub(crate) struct Pieces {
    pending: String,
}

impl Pieces {
    /// Takes a piece; returns the text that can be handed on now.
    pub fn push(&mut self, r: &Redactor, piece: &str) -> String {
        self.pending.push_str(piece);
        let Some(key) = &r.key else {
            return std::mem::take(&mut self.pending);
        };
        if self.pending.contains(key.as_str()) {
            self.pending = self.pending.replace(key.as_str(), REDACTED);
        }
        // Keep the longest end of the text that could still grow into the key.
        let keep = (1..key.len().min(self.pending.len() + 1))
            .rev()
            .find(|&n| {
                self.pending.is_char_boundary(self.pending.len() - n)
                    && key.starts_with(&self.pending[self.pending.len() - n..])
            })
            .unwrap_or(0);
        let rest = self.pending.split_off(self.pending.len() - keep);
        let out = std::mem::replace(&mut self.pending, rest);
        r.clean(&out).into_owned()
    }

    /// The text held back, when the stream ends.
    pub fn finish(&mut self, r: &Redactor) -> String {
        r.clean(&std::mem::take(&mut self.pending)).into_owned()
    }
}

/// `scheme://user:pass@host` → `scheme://<redacted>@host` for every URL in `s`; `None` when
/// there is none. The userinfo is what lies between `://` and the first `@` before the
/// next `/`, whitespace or quote.
pub(crate) fn userinfo_free(s: &str) -> Option<String> {
    if !s.contains("://") || !s.contains('@') {
        return None;
    }
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    let mut changed = false;
    while let Some(i) = rest.find("://") {
        let (head, tail) = rest.split_at(i + 3);
        out.push_str(head);
        let end = tail
            .find(|c: char| c == '/' || c.is_whitespace() || matches!(c, '"' | '\'' | '<' | '>'))
            .unwrap_or(tail.len());
        match tail[..end].rfind('@') {
            Some(at) if at > 0 => {
                out.push_str(REDACTED);
                out.push_str(&tail[at..end]);
                changed = true;
            }
            _ => out.push_str(&tail[..end]),
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    changed.then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removes_the_key_and_url_passwords_and_leaves_other_text() {
        let r = Redactor::new(Some("sk-abc123"));
        assert_eq!(
            r.clean("invalid header: Bearer sk-abc123 (sk-abc123)"),
            "invalid header: Bearer <redacted> (<redacted>)"
        );
        assert_eq!(
            r.clean("see https://bob:hunter2@proxy:4000/v1 and http://host/x@y"),
            "see https://<redacted>@proxy:4000/v1 and http://host/x@y"
        );
        assert!(matches!(r.clean("nothing here"), Cow::Borrowed(_)));
        assert_eq!(Redactor::new(Some("  ")).clean("a  b"), "a  b");
        assert_eq!(Redactor::new(None).clean("sk-abc123"), "sk-abc123");
    }

    #[test]
    fn a_key_cut_across_pieces_is_held_back_and_replaced() {
        let r = Redactor::new(Some("sk-abc123"));
        let mut p = Pieces::default();
        let mut out = String::new();
        for piece in ["token: s", "k-ab", "c1", "23 and sk-", "x done s"] {
            let o = p.push(&r, piece);
            assert!(!o.contains("sk-a") && !o.ends_with("sk-"), "{o:?}");
            out.push_str(&o);
        }
        out.push_str(&p.finish(&r));
        assert_eq!(out, "token: <redacted> and sk-x done s");
        let mut p = Pieces::default();
        assert_eq!(p.push(&Redactor::new(None), "sk-ab"), "sk-ab");
    }
}
