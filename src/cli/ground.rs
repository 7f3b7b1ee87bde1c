//! `misalign --grounder`: asks the user's own vision-language model where each object a
//! claim names is, on the frames that have neither label maps nor a person's mark of it,
//! and keeps each answer as a mark by the model's name (crates/claims/src/grounding.rs), so
//! a second pass asks nothing.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::sync::Arc;

use anyhow::Context;
use futures_util::StreamExt;

use agrivln_agent::vlm::{
    ChatClient, ChatOptions, Endpoint, Image, Message, RetryPolicy, Role, Timeouts,
};
use agrivln_claims::finder::RunFindings;
use agrivln_claims::grounding::{self, Answer};
use agrivln_claims::marks::{EpisodeMarks, Mark, Marker};
use agrivln_core::episode::{Episode, EpisodeId, TimeKey};

/// How many questions are in flight at once.
const IN_FLIGHT: usize = 4;

/// The objects named by claims that nothing checks yet: (episode, frame) → objects.
fn wanted(runs: &[RunFindings]) -> BTreeMap<(EpisodeId, TimeKey), BTreeSet<String>> {
    let mut out: BTreeMap<(EpisodeId, TimeKey), BTreeSet<String>> = BTreeMap::new();
    for r in runs {
        for e in r.episodes.iter().filter(|e| !e.synthetic) {
            for st in &e.claimed {
                let Ok(key) = st.time.parse::<TimeKey>() else {
                    continue;
                };
                for f in &st.findings {
                    if let (Some(o), None) = (&f.claim.object, &f.truth) {
                        out.entry((e.id, key))
                            .or_default()
                            .insert(o.text.trim().to_ascii_lowercase());
                    }
                }
            }
        }
    }
    out
}

/// Asks `endpoint` about every object `runs` name without a truth, keeping the answers in
/// `folder`; returns how many questions were asked. A question whose answer holds no box
/// is said once and asked again next time.
pub fn ground(
    runs: &[RunFindings],
    episodes: &[Episode],
    endpoint: Endpoint,
    folder: &Path,
    timeout: std::time::Duration,
    progress: bool,
) -> anyhow::Result<usize> {
    let model = endpoint.model.clone();
    let by_id: BTreeMap<EpisodeId, &Episode> = episodes.iter().map(|e| (e.id, e)).collect();
    let mut todo: Vec<(EpisodeId, TimeKey, String)> = Vec::new();
    let mut files: BTreeMap<EpisodeId, EpisodeMarks> = BTreeMap::new();
    for ((id, key), objects) in wanted(runs) {
        if let std::collections::btree_map::Entry::Vacant(slot) = files.entry(id) {
            slot.insert(EpisodeMarks::load(folder, id)?.unwrap_or_else(|| EpisodeMarks::new(id)));
        }
        let known = &files[&id];
        for o in objects {
            if !known.at(key).any(|m| m.object.eq_ignore_ascii_case(&o)) {
                todo.push((id, key, o));
            }
        }
    }
    if todo.is_empty() {
        return Ok(0);
    }
    if progress {
        agrivln_core::say!(
            "misalign: asking {model} where {} object{} are",
            todo.len(),
            if todo.len() == 1 { "" } else { "s" }
        );
    }
    let client = Arc::new(ChatClient::new(
        endpoint,
        ChatOptions::default(),
        // One question, retries included, gets `timeout`: a server that stalls costs that,
        // not the runner's quarter of an hour.
        Timeouts {
            first_token: timeout,
            reply: timeout,
            ..Timeouts::default()
        },
        RetryPolicy::default(),
    )?);
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the grounder's client")?;
    let asked = todo.len();
    let mut unread = 0;
    // Each answer is written as it comes (its episode's file, whole and atomically), so a
    // pass stopped halfway, by a fault or a kill, keeps every answer it got.
    rt.block_on(async {
        let mut answers = futures_util::stream::iter(todo.into_iter().map(|(id, key, object)| {
            let client = client.clone();
            let ep = by_id.get(&id).copied();
            async move {
                let r = ask(&client, ep, key, &object).await;
                (id, key, object, r)
            }
        }))
        .buffer_unordered(IN_FLIGHT);
        while let Some((id, key, object, r)) = answers.next().await {
            let answer = match r {
                Ok(a) => a,
                Err(Fatal(e)) => return Err(e),
                Err(Unread(e)) => {
                    unread += 1;
                    agrivln_core::say!(
                        "warning: {id} {key} {object:?}: {e}; asked again next time"
                    );
                    continue;
                }
            };
            let Some(m) = files.get_mut(&id) else {
                continue;
            };
            m.put(Mark {
                time: key.to_string(),
                object,
                target: false,
                cells: Vec::new(),
                bbox: match answer {
                    Answer::Box(b) => Some(b),
                    Answer::Absent => None,
                },
                absent: answer == Answer::Absent,
                by: Marker::Grounder(model.clone()),
            });
            m.save(folder)?;
        }
        Ok::<(), anyhow::Error>(())
    })?;
    if progress && unread > 0 {
        agrivln_core::say!("misalign: {unread} of {asked} answers held no box");
    }
    Ok(asked)
}

/// Why a question got no answer.
enum Failure {
    /// The server or the model cannot answer at all: the command stops.
    Fatal(anyhow::Error),
    /// This answer could not be read.
    Unread(String),
}
use Failure::{Fatal, Unread};

async fn ask(
    client: &ChatClient,
    ep: Option<&Episode>,
    key: TimeKey,
    object: &str,
) -> Result<Answer, Failure> {
    let ep = ep.ok_or_else(|| Unread("the episode is not loaded".into()))?;
    let path = ep.frame_path(key);
    let bytes = std::fs::read(&path)
        .map_err(|e| Unread(format!("{}: cannot be read ({e})", path.display())))?;
    let head = agrivln_core::jpeg::probe(&bytes)
        .map_err(|e| Unread(format!("{}: {e}", path.display())))?;
    let (w, h) = (u32::from(head.width), u32::from(head.height));
    let msg = Message {
        role: Role::User,
        text: grounding::prompt(object, w, h),
        images: vec![Image {
            mime: "image/jpeg",
            data: Arc::new(bytes),
        }],
    };
    match client.chat(&[msg], None).await {
        Ok(reply) => grounding::parse(&reply.content, w, h).map_err(Unread),
        Err(e) if e.is_fatal() => Err(Fatal(anyhow::anyhow!("the grounder: {e}"))),
        Err(e) => Err(Unread(e.to_string())),
    }
}
