//! `--vlm` / `--llm` addresses: `ollama://HOST:PORT/MODEL`, `openai://HOST:PORT/v1/MODEL`,
//! or `http(s)://…` together with `--api ollama|openai`.

use std::fmt;

/// Which wire protocol a server speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Api {
    /// Ollama's native `/api/chat` (NDJSON streaming).
    Ollama,
    /// OpenAI-compatible `/v1/chat/completions` (SSE streaming).
    Openai,
}

/// One model on one server.
#[derive(Clone, PartialEq, Eq)]
pub struct Endpoint {
    /// The protocol.
    pub api: Api,
    /// `http(s)://host:port` (Ollama) or `http(s)://host:port/…/v1` (OpenAI).
    pub base: String,
    /// The model name as the server knows it.
    pub model: String,
    /// Bearer token; never printed (see the `Debug` impl).
    pub key: Option<String>,
}

impl fmt::Debug for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Endpoint")
            .field("api", &self.api)
            .field("base", &self.base)
            .field("model", &self.model)
            .field("key", &self.key.as_ref().map(|_| "<set>"))
            .finish()
    }
}

impl fmt::Display for Endpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (model {})", self.chat_url(), self.model)
    }
}

const FORMS: &str = "use ollama://HOST:PORT/MODEL, openai://HOST:PORT/v1/MODEL, or an http(s):// address with --api ollama|openai";

impl Endpoint {
    /// Parses an address; `api` is required for `http(s)://` addresses.
    pub fn parse(url: &str, api: Option<Api>, key: Option<String>) -> anyhow::Result<Endpoint> {
        // The address is quoted back in every message, so a password in it must not be, nor
        // a key in its query (`?api_key=sk-…`): everything from `?` or `#` on is left out.
        let shown = super::redact::userinfo_free(url).unwrap_or_else(|| url.to_string());
        let shown = match shown.find(['?', '#']) {
            Some(i) => format!("{}?…", &shown[..i]),
            None => shown,
        };
        let bad = |why: &str| {
            anyhow::anyhow!("--vlm/--llm {shown:?} is not a model address ({why}); {FORMS}")
        };
        let (scheme, rest) = url.split_once("://").ok_or_else(|| bad("no scheme"))?;
        let (api, http) = match (scheme, api) {
            ("ollama", _) => (Api::Ollama, "http"),
            ("openai", _) => (Api::Openai, "http"),
            ("http" | "https", Some(a)) => (a, scheme),
            ("http" | "https", None) => {
                return Err(bad(
                    "an http(s) address needs --api to say which protocol the server speaks",
                ));
            }
            _ => return Err(bad("unknown scheme")),
        };
        if rest.contains(['?', '#']) {
            // A key there would become part of the model name, and so of run.json and of
            // every table that names the model.
            return Err(bad(
                "a query or fragment in the address is not sent: put the key in AGRIVLN_API_KEY (or OPENAI_API_KEY) and drop the ?… part",
            ));
        }
        let (host, path) = rest.split_once('/').unwrap_or((rest, ""));
        if host.contains('@') {
            return Err(bad(
                "credentials in the address are not used: put the key in AGRIVLN_API_KEY (or OPENAI_API_KEY) and drop the user:password@ part",
            ));
        }
        if host.is_empty() || host.contains(['@', ' ', '?', '#']) {
            return Err(bad("missing or odd host"));
        }
        if let Some((_, port)) = host.rsplit_once(':')
            && !host.ends_with(']')
            && port.parse::<u16>().is_err()
        {
            return Err(bad("the port is not a number"));
        }
        let host = if host.contains(':') || api == Api::Openai || http == "https" {
            host.to_string()
        } else {
            format!("{host}:11434")
        };
        let segs: Vec<&str> = path.split('/').collect();
        let (base, model) = match api {
            Api::Ollama => (format!("{http}://{host}"), path.to_string()),
            Api::Openai => {
                let v = segs
                    .iter()
                    .position(|s| {
                        s.len() > 1
                            && s.starts_with('v')
                            && s[1..].bytes().all(|b| b.is_ascii_digit())
                    })
                    .ok_or_else(|| {
                        bad("an OpenAI-compatible address needs its /v1 path before the model")
                    })?;
                (
                    format!("{http}://{host}/{}", segs[..=v].join("/")),
                    segs[v + 1..].join("/"),
                )
            }
        };
        if model.trim().is_empty() {
            return Err(bad("no model name at the end"));
        }
        Ok(Endpoint {
            api,
            base,
            model,
            key,
        })
    }

