//! The annotation session: actions, thoughts, undo, STOP confirmation, autosave, resume.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::{Value, json};

use agrivln_core::episode::{Action, Episode, TimeKey};
use agrivln_core::fsio::FileError;
use agrivln_core::run::dir::{self as rundir, EpisodeRun};
use agrivln_core::run::{LogEntry, Prediction, StepState, Subtask, SubtaskState, TokenEntry};

/// Extra field in predict.json naming who annotated a step.
pub const ANNOTATOR_FIELD: &str = "annotator";
/// Extra field in predict.json with the seconds the annotator spent on a step.
pub const WALL_TIME_FIELD: &str = "wall_time_s";

/// One annotated step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// The action entered.
    pub action: Action,
    /// The annotator's note, if any.
    pub thought: Option<String>,
    /// Seconds from showing the frame to the action.
    pub(crate) wall_time_s: f64,
}

/// What an input did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The step was recorded and saved; the next frame is shown.
    Saved,
    /// STOP was pressed: confirm with `confirm_stop` or take it back with `cancel_stop`.
    ConfirmStop,
    /// The episode is finished (STOP confirmed or its last frame annotated); the next
    /// episode is shown.
    EpisodeDone,
    /// Every episode is annotated.
    AllDone,
    /// Nothing to do (e.g. undo with no steps).
    Nothing,
}

/// An annotation session over a list of episodes, writing into one run folder.
#[derive(Debug)]
pub struct Session {
    episodes: Vec<Episode>,
    out: PathBuf,
    annotator: String,
    index: usize,
    steps: Vec<StepRecord>,
    draft_thought: Option<String>,
    confirming_stop: bool,
    shown_at: Instant,
    /// Episodes finished in this session, in order (where undo goes back to).
    finished_here: Vec<usize>,
}

/// The method run.json names for an annotation.
pub const HUMAN_METHOD: &str = "human";

impl Session {
    /// Opens a session: reads what `out` already holds for these episodes and resumes at the
    /// first episode that is not finished, after its last saved step.
    pub fn open(episodes: Vec<Episode>, out: &Path, annotator: &str) -> Result<Session, FileError> {
        let mut s = Session {
            episodes,
            out: out.to_path_buf(),
            annotator: annotator.to_string(),
            index: 0,
            steps: Vec::new(),
            draft_thought: None,
            confirming_stop: false,
            shown_at: Instant::now(),
            finished_here: Vec::new(),
        };
        s.index = s.episodes.len();
        for i in 0..s.episodes.len() {
            let steps = s.load_steps(i)?;
            if !s.finished(i, &steps) {
                s.index = i;
                s.steps = steps;
                break;
            }
        }
        s.mark_as_annotation()?;
        Ok(s)
    }

    /// Writes run.json naming the folder an annotation (method `human`), once its episodes
    /// are known to be this annotator's: `eval` then names the row, and `run` refuses to
    /// write a model's steps into it. A run.json of another method is refused.
    fn mark_as_annotation(&self) -> Result<(), FileError> {
        use agrivln_core::run::RunManifest;
        let path = RunManifest::path(&self.out);
        match RunManifest::load(&self.out)? {
            Some(m) if m.method == HUMAN_METHOD => Ok(()),
            Some(m) => Err(FileError::new(
                path,
                format!(
                    "is the run.json of a {} run, so this folder is not an annotation: choose another --out",
                    m.method
                ),
            )),
            None => {
                std::fs::create_dir_all(&self.out)
                    .map_err(|e| FileError::new(&self.out, format!("cannot be created ({e})")))?;
                agrivln_core::fsio::write_json(&path, &RunManifest::new(HUMAN_METHOD), 2)
            }
        }
    }

    fn load_steps(&self, i: usize) -> Result<Vec<StepRecord>, FileError> {
        let dir = self.episode_dir(i);
        let run = EpisodeRun::load(&dir)?;
        // A folder is continued only by the annotator who began it, and never over a
        // model's run.
        if let Some(p) = run.predictions().first() {
            match p.extra.get(ANNOTATOR_FIELD).and_then(Value::as_str) {
                Some(who) if who == self.annotator => {}
                Some(who) => {
                    return Err(FileError::new(
                        dir.join("predict.json"),
                        format!(
                            "was annotated by {who:?}, not {:?}: pass --annotator {who:?} to continue it, or choose another --out",
                            self.annotator
                        ),
                    ));
                }
                None => {
                    return Err(FileError::new(
                        dir.join("predict.json"),
                        "is not an annotation (its steps name no annotator): choose another --out",
                    ));
                }
            }
        }
        Ok(run
            .predictions()
            .iter()
            .filter_map(|p| {
                Some(StepRecord {
                    action: p.parsed_action()?,
                    thought: p.thought.clone(),
                    wall_time_s: p
                        .extra
                        .get(WALL_TIME_FIELD)
                        .and_then(Value::as_f64)
                        .unwrap_or(0.0),
                })
            })
            .collect())
    }

