//! One check of an endpoint before the first episode, so that an unknown model or a
//! rejected key stops the batch with one sentence instead of failing episode after episode
//! (some servers, LiteLLM among them, answer both with HTTP 400, which a step alone cannot
//! tell from a bad request). docs/run.md, "Checked before the first episode", describes it.
//!
//! - Ollama: `POST /api/show {"model": …}`; 404 means the model is not pulled.
//! - OpenAI-compatible: `GET /v1/models`; a list without the model stops the batch. A server
//!   that lists nothing there (404, 405, 501: some proxies) gets a one-token chat instead,
//!   the only case where the check costs a generation.
//!
//! 400, 401, 403 and 404 stop the batch, quoting the server (redacted); an unreachable server
//! too, after the same retries as a step. A busy server (429, 5xx) is left to the steps'
//! retries. Connecting is bounded by `--timeout-connect`, the answer by
//! `--timeout-first-token`.

use serde_json::{Value, json};
use tokio::time::timeout_at;

use super::{Api, ChatClient, ChatError, ChatOptions, Message, Role};

/// How many model names an "it lists …" message shows.
const LISTED: usize = 8;

impl ChatClient {
    /// Checks that the endpoint answers and serves the model; `Err` means the batch should
    /// not start.
    pub async fn probe(&self) -> Result<(), ChatError> {
        match self.probe_raw().await {
            Ok(()) => Ok(()),
            Err(e) => Err(e.redacted(&self.redactor)),
        }
    }

    async fn probe_raw(&self) -> Result<(), ChatError> {
        let e = &self.endpoint;
        let (url, req) = match e.api {
            Api::Ollama => {
                let url = format!("{}/api/show", e.base);
                // `name` for Ollama releases from before `model` replaced it.
                let req = self
                    .http
                    .post(&url)
                    .json(&json!({"model": e.model, "name": e.model}));
                (url, req)
            }
            Api::Openai => {
                let url = format!("{}/models", e.base);
                (url.clone(), self.http.get(&url))
            }
        };
        let req = match &e.key {
            Some(k) => req.bearer_auth(k),
            None => req,
        };
        let deadline = tokio::time::Instant::now() + self.timeouts.first_token;
        let mut tries = 0u32;
        let resp = loop {
            let Some(attempt) = req.try_clone() else {
                return Ok(());
            };
            match timeout_at(deadline, attempt.send()).await {
                Err(_) => return Err(self.probe_timeout()),
                Ok(Ok(r)) => break r,
                Ok(Err(err)) => {
                    tries += 1;
                    let wait = self.retry.delay(tries, None);
                    if tries <= self.retry.max_retries
                        && (err.is_connect() || err.is_request())
                        && tokio::time::Instant::now() + wait < deadline
                    {
                        tokio::time::sleep(wait).await;
                        continue;
                    }
                    return Err(ChatError::Unreachable {
                        url,
                        tries,
                        last: self.server_text(&super::describe(&err)),
                    });
                }
            }
        };
        let status = resp.status().as_u16();
        match (status, e.api) {
            (200..=299, Api::Ollama) => Ok(()),
            (200..=299, Api::Openai) => self.check_listed(&url, resp, deadline).await,
            (404 | 405 | 501, Api::Openai) => self.one_token().await,
            (400 | 401 | 403 | 404, _) => Err(self.refused(status, resp, deadline, 0, true).await),
            _ => Ok(()),
        }
    }

    /// `GET /v1/models` answered: the model must be in the list, when there is one.
    async fn check_listed(
        &self,
        url: &str,
        resp: reqwest::Response,
        deadline: tokio::time::Instant,
    ) -> Result<(), ChatError> {
        let body = match timeout_at(
            deadline,
            super::read_capped(resp, super::MAX_ERROR_BODY * 16),
        )
        .await
        {
            Ok(b) => b,
            Err(_) => return Err(self.probe_timeout()),
        };
        let ids: Vec<String> = serde_json::from_slice::<Value>(&body)
            .ok()
            .and_then(|v| v.get("data").and_then(Value::as_array).cloned())
            .unwrap_or_default()
            .iter()
            .filter_map(|m| m.get("id").and_then(Value::as_str).map(str::to_string))
            .collect();
        // An empty or unreadable list says nothing about the model.
        if ids.is_empty() || ids.contains(&self.endpoint.model) {
            return Ok(());
        }
        let mut listed = ids
            .iter()
            .take(LISTED)
            .map(|m| format!("{m:?}"))
            .collect::<Vec<_>>()
            .join(", ");
        if ids.len() > LISTED {
            listed.push_str(&format!(" and {} more", ids.len() - LISTED));
        }
        Err(ChatError::UnknownModel {
            url: url.to_string(),
            model: self.endpoint.model.clone(),
            listed,
        })
    }

    /// A one-token chat for servers that do not list their models; only a refusal or no
    /// server at all stops the batch.
    async fn one_token(&self) -> Result<(), ChatError> {
        let mut probe = self.clone();
        probe.options = ChatOptions {
            max_tokens: Some(1),
            ..self.options.clone()
        };
        probe.timeouts.reply = self.timeouts.first_token;
        let messages = [Message {
            role: Role::User,
            text: "Reply with one word.".into(),
            images: Vec::new(),
        }];
        match probe.exchange(&messages, None).await {
            Err(e @ ChatError::Unreachable { .. }) => Err(e),
            Err(
                e @ ChatError::Refused {
                    status: 400 | 401 | 403 | 404,
                    ..
                },
            ) => Err(e),
            _ => Ok(()),
        }
    }

    fn probe_timeout(&self) -> ChatError {
        ChatError::Timeout {
            url: self.endpoint.base.clone(),
            what: "answer to the check before the first episode",
            secs: self.timeouts.first_token.as_secs_f64(),
            flag: "first-token",
            retries: 0,
        }
    }
}
