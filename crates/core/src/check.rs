//! `agrivln check`: validates a dataset (docs/a2a-format.md, "Episode folders") and
//! optionally run folders ("Run folders"),
//! collecting every problem with its file and entry.

use std::collections::HashSet;
use std::path::Path;

use rayon::prelude::*;
use serde_json::Value;

use crate::episode::episode::{frame_path, step_keys};
use crate::episode::label::RawSegment;
use crate::episode::{Dataset, EpisodeDir, Info, Labels, TimeKey};
use crate::fsio::{self, FileError, FileKind};
use crate::problem::{Problem, Problems, entry};
use crate::run::dir::read_optional;
use crate::run::stl::step_number;
use crate::run::{EvaluateFile, LogEntry, Prediction, RunDir, Subtask, TokenEntry, names};

/// Options for `check`.
#[derive(Debug, Clone, Copy, Default)]
pub struct CheckOptions {
    /// Fully decode every frame instead of checking JPEG markers and size.
    pub decode_frames: bool,
}

/// What `check` found.
#[derive(Debug, Default)]
pub struct CheckReport {
    /// Every finding.
    pub problems: Problems,
    /// Episodes checked.
    pub episodes: usize,
    /// Frames checked.
    pub frames: usize,
    /// Run folders checked.
    pub runs: usize,
    /// Episode folders checked across runs.
    pub run_episodes: usize,
}

/// Frame width and height A2A uses.
pub const FRAME_SIZE: (u32, u32) = (1280, 720);

/// Checks the dataset at `root` and the given runs.
pub fn check(root: &Path, runs: &[&Path], opts: CheckOptions) -> Result<CheckReport, FileError> {
    let (dataset, found) = Dataset::survey(root)?;
    let mut report = CheckReport {
        episodes: dataset.episodes.len(),
        ..Default::default()
    };
    report.problems.extend(found);
    let per_episode: Vec<(Vec<Problem>, usize)> = dataset
        .episodes
        .par_iter()
        .map(|e| check_episode(e, opts))
        .collect();
    for (p, frames) in per_episode {
        report.problems.extend(p);
        report.frames += frames;
    }
    // A single episode folder is its own dataset root: report it once.
    if dataset.episodes.iter().all(|e| e.dir != dataset.root) {
        report.problems.extend(leftovers(&dataset.root));
    }
    for e in &dataset.episodes {
        report.problems.extend(leftovers(&e.dir));
        report.problems.extend(leftovers(&e.dir.join("frames")));
    }
    for run in runs {
        let (p, n) = check_run(&dataset, run)?;
        report.problems.extend(p);
        report.runs += 1;
        report.run_episodes += n;
    }
    Ok(report)
}

/// Checks one episode folder; returns its problems and the number of frames checked.
pub(crate) fn check_episode(e: &EpisodeDir, opts: CheckOptions) -> (Vec<Problem>, usize) {
    let mut problems = Vec::new();
    let info_path = e.dir.join("info.json");
    match fsio::read_json::<Value>(&info_path) {
        Ok(v) => problems.extend(Info::from_value(&info_path, v).1),
        Err(err) => problems.push(Problem::error(&err.path, None, err.what)),
    }
    let label_path = e.dir.join("label.json");
    let labels = match fsio::read_json::<Vec<RawSegment>>(&label_path) {
        Ok(raw) => {
            let (labels, p) = Labels::validate(&label_path, &raw);
            problems.extend(p);
            labels
        }
        Err(err) => {
            problems.push(Problem::error(&err.path, None, err.what));
            None
        }
    };
    let Some(labels) = labels else {
        return (problems, 0);
    };
    let frames_dir = e.dir.join("frames");
    if !frames_dir.is_dir() {
        let what = if std::fs::symlink_metadata(&frames_dir).is_ok() {
            "is not a folder: expected frames/frame_{a}'{b}.jpg every 0.2 s"
        } else {
            "frames folder missing: expected frames/frame_{a}'{b}.jpg every 0.2 s"
        };
        problems.push(Problem::error(&frames_dir, None, what));
        return (problems, 0);
    }
    let keys = step_keys(labels.stop_time().unwrap_or(0.0));
    let mut missing: Vec<TimeKey> = Vec::new();
    let mut checked = 0;
    let flush = |missing: &mut Vec<TimeKey>, problems: &mut Vec<Problem>| {
        if let (Some(first), Some(last)) = (missing.first(), missing.last()) {
            let what = if missing.len() == 1 {
                "frame missing (needed for every step up to the label stop + 0.4 s)".to_string()
            } else {
                format!("{} frames missing, {first} to {last}", missing.len())
            };
            problems.push(Problem::error(&frame_path(&e.dir, *first), None, what));
            missing.clear();
        }
    };
    for key in keys {
        let path = frame_path(&e.dir, key);
        // Only an absent frame is "missing": one that is there but cannot be read (a FIFO, a
        // folder, a link to a device, no permission, over the size limit) says why.
        match fsio::read_optional_bytes(&path, FileKind::Jpeg) {
            Ok(Some(bytes)) => {
                flush(&mut missing, &mut problems);
                checked += 1;
                if let Some(p) = check_frame(&path, &bytes, opts) {
                    problems.push(p);
                }
            }
            Ok(None) => missing.push(key),
            Err(err) => {
                flush(&mut missing, &mut problems);
                problems.push(Problem::error(&err.path, None, err.what));
            }
        }
    }
    flush(&mut missing, &mut problems);
    (problems, checked)
}

