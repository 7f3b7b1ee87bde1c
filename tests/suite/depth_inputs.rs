//! Depth reaches the prompts through `DepthInputs`: an in-memory implementation drives the
//! MDE representations against the test server, and the depth-rule baseline.

use crate::support;

use std::sync::Arc;
use std::time::Duration;

use agrivln_agent::inputs::{DepthInputs, DepthUnits};
use agrivln_agent::policy::{DepthRule, Policy, Vlm};
use agrivln_agent::prompt::{Representation, Templates};
use agrivln_agent::vlm::{ChatClient, ChatOptions, Endpoint, RetryPolicy, Timeouts};
use agrivln_agent::{Cancel, EpisodeEvent, EpisodeJob, LoopOptions, run_episode};
use agrivln_core::episode::{Episode, TimeKey};
use support::vlm_server::Server;

/// A wall that comes closer step by step; the map is a fixed tiny PNG.
struct Mem {
    units: DepthUnits,
}

impl DepthInputs for Mem {
    fn matrix(
        &self,
        _: &Episode,
        key: TimeKey,
        cols: usize,
        rows: usize,
    ) -> anyhow::Result<Vec<Vec<f32>>> {
        let d = 4.0 - key.seconds() as f32;
        Ok((0..rows).map(|_| (0..cols).map(|_| d).collect()).collect())
    }
    fn map_png(&self, _: &Episode, _: TimeKey) -> anyhow::Result<Vec<u8>> {
        Ok(b"\x89PNG fake".to_vec())
    }
    fn units(&self) -> DepthUnits {
        self.units
    }
}

fn load(root: &std::path::Path, name: &str) -> Arc<Episode> {
    Arc::new(
        Episode::load(name.parse().unwrap(), &root.join(name))
            .unwrap()
            .0,
    )
}

fn job(ep: &Arc<Episode>, out: &std::path::Path, policy: Arc<dyn Policy>) -> EpisodeJob {
    let stl = serde_json::from_str(
        support::vlm_server::STL_REPLY
            .split("<subtask_list>")
            .nth(1)
            .unwrap()
            .split("</subtask_list>")
            .next()
            .unwrap(),
    )
    .unwrap();
    EpisodeJob {
        ep: ep.clone(),
        out: out.to_path_buf(),
        stl,
        policy,
        method: "test".into(),
        lock: None,
    }
}

#[tokio::test]
async fn hybrid_sends_the_matrix_the_frame_and_the_map() {
    let d = tempfile::tempdir().unwrap();
    support::dataset::tiny(d.path());
    let ep = load(d.path(), "garden_1");
    for (units, word) in [
        (DepthUnits::Metres, "in metres"),
        (DepthUnits::Relative, "relative depth units"),
    ] {
        let srv = Server::start();
        let client = ChatClient::new(
            Endpoint::parse(&srv.openai("m"), None, None).unwrap(),
            ChatOptions::default(),
            Timeouts::default(),
            RetryPolicy {
                base: Duration::from_millis(10),
                ..RetryPolicy::default()
            },
        )
        .unwrap();
        let policy = Arc::new(Vlm {
            client,
            templates: Arc::new(Templates::default()),
            representation: Representation::Hybrid,
            depth: Arc::new(Mem { units }),
            size: (16, 9),
            max_image_side: Some(32),
        });
        let out = d.path().join(format!("run-{word}/garden_1"));
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
        let status = run_episode(
            job(&ep, &out, policy),
            &LoopOptions::default(),
            Some(&tx),
            &Cancel::never(),
        )
        .await
        .unwrap();
        drop(tx);
        assert_eq!(status.steps, ep.step_keys().len());
        let reqs = srv.requests.lock().unwrap().clone();
        let first = &reqs[0].body["messages"];
        let system = first[0]["content"].as_str().unwrap();
        assert!(system.contains(word) && system.contains("16×9"), "{system}");
        if units == DepthUnits::Relative {
            assert!(!system.contains("in metres"));
        }
        let user = &first[1]["content"];
        let text = user[0]["text"].as_str().unwrap();
        assert!(text.contains("<depth_matrix>\n[\n  [4.0, 4.0,"), "{text}");
        assert!(text.contains("\"state\": \"pending\""), "{text}");
        assert!(
            user[1]["image_url"]["url"]
                .as_str()
                .unwrap()
                .starts_with("data:image/jpeg;base64,")
        );
        assert!(
            user[2]["image_url"]["url"]
                .as_str()
                .unwrap()
                .starts_with("data:image/png;base64,")
        );
        // The second step sees the state the first reply set, and the nearer wall.
        let second = reqs[1].body["messages"][1]["content"][0]["text"]
            .as_str()
            .unwrap();
        assert!(
            second.contains("\"state\": \"doing\"") && second.contains("[3.8, 3.8,"),
            "{second}"
        );
        // The frame was shrunk to --max-image-side.
        let b64 = user[1]["image_url"]["url"]
            .as_str()
            .unwrap()
            .split(',')
            .nth(1)
            .unwrap();
        use base64::Engine;
        let jpeg = base64::engine::general_purpose::STANDARD
            .decode(b64)
            .unwrap();
        let img = image::load_from_memory(&jpeg).unwrap();
        assert_eq!((img.width(), img.height()), (32, 28));
        // Tokens streamed as events, tagged with the step.
        let mut tokens = 0;
        while let Some(e) = rx.recv().await {
            if let EpisodeEvent::Token { key, .. } = e {
                assert!(key.step().is_some());
                tokens += 1;
            }
        }
        assert!(tokens > 10);
    }
}

#[tokio::test]
async fn depth_rule_walks_until_the_wall_is_close() {
    let d = tempfile::tempdir().unwrap();
    support::dataset::tiny(d.path());
    let ep = load(d.path(), "farm_2");
    let policy = Arc::new(DepthRule {
        depth: Arc::new(Mem {
            units: DepthUnits::Metres,
        }),
        size: (16, 9),
    });
    let out = d.path().join("rule/farm_2");
    run_episode(
        job(&ep, &out, policy),
        &LoopOptions::default(),
        None,
        &Cancel::never(),
    )
    .await
    .unwrap();
    let p: Vec<serde_json::Value> =
        serde_json::from_slice(&std::fs::read(out.join("predict.json")).unwrap()).unwrap();
    let actions: Vec<&str> = p.iter().map(|e| e["action"].as_str().unwrap()).collect();
    // Clear while the wall is farther than 1.5 m (t < 2.5 s), then it stops in front of it.
    assert!(
        actions[..13].iter().all(|a| *a == "[FORWARD]"),
        "{actions:?}"
    );
    assert_eq!(
        actions.iter().filter(|a| **a == "[STOP]").count(),
        3,
        "{actions:?}"
    );
    assert!(p[0]["thought"].as_str().unwrap().contains("clear"));
}
