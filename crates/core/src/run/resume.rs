//! What an episode's run folder really holds: the longest run of steps that its files agree
//! on. Resuming starts after it; a file that is missing, empty, unreadable or out of step
//! with the others is named in [`OnDisk::issue`].
//!
//! The runner writes token.json, log.json and then predict.json after every step (see
//! crates/agent/src/episode_loop.rs), so after a crash log.json may hold one entry more than
//! predict.json + 1 and token.json one more than predict.json: that is not an issue.

use std::path::Path;

use super::dir::read_optional;
use super::{LogEntry, Prediction, Subtask, TokenEntry, names};
use crate::episode::TimeKey;

/// An episode's files, cut to the steps they agree on.
#[derive(Debug, Default)]
pub struct OnDisk {
    /// STL.json, when it reads.
    pub stl: Option<Vec<Subtask>>,
    /// The predictions that can be kept.
    pub preds: Vec<Prediction>,
    /// log.json cut to `preds.len() + 1` entries (empty when it cannot be used at all).
    pub log: Vec<LogEntry>,
    /// token.json cut to `preds.len()` entries.
    pub tokens: Vec<TokenEntry>,
    /// Entries predict.json held (0 when absent or unreadable).
    pub on_disk: usize,
    /// predict.json exists (readable or not) and is not `[]`.
    pub started: bool,
    /// How many predictions predict.json alone vouches for (well-keyed, no failed step):
    /// the reference's folders carry no per-step log, so they are judged by this.
    pub preds_ok: usize,
    /// `[STOP]`s among those.
    pub stops_ok: usize,
    /// The first inconsistency, one sentence naming the file.
    pub issue: Option<String>,
}

/// What the episode's steps are and which files the method writes.
#[derive(Debug, Clone, Copy)]
pub struct Expect<'a> {
    /// The step keys the loop makes, in order.
    pub keys: &'a [TimeKey],
    /// The method writes token.json.
    pub tokens: bool,
}

impl OnDisk {
    /// The number of steps kept.
    pub fn kept(&self) -> usize {
        self.preds.len()
    }
}