fn check_frame(path: &Path, bytes: &[u8], opts: CheckOptions) -> Option<Problem> {
    let header = match crate::jpeg::probe(bytes) {
        Ok(h) => h,
        Err(what) => {
            return Some(Problem::error(
                path,
                None,
                format!("unreadable frame: {what}"),
            ));
        }
    };
    if opts.decode_frames
        && let Err(what) = crate::jpeg::decode_check(bytes)
    {
        return Some(Problem::error(
            path,
            None,
            format!("unreadable frame: {what}"),
        ));
    }
    let (w, h) = (header.width as u32, header.height as u32);
    ((w, h) != FRAME_SIZE).then(|| {
        Problem::warning(
            path,
            None,
            format!(
                "frame is {w}×{h}, A2A frames are {}×{}",
                FRAME_SIZE.0, FRAME_SIZE.1
            ),
        )
    })
}

/// Checks a run folder against the dataset; returns problems and the episode count.
pub(crate) fn check_run(
    dataset: &Dataset,
    root: &Path,
) -> Result<(Vec<Problem>, usize), FileError> {
    let run = RunDir::open(root)?;
    let (ids, mut problems) = run.episodes();
    if ids.is_empty() {
        problems.push(Problem::error(
            root,
            None,
            "no episode folders: a run holds one {place}_{id} folder per episode",
        ));
    }
    let manifest = match crate::run::RunManifest::load(root) {
        Ok(Some(m)) if m.format > crate::run::manifest::FORMAT => {
            problems.push(Problem::warning(
                &crate::run::RunManifest::path(root),
                None,
                format!(
                    "format {} is newer than this agrivln knows ({}): checked as far as it can",
                    m.format,
                    crate::run::manifest::FORMAT
                ),
            ));
            Some(m)
        }
        Ok(m) => m,
        Err(e) => {
            problems.push(Problem::error(&e.path, None, e.what));
            None
        }
    };
    let per: Vec<Vec<Problem>> = ids
        .par_iter()
        .map(|&id| {
            let dir = run.episode_dir(id);
            let mut p = Vec::new();
            if dataset.find(id).is_none() {
                p.push(Problem::error(
                    &dir,
                    None,
                    format!(
                        "episode {id} is not in the dataset {}",
                        dataset.root.display()
                    ),
                ));
            }
            p.extend(check_run_episode(&dir));
            // Folders with run.json are agrivln's: one entry per step in every file.
            if manifest.is_some() || dir.join(crate::run::STATUS_FILE).exists() {
                p.extend(check_one_method(&dir));
            }
            if manifest.is_some() {
                p.extend(check_steps(&dir));
            }
            p.extend(leftovers(&dir));
            if let Some(what) = crate::run::unfinished::unfinished(&dir) {
                p.push(Problem::warning(
                    &dir,
                    None,
                    format!("unfinished: {what}; `agrivln eval` scores it as it stands"),
                ));
            }
            p
        })
        .collect();
    problems.extend(leftovers(root));
    problems.extend(per.into_iter().flatten());
    if manifest.is_some() {
        for e in &dataset.episodes {
            if !ids.contains(&e.id) {
                problems.push(Problem::warning(
                    &run.episode_dir(e.id),
                    None,
                    format!(
                        "no folder for {}: `agrivln eval` scores it as a failure; {}",
                        e.id,
                        crate::run::unfinished::NOT_STARTED
                    ),
                ));
            }
        }
    }
    problems.extend(check_methods(&run, &ids, manifest.as_ref()));
    Ok((problems, ids.len()))
}

