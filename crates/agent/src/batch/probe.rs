//! Before the first episode, every distinct model server of the batch (the step endpoints
//! and the subtask-list LLM) is checked once, all at the same time (see
//! `crates/agent/src/vlm/probe.rs` for what a check is).

use crate::vlm::ChatClient;

use super::{BatchConfig, StlSource};

/// `Err` with the first endpoint's refusal, in the order the endpoints were given.
pub async fn endpoints(cfg: &BatchConfig) -> anyhow::Result<()> {
    let mut clients: Vec<&ChatClient> = Vec::new();
    let llm = match &cfg.stl {
        StlSource::Llm(c, _) => Some(c.as_ref()),
        _ => None,
    };
    for c in cfg
        .lanes
        .iter()
        .filter_map(|l| l.policy.client())
        .chain(llm)
    {
        let same = |o: &&ChatClient| {
            o.endpoint.chat_url() == c.endpoint.chat_url() && o.endpoint.model == c.endpoint.model
        };
        if !clients.iter().any(same) {
            clients.push(c);
        }
    }
    let results = futures_util::future::join_all(clients.iter().map(|c| c.probe())).await;
    for r in results {
        r?;
    }
    Ok(())
}
