//! The cases of a run: each claim that is not simply consistent, with its step, ranked by
//! what decided the episode. The report and `--explain` list them.

use super::finder::{EpisodeFindings, RunFindings, StepFindings};
use super::{Finding, Verdict};

/// One case: a claim that is not simply consistent, with its step.
#[derive(Debug, Clone)]
pub struct Case<'a> {
    pub run: &'a str,
    pub episode: String,
    pub step: &'a StepFindings,
    /// The claim.
    pub finding: &'a Finding,
    /// See [`Tier`].
    pub tier: u8,
    /// The episode's navigation error (metres), which orders cases within a tier.
    pub ne: f64,
    /// The episode's success.
    pub sr: u8,
    /// The thought the claim came from.
    pub text: &'a str,
}

/// Why a case ranks where it does, most telling first.
pub(crate) mod tier {
    /// The STOP that decided a failed episode (the evaluator's stop scan ended it there,
    /// SR 0), with a mismatch in its thought: the failure the finder is for.
    pub const DECIDING_STOP: u8 = 0;
    /// Another wrong action after a mismatch, before the episode was decided.
    pub const WRONG_ACTION: u8 = 1;
    /// Any other mismatch: right actions, successful episodes, steps after the episode
    /// was decided (repeat STOPs).
    pub const MISMATCH: u8 = 2;
    /// Ambiguous and unresolved claims.
    pub const UNCHECKED: u8 = 3;
    /// Consistent claims, listed with `--all`.
    pub const CONSISTENT: u8 = 4;
}

impl Case<'_> {
    /// Why the case ranks where it does.
    pub(crate) fn tier_name(&self) -> &'static str {
        match self.tier {
            tier::DECIDING_STOP => "STOP that failed the episode, after mismatch",
            tier::WRONG_ACTION => "wrong action after mismatch",
            tier::MISMATCH => "mismatch",
            tier::CONSISTENT => "consistent",
            _ => "unchecked",
        }
    }
}

/// The tier of a claim of step `st` in episode `e`.
fn tier_of(e: &EpisodeFindings, st: &StepFindings, f: &Finding) -> u8 {
    let mism = st.has_mismatch();
    if f.verdict == Verdict::Consistent {
        tier::CONSISTENT
    } else if !f.verdict.is_mismatch() {
        tier::UNCHECKED
    } else if mism && st.ended && e.sr == 0 {
        tier::DECIDING_STOP
    } else if mism && !st.right && !st.after_end && e.sr == 0 {
        tier::WRONG_ACTION
    } else {
        tier::MISMATCH
    }
}

/// The cases of every run, ranked by [`tier`]; within a tier the larger navigation error
/// first, then run, episode and time.
pub fn cases(runs: &[RunFindings]) -> Vec<Case<'_>> {
    claims(runs, false)
}

/// [`cases`], with every consistent claim after them when `all`.
pub fn claims(runs: &[RunFindings], all: bool) -> Vec<Case<'_>> {
    let mut out = Vec::new();
    for r in runs {
        for e in &r.episodes {
            for st in &e.claimed {
                for f in &st.findings {
                    if f.verdict == Verdict::Consistent && !all {
                        continue;
                    }
                    out.push(Case {
                        run: &r.name,
                        episode: e.id.to_string(),
                        step: st,
                        finding: f,
                        tier: tier_of(e, st, f),
                        ne: e.ne,
                        sr: e.sr,
                        text: &st.text,
                    });
                }
            }
        }
    }
    // Stable: dataset and time order among equals.
    out.sort_by(|a, b| a.tier.cmp(&b.tier).then(b.ne.total_cmp(&a.ne)));
    out
}

/// The objects the cited cells show, by name (synthetic episodes).
pub(crate) fn cited_objects(f: &Finding) -> Option<String> {
    f.truth
        .as_ref()
        .filter(|t| !t.cited_names.is_empty())
        .map(|t| t.cited_names.join(", "))
}

/// The claim's clause as written.
pub(crate) fn clause_text<'a>(c: &Case<'a>) -> &'a str {
    let r = &c.finding.claim.clause;
    c.text.get(r.clone()).unwrap_or("")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::finder::StopWhen;
    use agrivln_core::episode::EpisodeId;
    use agrivln_core::episode::Place;

    /// A step whose thought places 0.44 (top-left in the matrix) ahead: a region mismatch.
    fn step(time: &str, action: &str, right: bool, ended: bool, after_end: bool) -> StepFindings {
        let mut m = vec![vec![5.0; 16]; 9];
        m[0][0] = 0.44;
        let text = "The target right ahead is 0.44 m away.";
        let findings = crate::analyse(text, &m, None);
        assert!(findings[0].verdict.is_mismatch());
        StepFindings {
            time: time.into(),
            action: Some(action.into()),
            label: None,
            right,
            stop: (action == "[STOP]").then_some(StopWhen::Premature),
            ended,
            after_end,
            text: text.into(),
            findings,
        }
    }

    fn episode(num: u32, sr: u8, ne: f64, steps: Vec<StepFindings>) -> EpisodeFindings {
        EpisodeFindings {
            id: EpisodeId {
                place: Place::Farm,
                num,
            },
            steps: steps.len(),
            claimed: steps,
            synthetic: false,
            marked_steps: 0,
            sr,
            ne,
        }
    }

    #[test]
    fn the_stop_that_failed_an_episode_ranks_first_and_larger_errors_before_smaller() {
        let run = RunFindings {
            name: "r".into(),
            root: "r".into(),
            source: "test".into(),
            episodes: vec![
                // A successful stop with a mismatch: never in the top tier.
                episode(1, 1, 0.06, vec![step("3'0", "[STOP]", false, true, false)]),
                // A failed episode decided by a STOP after a mismatch, then a repeat STOP.
                episode(
                    2,
                    0,
                    1.5,
                    vec![
                        step("1'0", "[LEFT ROTATE]", false, false, false),
                        step("2'0", "[STOP]", false, true, false),
                        step("2'4", "[STOP]", false, false, true),
                    ],
                ),
                // Another failed one with a larger error.
                episode(3, 0, 4.0, vec![step("2'0", "[STOP]", false, true, false)]),
            ],
            missing: vec![],
            errors: vec![],
        };
        let runs = [run];
        let got: Vec<(String, &str, u8)> = cases(&runs)
            .iter()
            .map(|c| (c.episode.clone(), c.step.time.as_str(), c.tier))
            .collect();
        assert_eq!(
            got,
            [
                ("farm_3".to_string(), "2'0", tier::DECIDING_STOP),
                ("farm_2".to_string(), "2'0", tier::DECIDING_STOP),
                ("farm_2".to_string(), "1'0", tier::WRONG_ACTION),
                ("farm_2".to_string(), "2'4", tier::MISMATCH),
                ("farm_1".to_string(), "3'0", tier::MISMATCH),
            ]
        );
    }
}