/// The method each episode's run_status.json names agrees with run.json, or (without
/// run.json) with the other episodes': one folder holds one method's run.
fn check_methods(
    run: &RunDir,
    ids: &[crate::episode::EpisodeId],
    manifest: Option<&crate::run::RunManifest>,
) -> Vec<Problem> {
    let mut problems = Vec::new();
    let mut first: Option<(String, crate::episode::EpisodeId)> = None;
    for &id in ids {
        let path = run.episode_dir(id).join(crate::run::STATUS_FILE);
        // Read as the runner reads it, so a field of the wrong shape (a `written_by` that
        // is no list) is named as the runner would meet it, not only broken JSON.
        let method = match read_optional::<crate::run::RunStatus>(&path) {
            Ok(Some(s)) => Some(s.method),
            Ok(None) => None,
            Err(e) => {
                problems.push(Problem::error(&e.path, None, e.what));
                None
            }
        };
        let Some(method) = method else { continue };
        match (manifest, &first) {
            (Some(m), _) if m.method != method => problems.push(Problem::error(
                &path,
                None,
                format!(
                    "method {method:?}, but run.json says {:?}: the episode was run by another method; run it again into its own folder",
                    m.method
                ),
            )),
            (None, Some((m, other))) if *m != method => problems.push(Problem::error(
                &path,
                None,
                format!(
                    "method {method:?}, but {other} was run by {m:?}: one run folder holds one method's run"
                ),
            )),
            (None, None) => first = Some((method, id)),
            _ => {}
        }
    }
    problems
}

/// Model methods give every step a thought and the offline baselines none: a switch
/// between the two inside one episode means two methods wrote it (an agrivln folder
/// resumed with another --method before run.json existed).
fn check_one_method(dir: &Path) -> Option<Problem> {
    let predict_path = dir.join(names::PREDICT);
    let preds = read_optional::<Vec<Prediction>>(&predict_path).ok()??;
    let has_thought = |p: &Prediction| p.thought.as_deref().is_some_and(|t| !t.is_empty());
    let made: Vec<(usize, bool)> = preds
        .iter()
        .enumerate()
        .filter(|(_, p)| !p.extra.contains_key("error"))
        .map(|(i, p)| (i, has_thought(p)))
        .collect();
    // One lasting switch, not a reply here and there that came without its thought tag.
    let switches: Vec<usize> = (1..made.len())
        .filter(|&j| made[j - 1].1 != made[j].1)
        .collect();
    let [j] = switches[..] else { return None };
    if j < 2 || made.len() - j < 2 {
        return None;
    }
    let w = [made[j - 1], made[j]];
    Some(Problem::warning(
        &predict_path,
        entry(w[1].0),
        format!(
            "entries before this one {} a thought and this one {}: the episode looks written by two methods; run it again into its own folder",
            if w[0].1 { "carry" } else { "lack" },
            if w[1].1 { "carries one" } else { "lacks one" }
        ),
    ))
}

/// agrivln's per-step layout: predictions at 0'0, 0'2, … without gaps, log.json one entry
/// more (the state at 0'0, then after each step) and token.json one entry per step; a crash
/// may leave log.json and token.json one step ahead.
fn check_steps(dir: &Path) -> Vec<Problem> {
    let mut problems = Vec::new();
    let predict_path = dir.join(names::PREDICT);
    let Ok(Some(preds)) = read_optional::<Vec<Prediction>>(&predict_path) else {
        return problems;
    };
    let n = preds.len();
    if let Some((i, p)) = preds
        .iter()
        .enumerate()
        .find(|(i, p)| p.time != TimeKey::from_step(*i).to_string())
    {
        problems.push(Problem::warning(
            &predict_path,
            entry(i),
            format!(
                "time {} where {} was expected: steps are every 0.2 s from 0'0 without gaps (resume from an earlier step, or run the episode again)",
                p.time,
                TimeKey::from_step(i)
            ),
        ));
    }
    let log_path = dir.join(names::LOG);
    if let Ok(Some(log)) = read_optional::<Vec<LogEntry>>(&log_path) {
        if log.len() != n + 1 && log.len() != n + 2 {
            problems.push(Problem::warning(
                &log_path,
                None,
                format!(
                    "{} entries for {n} predictions, expected {}: `agrivln run --resume` runs the episode again from its last good step",
                    log.len(),
                    n + 1
                ),
            ));
        }
        let at = |j: usize| {
            if j == 0 {
                TimeKey::ZERO
            } else {
                TimeKey::from_step(j - 1).next_step()
            }
        };
        if let Some((j, e)) = log
            .iter()
            .enumerate()
            .find(|(j, e)| e.time != at(*j).to_string())
        {
            problems.push(Problem::warning(
                &log_path,
                entry(j),
                format!("time {} where {} was expected", e.time, at(j)),
            ));
        }
    }
    let token_path = dir.join(names::TOKEN);
    if let Ok(Some(tokens)) = read_optional::<Vec<TokenEntry>>(&token_path)
        && tokens.len() != n
        && tokens.len() != n + 1
    {
        problems.push(Problem::warning(
            &token_path,
            None,
            format!(
                "{} entries for {n} predictions, expected {n}: `agrivln run --resume` runs the episode again from its last good step",
                tokens.len()
            ),
        ));
    }
    problems
}