    fn finished(&self, i: usize, steps: &[StepRecord]) -> bool {
        steps.last().is_some_and(|s| s.action == Action::Stop)
            || steps.len() >= self.episodes[i].step_keys().len()
    }

    fn episode_dir(&self, i: usize) -> PathBuf {
        self.out.join(self.episodes[i].id.to_string())
    }

    /// The episode being annotated, `None` when all are done.
    pub fn current(&self) -> Option<&Episode> {
        self.episodes.get(self.index)
    }

    /// Index of the current episode and the number of episodes.
    pub fn progress(&self) -> (usize, usize) {
        (self.index.min(self.episodes.len()), self.episodes.len())
    }

    /// The time key of the frame on screen (the step being annotated).
    pub fn time(&self) -> TimeKey {
        TimeKey::from_step(self.steps.len())
    }

    /// Steps of the current episode so far.
    pub fn steps(&self) -> &[StepRecord] {
        &self.steps
    }

    /// The note that will go with the next action.
    pub fn draft_thought(&self) -> Option<&str> {
        self.draft_thought.as_deref()
    }

    /// True while a STOP waits for confirmation.
    pub fn confirming_stop(&self) -> bool {
        self.confirming_stop
    }

    /// The run folder written to.
    pub fn out(&self) -> &Path {
        &self.out
    }

    /// The annotator's name.
    pub fn annotator(&self) -> &str {
        &self.annotator
    }

    /// Sets (or clears, with an empty text) the note for the next action.
    pub fn set_thought(&mut self, text: &str) {
        let t = text.trim();
        self.draft_thought = (!t.is_empty()).then(|| t.to_string());
    }

    /// Enters an action for the frame on screen. STOP first asks for confirmation.
    pub fn act(&mut self, action: Action) -> Result<Outcome, FileError> {
        if self.current().is_none() {
            return Ok(Outcome::AllDone);
        }
        if action == Action::Wait {
            return Ok(Outcome::Nothing);
        }
        if action == Action::Stop {
            self.confirming_stop = true;
            return Ok(Outcome::ConfirmStop);
        }
        self.confirming_stop = false;
        self.record(action)
    }

    /// Confirms a pending STOP: records it and ends the episode.
    pub fn confirm_stop(&mut self) -> Result<Outcome, FileError> {
        if !self.confirming_stop {
            return Ok(Outcome::Nothing);
        }
        self.confirming_stop = false;
        self.record(Action::Stop)
    }

    /// Takes back a pending STOP.
    pub fn cancel_stop(&mut self) {
        self.confirming_stop = false;
    }

    fn record(&mut self, action: Action) -> Result<Outcome, FileError> {
        let wall = self.shown_at.elapsed().as_secs_f64();
        self.steps.push(StepRecord {
            action,
            thought: self.draft_thought.take(),
            wall_time_s: (wall * 1000.0).round() / 1000.0,
        });
        if let Err(e) = self.save() {
            // Not on disk, so not taken: memory and files must agree.
            self.draft_thought = self.steps.pop().and_then(|s| s.thought);
            return Err(e);
        }
        self.shown_at = Instant::now();
        if self.finished(self.index, &self.steps) {
            self.advance_episode()
        } else {
            Ok(Outcome::Saved)
        }
    }

    fn advance_episode(&mut self) -> Result<Outcome, FileError> {
        self.finished_here.push(self.index);
        self.index += 1;
        self.steps.clear();
        while self.index < self.episodes.len() {
            let steps = self.load_steps(self.index)?;
            if !self.finished(self.index, &steps) {
                self.steps = steps;
                return Ok(Outcome::EpisodeDone);
            }
            self.index += 1;
        }
        Ok(Outcome::AllDone)
    }

