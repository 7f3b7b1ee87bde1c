//! Whether an episode needs running, decided from its files rather than from
//! run_status.json alone: a status that says finished over a predict.json that is missing,
//! empty, unreadable or out of step with log.json and token.json is not believed.

use std::path::Path;

use crate::LoopOptions;
use crate::episode_loop::verdict_fixed;
use agrivln_core::episode::Episode;
use agrivln_core::run::resume::{Expect, inspect};
use agrivln_core::run::status::{RunStatus, STATUS_FILE, Status};

/// What to do with an episode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// Nothing on disk yet.
    Fresh,
    /// Started and consistent: continue after the last step (with --resume).
    Partial,
    /// Every step is on disk and the files agree.
    Finished,
    /// The files disagree (or disagree with run_status.json).
    Repair {
        /// What is wrong, naming the file.
        why: String,
        /// The step the episode goes on from.
        from: String,
    },
}

/// Judges episode `ep`'s folder `dir`. `tokens`: the method writes token.json.
pub fn judge(dir: &Path, ep: &Episode, opts: &LoopOptions, tokens: bool) -> Verdict {
    let keys = ep.step_keys();
    let found = inspect(
        dir,
        Expect {
            keys: &keys,
            tokens,
        },
    );
    let status = match RunStatus::load(dir) {
        Ok(s) => s,
        Err(e) => {
            return Verdict::Repair {
                why: format!("{e:#}"),
                from: from_key(&keys, found.kept()),
            };
        }
    };
    let Some(status) = status else {
        // No run_status.json: a folder of the reference tools, judged by predict.json
        // alone since their log.json holds state changes only.
        if !dir.join(STATUS_FILE).exists()
            && found.on_disk > 0
            && found.preds_ok == found.on_disk
            && (found.stops_ok >= opts.max_stops || found.preds_ok >= keys.len())
        {
            return Verdict::Finished;
        }
        return match (&found.issue, found.started) {
            (_, false) => Verdict::Fresh,
            (Some(why), true) => Verdict::Repair {
                why: why.clone(),
                from: from_key(&keys, found.kept()),
            },
            (None, true) => Verdict::Partial,
        };
    };
    let kept = found.kept();
    let stops = found.preds.iter().filter(|p| p.is_stop()).count();
    let early = status.status == Status::EarlyExit || opts.early_exit;
    let complete = kept > 0
        && (stops >= opts.max_stops
            || kept >= keys.len()
            || (early && verdict_fixed(ep, &found.preds, &opts.params)));
    let agrees = kept == found.on_disk && found.issue.is_none();
    if complete && agrees {
        return Verdict::Finished;
    }
    let from = from_key(&keys, kept);
    match &found.issue {
        Some(why) => Verdict::Repair {
            why: why.clone(),
            from,
        },
        None if status.is_done() => Verdict::Repair {
            why: format!(
                "{}: holds {kept} of the episode's steps though {STATUS_FILE} says it finished",
                dir.join(agrivln_core::run::names::PREDICT).display()
            ),
            from,
        },
        None if found.started => Verdict::Partial,
        None => Verdict::Fresh,
    }
}

/// The step an episode goes on from after `kept` steps.
fn from_key(keys: &[agrivln_core::episode::TimeKey], kept: usize) -> String {
    keys.get(kept)
        .or(keys.last())
        .map_or_else(|| "0'0".to_string(), ToString::to_string)
}