/// Reads an episode folder and keeps the steps every file agrees on.
pub fn inspect(dir: &Path, expect: Expect<'_>) -> OnDisk {
    let mut out = OnDisk::default();
    let note = |out: &mut OnDisk, s: String| {
        out.issue.get_or_insert(s);
    };
    let predict = dir.join(names::PREDICT);
    let log_path = dir.join(names::LOG);
    let stl_path = dir.join(names::STL);
    match read_optional::<Vec<Subtask>>(&stl_path) {
        Ok(s) => out.stl = s,
        Err(e) => note(&mut out, e.to_string()),
    }
    let mut preds: Vec<Prediction> = match read_optional(&predict) {
        Ok(Some(p)) => p,
        Ok(None) => {
            if log_path.exists() {
                note(
                    &mut out,
                    format!("{}: missing, though log.json is there", predict.display()),
                );
            }
            Vec::new()
        }
        Err(e) => {
            out.started = true;
            note(&mut out, e.to_string());
            Vec::new()
        }
    };
    out.on_disk = preds.len();
    out.started |= !preds.is_empty();
    let mut n = preds.len();
    for (i, p) in preds.iter().enumerate() {
        let expected = expect.keys.get(i);
        if expected.map(ToString::to_string).as_deref() != Some(p.time.as_str()) {
            note(
                &mut out,
                match expected {
                    Some(k) => format!(
                        "{}: entry {i} is at {:?}, expected {k} (steps are every 0.2 s from 0'0)",
                        predict.display(),
                        p.time
                    ),
                    None => format!(
                        "{}: entry {i} ({:?}) is past the episode's last step",
                        predict.display(),
                        p.time
                    ),
                },
            );
            n = i;
            break;
        }
    }
    // A failed step is retried, not an inconsistency.
    if let Some(i) = preds[..n]
        .iter()
        .position(|p| p.extra.contains_key("error"))
    {
        n = i;
    }
    out.preds_ok = n;
    out.stops_ok = preds[..n].iter().filter(|p| p.is_stop()).count();
    if out.stl.is_none() && n > 0 {
        note(
            &mut out,
            format!(
                "{}: missing, so the logged subtask states have no list",
                stl_path.display()
            ),
        );
        n = 0;
    }
    let subtasks = out.stl.as_ref().map_or(0, Vec::len);
    let mut log: Vec<LogEntry> = match read_optional(&log_path) {
        Ok(l) => l.unwrap_or_default(),
        Err(e) => {
            note(&mut out, e.to_string());
            n = 0;
            Vec::new()
        }
    };
    // log[0] is the state at 0'0, log[j + 1] the state after step j.
    let good_log = log
        .iter()
        .take(n + 1)
        .enumerate()
        .position(|(j, e)| {
            let at = if j == 0 {
                TimeKey::ZERO
            } else {
                expect.keys[j - 1].next_step()
            };
            e.time != at.to_string() || e.subtask_list.len() != subtasks
        })
        .unwrap_or(log.len().min(n + 1));
    if good_log < n + 1 && (n > 0 || !log.is_empty()) {
        let what = match log.get(good_log) {
            None => format!(
                "{}: has {} entries for {} predictions",
                log_path.display(),
                log.len(),
                n
            ),
            Some(e) if e.subtask_list.len() != subtasks => format!(
                "{}: entry {good_log} holds {} subtask states, STL.json has {subtasks}",
                log_path.display(),
                e.subtask_list.len()
            ),
            Some(e) => format!(
                "{}: entry {good_log} is at {:?}, out of step with predict.json",
                log_path.display(),
                e.time
            ),
        };
        note(&mut out, what);
        n = good_log.saturating_sub(1);
    }
    log.truncate(good_log.min(n + 1));
    if expect.tokens {
        let token_path = dir.join(names::TOKEN);
        let tokens: Vec<TokenEntry> = match read_optional(&token_path) {
            Ok(t) => t.unwrap_or_default(),
            Err(e) => {
                note(&mut out, e.to_string());
                Vec::new()
            }
        };
        let good = tokens
            .iter()
            .take(n)
            .enumerate()
            .position(|(i, t)| t.time != expect.keys[i].to_string())
            .unwrap_or(tokens.len().min(n));
        if good < n {
            note(
                &mut out,
                format!(
                    "{}: has {good} matching entries for {n} predictions",
                    token_path.display()
                ),
            );
            n = good;
        }
        out.tokens = tokens;
        out.tokens.truncate(n);
    }
    preds.truncate(n);
    log.truncate(n + 1);
    out.preds = preds;
    out.log = log;
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::dir::{write_log, write_predictions, write_stl, write_tokens};
    use crate::run::{StepState, SubtaskState};

    fn keys(n: usize) -> Vec<TimeKey> {
        (0..n).map(TimeKey::from_step).collect()
    }

    fn write(dir: &Path, steps: usize, log: usize, tokens: usize) {
        let k = keys(20);
        let stl: Vec<Subtask> = serde_json::from_str(r#"[{"step": 1, "subtask": "go"}]"#).unwrap();
        write_stl(dir, &stl).unwrap();
        let preds: Vec<Prediction> = k[..steps]
            .iter()
            .map(|&t| Prediction::new(t, Some("[FORWARD]")))
            .collect();
        write_predictions(dir, &preds).unwrap();
        let entry = |t: TimeKey| LogEntry {
            time: t.to_string(),
            subtask_list: vec![StepState::new(1, SubtaskState::Doing)],
            extra: Default::default(),
        };
        let mut l = vec![entry(TimeKey::ZERO)];
        l.extend(k[..log - 1].iter().map(|t| entry(t.next_step())));
        write_log(dir, &l).unwrap();
        let t: Vec<TokenEntry> = k[..tokens]
            .iter()
            .map(|t| TokenEntry {
                place: "farm".into(),
                time: t.to_string(),
                token_prompt: Some(1),
                token_completion: Some(1),
                extra: Default::default(),
            })
            .collect();
        write_tokens(dir, &t).unwrap();
    }

    #[test]
    fn consistent_files_are_kept_whole() {
        let d = tempfile::tempdir().unwrap();
        // A crash after token and log of step 5 were written: not an issue.
        write(d.path(), 5, 7, 6);
        let k = keys(20);
        let got = inspect(
            d.path(),
            Expect {
                keys: &k,
                tokens: true,
            },
        );
        assert_eq!((got.kept(), got.log.len(), got.tokens.len()), (5, 6, 5));
        assert!(got.issue.is_none(), "{:?}", got.issue);
    }

    #[test]
    fn short_or_broken_files_cut_the_steps_and_say_why() {
        let d = tempfile::tempdir().unwrap();
        let k = keys(20);
        let e = |tokens| Expect { keys: &k, tokens };
        write(d.path(), 5, 3, 5);
        let got = inspect(d.path(), e(true));
        assert_eq!((got.kept(), got.log.len()), (2, 3));
        assert!(
            got.issue
                .as_deref()
                .unwrap()
                .contains("log.json: has 3 entries for 5")
        );
        write(d.path(), 5, 6, 1);
        let got = inspect(d.path(), e(true));
        assert_eq!(got.kept(), 1);
        assert!(got.issue.as_deref().unwrap().contains("token.json"));
        // Tokens are not looked at for methods without them.
        assert_eq!(inspect(d.path(), e(false)).kept(), 5);
        std::fs::write(d.path().join(names::PREDICT), "[{").unwrap();
        let got = inspect(d.path(), e(false));
        assert!(got.started && got.kept() == 0);
        assert!(got.issue.as_deref().unwrap().contains("predict.json"));
        std::fs::remove_file(d.path().join(names::PREDICT)).unwrap();
        let got = inspect(d.path(), e(false));
        assert!(
            got.issue.as_deref().unwrap().contains("missing"),
            "{:?}",
            got.issue
        );
        write(d.path(), 5, 6, 5);
        std::fs::write(
            d.path().join(names::PREDICT),
            r#"[{"time": "0'0"}, {"time": "0'4"}]"#,
        )
        .unwrap();
        let got = inspect(d.path(), e(false));
        assert_eq!((got.kept(), got.preds_ok), (1, 1));
        assert!(got.issue.as_deref().unwrap().contains("expected 0'2"));
    }
}