    /// Removes the last step (of this episode, or of the previous one when this one has none
    /// yet, reopening it) and saves.
    pub fn undo(&mut self) -> Result<Outcome, FileError> {
        self.confirming_stop = false;
        if self.steps.is_empty() {
            // Back into the episode finished last in this session (episodes finished before
            // it were skipped over), else the one before this.
            let Some(prev) = self
                .finished_here
                .last()
                .copied()
                .or_else(|| self.index.checked_sub(1))
            else {
                return Ok(Outcome::Nothing);
            };
            let steps = self.load_steps(prev)?;
            if steps.is_empty() {
                return Ok(Outcome::Nothing);
            }
            self.finished_here.pop();
            self.index = prev;
            self.steps = steps;
        }
        let Some(last) = self.steps.pop() else {
            return Ok(Outcome::Nothing);
        };
        if let Err(e) = self.save() {
            self.steps.push(last);
            return Err(e);
        }
        // A note typed for the next step is kept; else the undone step's note comes back.
        if self.draft_thought.is_none() {
            self.draft_thought = last.thought;
        }
        self.shown_at = Instant::now();
        Ok(Outcome::Saved)
    }

    /// Writes the current episode's run files (see [`Session::episode_run`]).
    fn save(&self) -> Result<(), FileError> {
        let Some(run) = self.episode_run() else {
            return Ok(());
        };
        let dir = &run.dir;
        rundir::write_stl(dir, run.stl.as_deref().unwrap_or_default())?;
        rundir::write_log(dir, run.log.as_deref().unwrap_or_default())?;
        rundir::write_tokens(dir, run.tokens.as_deref().unwrap_or_default())?;
        rundir::write_predictions(dir, run.predictions())
    }

