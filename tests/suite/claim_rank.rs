//! How `agrivln misalign` ranks its cases, measured on a ranking corpus
//! (crates/claim-corpus/src/rank.rs): a synthetic dataset with distractors and an MDE run on
//! it where each episode is one scenario with a known cause. The finder runs as a user runs
//! it (`agrivln misalign --format json`), and the failing STOPs caused by a misaligned claim
//! must fill the top tier and the top of the list.

use agrivln_claim_corpus::REGRESSION_SEED;
use agrivln_claim_corpus::rank::{self, Scenario};

// ---------------------------------------------------------------------------------------
// FLOORS — raise these as the ranking improves; never lower them to make a change pass.
//
// The target: every failing STOP caused by a misaligned claim in the top tier,
// precision@k >= 0.8 (k: the number of such STOPs). When the ranking corpus was added
// (seed 1, 30 episodes: 8 such STOPs) 7 of the 8 were in the top tier and ranked #1 to #7,
// precision@k 0.875; the eighth is no case at all, because the finder reads its claim's
// noun ("the frame", the greenhouse's) as the picture's and checks no object — a miss of
// claim reading, not of the ranking, which puts every one of those it flagged in the top
// tier. Seeds 2 to 4 score 8 of 8 and precision@k 1.0.
const MIN_TOP_TIER_RECALL: f64 = 0.875;
const MIN_FLAGGED_IN_TOP_TIER: f64 = 1.0;
const MIN_PRECISION_AT_K: f64 = 0.875;
// ---------------------------------------------------------------------------------------

/// Episodes of the regression draw: every scenario at least twice, and few claim frames
/// to render.
const EPISODES: usize = 30;

#[test]
fn failing_stops_after_a_misaligned_claim_rank_first() {
    // Depth and label maps are cached under the test binary's own sandbox (the folder
    // tests/suite/tui_overlay_synth.rs uses too), never the developer's cache.
    let cache = crate::common::sandbox().join(".cache/agrivln-in-process");
    // SAFETY: std's environment lock orders this against the other threads' reads of it.
    unsafe { std::env::set_var("AGRIVLN_CACHE", &cache) };
    let dir = tempfile::tempdir().unwrap();
    let t = std::time::Instant::now();
    let made = rank::write(dir.path(), REGRESSION_SEED, EPISODES).unwrap();
    eprintln!(
        "ranking corpus: {} episodes written in {:.1} s",
        made.episodes.len(),
        t.elapsed().as_secs_f64()
    );
    for s in Scenario::ALL {
        let n = made.episodes.iter().filter(|p| p.scenario == s).count();
        assert!(n >= 2, "{n} episodes of {}", s.name());
    }
    let t = std::time::Instant::now();
    let out = crate::common::agrivln_in_cache(
        &[
            "misalign",
            "--dataset",
            made.dataset.to_str().unwrap(),
            "--run",
            made.run.to_str().unwrap(),
            "--format",
            "json",
            "--limit",
            "0",
            "--quiet",
        ],
        &cache,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("misalign ran in {:.1} s", t.elapsed().as_secs_f64());
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The evaluator's outcome misalign reports is the one each episode was made for.
    for c in report["cases"].as_array().unwrap() {
        let ep = c["episode"].as_str().unwrap();
        let p = made.episodes.iter().find(|p| p.episode == ep).unwrap();
        assert_eq!(c["episode_sr"].as_u64(), Some(u64::from(p.sr)), "{ep}");
    }
    let f = rank::measure(&made, &report).unwrap();
    let table = rank::render(&f);
    eprintln!("{table}");
    assert!(f.k() >= 5, "{} failing misaligned STOPs\n{table}", f.k());
    let mut low = Vec::new();
    if f.recall_top_tier() < MIN_TOP_TIER_RECALL {
        low.push(format!(
            "top-tier recall {} < {MIN_TOP_TIER_RECALL}",
            f.recall_top_tier()
        ));
    }
    if f.flagged_in_top_tier() < MIN_FLAGGED_IN_TOP_TIER {
        low.push(format!(
            "of the failing misaligned STOPs the finder flagged, {} in the top tier < {MIN_FLAGGED_IN_TOP_TIER}",
            f.flagged_in_top_tier()
        ));
    }
    if f.precision_at_k() < MIN_PRECISION_AT_K {
        low.push(format!(
            "precision@k {} < {MIN_PRECISION_AT_K}",
            f.precision_at_k()
        ));
    }
    if !f.success_in_top_tier.is_empty() {
        low.push(format!(
            "successful STOPs in the top tier: {:?}",
            f.success_in_top_tier
        ));
    }
    if !f.repeats_below() {
        low.push("a repeat STOP ranks above a failing misaligned STOP".into());
    }
    assert!(low.is_empty(), "{}\n\n{table}", low.join("\n"));
}

#[test]
fn a_seed_draws_its_own_scenarios() {
    let a = rank::scenarios(REGRESSION_SEED, EPISODES);
    assert_eq!(a, rank::scenarios(REGRESSION_SEED, EPISODES));
    assert_ne!(a, rank::scenarios(REGRESSION_SEED + 1, EPISODES));
    let n = |s: Scenario| a.iter().filter(|&&x| x == s).count();
    assert!(n(Scenario::MisalignedStop) >= EPISODES / 4, "{a:?}");
    assert!(Scenario::ALL.iter().all(|&s| n(s) >= 2), "{a:?}");
}
