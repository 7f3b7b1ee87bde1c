//! Secrets out of server text. A server may echo the request back (a 401 body quoting the
//! Authorization header, a proxy's debug dump, a model repeating its prompt), so every string
//! that came from a server passes through [`Redactor::clean`] in `ChatClient` before the
//! program keeps it: the configured key and any `user:password@` in a URL become
//! `<redacted>` before a reply, an error or a streamed token reaches a file, a log or the
//! terminal (README.md, "agrivln run").

use std::borrow::Cow;

/// What replaces a secret.
pub const REDACTED: &str = "<redacted>";

/// The secrets of one endpoint.
#[derive(Clone, Default)]
pub struct Redactor {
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
    pub fn clean_in_place(&self, s: &mut String) {
        if let Cow::Owned(c) = self.clean(s) {
            *s = c;
        }
    }
}

/// `scheme://user:pass@host` → `scheme://<redacted>@host` for every URL in `s`; `None` when
/// there is none. The userinfo is what lies between `://` and the first `@` before the
/// next `/`, whitespace or quote.
pub fn userinfo_free(s: &str) -> Option<String> {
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
}