    /// The current episode's run files as they are saved: predict.json (with the annotator
    /// and the per-step wall time as extra fields), log.json, STL.json and token.json (zero
    /// tokens). `None` when every episode is done.
    pub fn episode_run(&self) -> Option<EpisodeRun> {
        let ep = self.current()?;
        let dir = self.episode_dir(self.index);
        let preds: Vec<Prediction> = self
            .steps
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let mut p = Prediction::new(TimeKey::from_step(i), Some(s.action.as_str()));
                p.thought = s.thought.clone();
                p.extra
                    .insert(ANNOTATOR_FIELD.into(), json!(self.annotator));
                p.extra.insert(WALL_TIME_FIELD.into(), json!(s.wall_time_s));
                p
            })
            .collect();
        // One subtask, the instruction itself: doing from the first step, done at STOP.
        let stl = vec![Subtask::new(
            1,
            ep.instruction(),
            "always",
            "Stop when the destination described in the instruction is reached",
        )];
        let mut log = vec![LogEntry {
            time: TimeKey::ZERO.to_string(),
            subtask_list: vec![StepState::new(1, SubtaskState::Pending)],
            extra: Default::default(),
        }];
        for (i, s) in self.steps.iter().enumerate() {
            let state = if s.action == Action::Stop {
                SubtaskState::Done
            } else {
                SubtaskState::Doing
            };
            log.push(LogEntry {
                time: TimeKey::from_step(i + 1).to_string(),
                subtask_list: vec![StepState::new(1, state)],
                extra: Default::default(),
            });
        }
        let tokens: Vec<TokenEntry> = (0..self.steps.len())
            .map(|i| TokenEntry {
                place: ep.place().to_string(),
                time: TimeKey::from_step(i).to_string(),
                token_prompt: Some(0),
                token_completion: Some(0),
                extra: Default::default(),
            })
            .collect();
        Some(EpisodeRun {
            dir,
            stl: Some(stl),
            log: Some(log),
            predictions: Some(preds),
            tokens: Some(tokens),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrivln_core::episode::{Info, Labels, Segment};
    use agrivln_core::run::{RunDir, StopType};
    use agrivln_eval::{EvalOptions, evaluate_run};

    fn episode(name: &str, t_stop: f64) -> Episode {
        let (info, _) = Info::from_value(
            Path::new("i"),
            json!({"instruction": "go to the box", "length": t_stop * 1.3}),
        );
        Episode {
            id: name.parse().unwrap(),
            dir: name.into(),
            info,
            labels: Labels::new(vec![
                Segment {
                    action: Action::Forward,
                    start: 0.0,
                    end: t_stop,
                },
                Segment {
                    action: Action::Stop,
                    start: t_stop,
                    end: t_stop + 1.0,
                },
            ]),
        }
    }

    #[test]
    fn undo_goes_back_to_the_episode_finished_last_not_one_skipped_over() {
        let out = tempfile::tempdir().unwrap();
        let (a, b, c) = (
            episode("farm_1", 3.0),
            episode("forest_2", 3.0),
            episode("garden_3", 3.0),
        );
        // forest_2 was finished in an earlier session.
        let mut s = Session::open(vec![b.clone()], out.path(), "ana").unwrap();
        s.act(Action::Forward).unwrap();
        s.act(Action::Stop).unwrap();
        s.confirm_stop().unwrap();
        let mut s = Session::open(vec![a, b, c], out.path(), "ana").unwrap();
        assert_eq!(s.current().unwrap().id.to_string(), "farm_1");
        s.act(Action::Stop).unwrap();
        assert_eq!(s.confirm_stop().unwrap(), Outcome::EpisodeDone);
        assert_eq!(s.current().unwrap().id.to_string(), "garden_3");
        s.set_thought("typed before undo");
        s.undo().unwrap();
        assert_eq!(s.current().unwrap().id.to_string(), "farm_1");
        assert!(s.steps().is_empty());
        assert_eq!(
            s.draft_thought(),
            Some("typed before undo"),
            "a typed note is kept"
        );
        let forest = EpisodeRun::load(&out.path().join("forest_2")).unwrap();
        assert_eq!(
            forest.predictions().len(),
            2,
            "the skipped episode is untouched"
        );
    }

    #[test]
    fn annotate_undo_quit_resume_evaluate() {
        let out = tempfile::tempdir().unwrap();
        let eps = vec![episode("farm_1", 3.0), episode("garden_2", 2.0)];
        let mut s = Session::open(eps.clone(), out.path(), "ana").unwrap();
        assert_eq!(s.progress(), (0, 2));
        s.set_thought("path is clear");
        assert_eq!(s.act(Action::Forward).unwrap(), Outcome::Saved);
        assert_eq!(s.act(Action::LeftRotate).unwrap(), Outcome::Saved);
        assert_eq!(s.time().to_string(), "0'4");
        // Undo the rotation; its (empty) thought comes back as the draft.
        assert_eq!(s.undo().unwrap(), Outcome::Saved);
        assert_eq!(s.steps().len(), 1);
        for _ in 0..10 {
            s.act(Action::Forward).unwrap();
        }
        // Quit half-way: drop the session; everything is on disk.
        drop(s);
        let saved = EpisodeRun::load(&out.path().join("farm_1")).unwrap();
        assert_eq!(saved.predictions().len(), 11);
        assert_eq!(
            saved.predictions()[0].thought.as_deref(),
            Some("path is clear")
        );
        assert_eq!(saved.predictions()[0].extra[ANNOTATOR_FIELD], "ana");
        assert!(saved.predictions()[0].extra[WALL_TIME_FIELD].is_f64());
        assert_eq!(saved.tokens.as_ref().unwrap()[0].token_prompt, Some(0));

        // Resume where we stopped.
        let mut s = Session::open(eps.clone(), out.path(), "ana").unwrap();
        assert_eq!(s.current().unwrap().id.to_string(), "farm_1");
        assert_eq!(s.time().to_string(), "2'2");
        // STOP asks first; cancel, then confirm.
        assert_eq!(s.act(Action::Stop).unwrap(), Outcome::ConfirmStop);
        s.cancel_stop();
        assert_eq!(s.confirm_stop().unwrap(), Outcome::Nothing);
        s.act(Action::Forward).unwrap(); // 2'2
        s.act(Action::Forward).unwrap(); // 2'4
        s.act(Action::Stop).unwrap();
        assert_eq!(s.confirm_stop().unwrap(), Outcome::EpisodeDone); // STOP at 2'6
        assert_eq!(s.current().unwrap().id.to_string(), "garden_2");
        assert_eq!(s.progress(), (1, 2));
        // Undo on a fresh episode reopens the previous one's STOP.
        assert_eq!(s.undo().unwrap(), Outcome::Saved);
        assert_eq!(s.current().unwrap().id.to_string(), "farm_1");
        s.act(Action::Stop).unwrap();
        assert_eq!(s.confirm_stop().unwrap(), Outcome::EpisodeDone);
        // garden_2: walk to its last frame (t < 2.4 → 12 steps) without stopping.
        for i in 0..12 {
            let o = s.act(Action::Forward).unwrap();
            assert_eq!(
                o,
                if i == 11 {
                    Outcome::AllDone
                } else {
                    Outcome::Saved
                }
            );
        }
        assert!(s.current().is_none());

        // Evaluate as the Human row.
        let ev = evaluate_run(&eps, &RunDir::new(out.path()), &EvalOptions::default());
        let farm = &ev.scores[0];
        assert_eq!((farm.kind, farm.stop_t), (StopType::ValidStop, 2.6));
        // 0.4 s of 3.0 s left on a 3.9 m path: NE 0.52 → success, ISR 1/1.
        assert_eq!((farm.sr, farm.ne, farm.isr), (1, 0.52, (1, 1)));
        assert_eq!(ev.scores[1].kind, StopType::NoStop);
        // A finished set reopens as finished.
        let s = Session::open(eps, out.path(), "ana").unwrap();
        assert!(s.current().is_none());
    }
}