    /// The URL chat requests go to.
    pub(crate) fn chat_url(&self) -> String {
        match self.api {
            Api::Ollama => format!("{}/api/chat", self.base),
            Api::Openai => format!("{}/chat/completions", self.base),
        }
    }

    /// The API key from `AGRIVLN_API_KEY`, else `OPENAI_API_KEY`.
    pub fn key_from_env() -> Option<String> {
        ["AGRIVLN_API_KEY", "OPENAI_API_KEY"]
            .iter()
            .filter_map(|k| std::env::var(k).ok())
            .find(|v| !v.trim().is_empty())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_in_the_query_is_refused_and_never_quoted() {
        for url in [
            "openai://127.0.0.1:8000/v1/qwen?api_key=sk-secret123",
            "ollama://127.0.0.1:11434/qwen2.5vl:32b?key=sk-secret123",
            "openai://h:1/v1/m#sk-secret123",
            "openai://h:1?api_key=sk-secret123",
        ] {
            let e = Endpoint::parse(url, None, None).unwrap_err().to_string();
            assert!(!e.contains("sk-secret123"), "{e}");
            assert!(e.contains("AGRIVLN_API_KEY") && e.contains("?…"), "{e}");
        }
    }

    #[test]
    fn parses_the_address_forms() {
        let e = Endpoint::parse("ollama://gpu1:11434/qwen2.5vl:32b", None, None).unwrap();
        assert_eq!(
            (e.api, e.chat_url().as_str(), e.model.as_str()),
            (Api::Ollama, "http://gpu1:11434/api/chat", "qwen2.5vl:32b")
        );
        let e = Endpoint::parse("ollama://localhost/llava", None, None).unwrap();
        assert_eq!(e.base, "http://localhost:11434");
        let e = Endpoint::parse(
            "openai://127.0.0.1:8000/v1/Qwen/Qwen2.5-VL-7B-Instruct",
            None,
            None,
        )
        .unwrap();
        assert_eq!(e.chat_url(), "http://127.0.0.1:8000/v1/chat/completions");
        assert_eq!(e.model, "Qwen/Qwen2.5-VL-7B-Instruct");
        let e = Endpoint::parse(
            "https://api.example.com/openai/v1/gpt-4o",
            Some(Api::Openai),
            Some("sk-test-7f3a9c".into()),
        )
        .unwrap();
        assert_eq!(
            e.chat_url(),
            "https://api.example.com/openai/v1/chat/completions"
        );
        // Both forms reach messages and logs: neither may carry the key.
        let (debug, display) = (format!("{e:?}"), format!("{e}"));
        assert!(!debug.contains("sk-test-7f3a9c"), "{debug}");
        assert!(debug.contains("key: Some(\"<set>\")"), "{debug}");
        assert!(!display.contains("sk-test-7f3a9c"), "{display}");
        assert_eq!(
            display,
            "https://api.example.com/openai/v1/chat/completions (model gpt-4o)"
        );
    }

    #[test]
    fn refuses_bad_addresses_in_one_sentence() {
        for u in [
            "localhost:11434/m",
            "ftp://x/m",
            "ollama://host:port/m",
            "ollama://h:1/",
            "openai://h:1/m",
            "https://h/v1/m",
            "openai://bob:hunter2@h:1/v1/m",
        ] {
            let e = Endpoint::parse(u, None, None).unwrap_err().to_string();
            let shown = super::super::redact::userinfo_free(u).unwrap_or_else(|| u.to_string());
            assert!(
                e.contains(&shown) && e.contains("ollama://HOST:PORT/MODEL"),
                "{e}"
            );
            assert!(!e.contains("hunter2"), "{e}");
        }
    }
}