/// A warning for the temporary files dead agrivln processes left in `dir`, if any.
fn leftovers(dir: &Path) -> Option<Problem> {
    let found = fsio::stale_temps(dir);
    (!found.is_empty()).then(|| {
        Problem::warning(
            dir,
            None,
            format!(
                "{} left by interrupted agrivln processes (.*.tmp-agrivln): the next agrivln command that writes here removes them, or delete them",
                found.describe()
            ),
        )
    })
}

fn load<T: serde::de::DeserializeOwned>(path: &Path, problems: &mut Vec<Problem>) -> Option<T> {
    match read_optional::<T>(path) {
        Ok(v) => v,
        Err(e) => {
            problems.push(Problem::error(&e.path, None, e.what));
            None
        }
    }
}

fn check_time(path: &Path, i: usize, time: &str, problems: &mut Vec<Problem>) -> Option<TimeKey> {
    match time.parse::<TimeKey>() {
        Ok(k) => {
            if k.step().is_none() {
                problems.push(Problem::warning(
                    path,
                    entry(i),
                    format!("time {time} is not on the 0.2 s step grid"),
                ));
            }
            Some(k)
        }
        Err(e) => {
            problems.push(Problem::error(path, entry(i), e.to_string()));
            None
        }
    }
}

/// Checks the files of one episode's run folder.
pub(crate) fn check_run_episode(dir: &Path) -> Vec<Problem> {
    let mut problems = Vec::new();
    let predict_path = dir.join(names::PREDICT);
    match load::<Vec<Prediction>>(&predict_path, &mut problems) {
        None if !predict_path.exists() => problems.push(Problem::warning(
            &predict_path,
            None,
            "missing: the episode has no predictions and is scored as a failure",
        )),
        None => {}
        Some(preds) => {
            let mut seen = HashSet::new();
            for (i, p) in preds.iter().enumerate() {
                if let Some(k) = check_time(&predict_path, i, &p.time, &mut problems)
                    && !seen.insert(k)
                {
                    problems.push(Problem::warning(
                        &predict_path,
                        entry(i),
                        format!("second prediction at {k}: both are judged"),
                    ));
                }
                if let Some(a) = &p.action
                    && p.parsed_action().is_none()
                {
                    problems.push(Problem::warning(
                        &predict_path,
                        entry(i),
                        format!("unknown action {a:?} (kept, judged False)"),
                    ));
                }
                let judge_ok = matches!(p.judge.as_str(), Some("null" | "True" | "False"));
                if !judge_ok {
                    problems.push(Problem::warning(
                        &predict_path,
                        entry(i),
                        format!(
                            "judge is {}, expected \"null\", \"True\" or \"False\"",
                            p.judge
                        ),
                    ));
                }
            }
        }
    }
    let stl_path = dir.join(names::STL);
    let stl = load::<Vec<Subtask>>(&stl_path, &mut problems);
    match &stl {
        None if !stl_path.exists() => problems.push(Problem::warning(
            &stl_path,
            None,
            "missing: ISR counts 0 subtasks",
        )),
        None => {}
        Some(list) => {
            if list.is_empty() {
                problems.push(Problem::warning(&stl_path, None, "empty subtask list"));
            }
            for (i, s) in list.iter().enumerate() {
                if step_number(&s.step) != Some(i as u64 + 1) {
                    problems.push(Problem::warning(
                        &stl_path,
                        entry(i),
                        format!("step is {}, expected {}", s.step, i + 1),
                    ));
                }
            }
        }
    }
    let log_path = dir.join(names::LOG);
    if let Some(log) = load::<Vec<LogEntry>>(&log_path, &mut problems) {
        for (i, e) in log.iter().enumerate() {
            check_time(&log_path, i, &e.time, &mut problems);
            for s in &e.subtask_list {
                if s.parsed_state().is_none() {
                    problems.push(Problem::warning(
                        &log_path,
                        entry(i),
                        format!(
                            "subtask {} has state {}, expected pending, doing or done",
                            s.step, s.state
                        ),
                    ));
                }
            }
            if let Some(list) = &stl
                && e.subtask_list.len() != list.len()
            {
                problems.push(Problem::warning(
                    &log_path,
                    entry(i),
                    format!(
                        "{} subtask states, STL.json has {} subtasks",
                        e.subtask_list.len(),
                        list.len()
                    ),
                ));
            }
        }
    }
    let token_path = dir.join(names::TOKEN);
    if let Some(tokens) = load::<Vec<TokenEntry>>(&token_path, &mut problems) {
        for (i, t) in tokens.iter().enumerate() {
            check_time(&token_path, i, &t.time, &mut problems);
            if t.token_prompt.is_none() || t.token_completion.is_none() {
                problems.push(Problem::warning(
                    &token_path,
                    entry(i),
                    "token count is null (left out of TU)",
                ));
            }
        }
    }
    load::<EvaluateFile>(&dir.join(names::EVALUATE), &mut problems);
    problems
}
