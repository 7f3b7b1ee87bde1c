//! `--early-exit` gives the same A2A verdict as the full loop: scripted policies over many
//! random episodes, both loops run to disk, both folders scored by the evaluator.

use std::path::Path;
use std::sync::Arc;

use agrivln_agent::policy::{BoxFuture, Decision, Policy, StepContext};
use agrivln_agent::{Cancel, EpisodeJob, LoopOptions, run_episode};
use agrivln_core::episode::{Action, Episode, Info, Labels, Segment};
use agrivln_core::run::status::Status;
use agrivln_core::run::{EvalRun, Subtask};
use agrivln_eval::{Params, Protocol, score_episode};
use proptest::prelude::*;
use serde_json::json;

/// Plays a fixed list of actions, one per step (the "model"), with a state sentence.
struct Script(Vec<Option<Action>>);

impl Policy for Script {
    fn name(&self) -> String {
        "script".into()
    }
    fn calls_model(&self) -> bool {
        true
    }
    fn decide<'a>(&'a self, cx: StepContext<'a>) -> BoxFuture<'a, anyhow::Result<Decision>> {
        let i = cx.key.step().unwrap();
        let a = self.0.get(i).copied().flatten();
        Box::pin(async move {
            let mut d = Decision::default();
            d.reply.action = a.map(|a| a.as_str().to_string());
            d.reply.state = Some(match i % 3 {
                0 => "Subtask NO.1 changes from pending to doing.".into(),
                1 => "Subtask NO.1 changes from doing to done.".into(),
                _ => "Subtask NO.2 changes from pending to doing.".into(),
            });
            Ok(d)
        })
    }
}

fn episode(segs: Vec<(Action, f64)>, stop_len: f64, length: f64) -> Episode {
    let mut t = 0.0;
    let mut out = Vec::new();
    for (a, d) in segs {
        let e = ((t + d) * 1000.0f64).round() / 1000.0;
        out.push(Segment {
            action: a,
            start: t,
            end: e,
        });
        t = e;
    }
    out.push(Segment {
        action: Action::Stop,
        start: t,
        end: t + stop_len,
    });
    let (info, _) = Info::from_value(
        Path::new("info.json"),
        json!({"instruction": "go", "length": length}),
    );
    Episode {
        id: "farm_1".parse().unwrap(),
        dir: "farm_1".into(),
        info,
        labels: Labels::new(out),
    }
}

fn stl() -> Vec<Subtask> {
    (1..=3)
        .map(|i| {
            serde_json::from_value(
                json!({"step": i, "subtask": "s", "start_condition": "c", "end_condition": "e"}),
            )
            .unwrap()
        })
        .collect()
}

fn run(
    ep: &Arc<Episode>,
    dir: &Path,
    actions: &[Option<Action>],
    early: bool,
) -> agrivln_core::run::RunStatus {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    let job = EpisodeJob {
        ep: ep.clone(),
        out: dir.to_path_buf(),
        stl: stl(),
        policy: Arc::new(Script(actions.to_vec())),
        method: "script".into(),
        lock: None,
    };
    let opts = LoopOptions {
        early_exit: early,
        ..LoopOptions::default()
    };
    rt.block_on(run_episode(job, &opts, None, &Cancel::never()))
        .unwrap()
}

fn action() -> impl Strategy<Value = Option<Action>> {
    prop_oneof![
        6 => Just(Some(Action::Forward)),
        2 => Just(Some(Action::LeftRotate)),
        2 => Just(Some(Action::RightRotate)),
        1 => Just(Some(Action::Stop)),
        1 => Just(None),
    ]
}

fn segment() -> impl Strategy<Value = (Action, f64)> {
    (prop_oneof![3 => Just(Action::Forward), 1 => Just(Action::LeftRotate), 1 => Just(Action::RightRotate), 1 => Just(Action::Wait)], 1u32..3000)
        .prop_map(|(a, ms)| (a, ms as f64 / 1000.0))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]
    #[test]
    fn early_exit_gives_the_same_verdict(
        segs in prop::collection::vec(segment(), 1..8),
        actions in prop::collection::vec(action(), 80),
        length in prop_oneof![Just(-1.0), 1.0f64..30.0],
    ) {
        let ep = Arc::new(episode(segs, 1.0, length));
        let d = tempfile::tempdir().unwrap();
        let (full_dir, early_dir) = (d.path().join("full"), d.path().join("early"));
        let full = run(&ep, &full_dir, &actions, false);
        let early = run(&ep, &early_dir, &actions, true);
        prop_assert_eq!(full.status, Status::Finished);
        prop_assert!(early.steps <= full.steps);
        prop_assert!(early.calls + early.calls_saved <= ep.step_keys().len());
        let score = |dir: &Path| {
            let r = EvalRun::load(dir).unwrap();
            score_episode(&ep, Some(&r), &Params::default(), Protocol::A2a)
        };
        let (a, b) = (score(&full_dir), score(&early_dir));
        prop_assert_eq!((a.kind, a.stop_t, a.sr, a.ne, a.isr), (b.kind, b.stop_t, b.sr, b.ne, b.isr));
        // The early run is a prefix of the full one.
        let pa = std::fs::read_to_string(full_dir.join("predict.json")).unwrap();
        let pb: Vec<serde_json::Value> = serde_json::from_str(&std::fs::read_to_string(early_dir.join("predict.json")).unwrap()).unwrap();
        let pa: Vec<serde_json::Value> = serde_json::from_str(&pa).unwrap();
        prop_assert_eq!(&pa[..pb.len()], &pb[..]);
    }
}

#[test]
fn early_exit_saves_calls_on_an_early_stop() {
    let ep = Arc::new(episode(vec![(Action::Forward, 8.0)], 1.0, 10.0));
    let mut actions = vec![Some(Action::Forward); 15];
    actions.extend([Some(Action::Stop); 3]);
    let d = tempfile::tempdir().unwrap();
    let s = run(&ep, d.path(), &actions, true);
    assert_eq!(s.status, Status::EarlyExit);
    // Keys 0'0 … 8'2 (42 steps); the first STOP at 3'0 (step 15) fixes the verdict.
    assert_eq!((s.steps, s.calls, s.calls_saved), (16, 16, 42 - 16));
}
