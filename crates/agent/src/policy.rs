//! Policies: what picks the action at each step. The VLM policy (the paper's methods) and
//! the baselines `random` (seeded), `fixed` (always FORWARD), `depth-rule` (a heuristic on
//! the depth matrix) and `replay` (the actions of an earlier run).
//!
//! Each step has two halves: [`Policy::prepare`] (blocking work that does not depend on the
//! subtask states: reading and encoding the frame, depth) runs ahead on a worker thread
//! while the previous step's model call is in flight; [`Policy::decide`] then answers.

use std::future::Future;
use std::path::PathBuf;
use std::pin::Pin;
use std::sync::Arc;

use anyhow::Context;

use super::inputs::{DepthInputs, DepthUnits, frame_jpeg};
use super::prompt::{Representation, Templates};
use super::reply::{Reply, parse};
use super::subtasks::SubtaskStates;
use super::vlm::{ChatClient, Image, Message, Role, TokenSink};
use agrivln_core::episode::{Action, Episode, TimeKey};
use agrivln_core::run::{EpisodeRun, Subtask};

/// A boxed future, so policies can be trait objects.
pub type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = T> + Send + 'a>>;

/// Inputs made ahead of a step.
#[derive(Debug, Clone, Default)]
pub struct Prepared {
    /// Images to send, in order (frame, then depth map).
    pub images: Vec<Image>,
    /// The depth matrix as prompt text.
    pub(crate) matrix_text: Option<String>,
    /// The raw depth matrix (depth-rule).
    pub matrix: Option<Vec<Vec<f32>>>,
    /// A replayed decision.
    pub replay: Option<Decision>,
}

/// What one step decided.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Decision {
    /// Thought, action and state sentence.
    pub reply: Reply,
    /// The model's whole reply text (kept in predict.json as `raw_reply`).
    pub raw_reply: Option<String>,
    /// Reasoning the server sent apart from the reply.
    pub reasoning: Option<String>,
    /// Prompt tokens reported by the server.
    pub prompt_tokens: Option<u64>,
    /// Completion tokens reported by the server.
    pub completion_tokens: Option<u64>,
    /// Requests re-sent before the reply came.
    pub retries: u32,
}

impl Decision {
    /// A decision with only an action.
    pub fn action(a: Action) -> Self {
        Decision {
            reply: Reply {
                action: Some(a.as_str().to_string()),
                ..Reply::default()
            },
            ..Decision::default()
        }
    }
}

/// Everything a step may look at.
pub struct StepContext<'a> {
    /// The episode.
    pub ep: &'a Episode,
    /// This step's key.
    pub key: TimeKey,
    /// The subtask list.
    pub stl: &'a [Subtask],
    /// Subtask states before this step.
    pub states: &'a SubtaskStates,
    /// Made ahead by [`Policy::prepare`].
    pub prepared: Prepared,
    /// Where streamed tokens go.
    pub sink: Option<&'a TokenSink>,
}

/// Picks actions.
pub trait Policy: Send + Sync {
    /// Short name for logs.
    fn name(&self) -> String;
    /// True when each step is a model call (for the "calls saved" count).
    fn calls_model(&self) -> bool {
        false
    }
    /// True when the steps carry token counts worth a token.json (model calls, replays).
    fn reports_tokens(&self) -> bool {
        self.calls_model()
    }
    /// Blocking preparation for step `key`.
    fn prepare(&self, _ep: &Episode, _key: TimeKey) -> anyhow::Result<Prepared> {
        Ok(Prepared::default())
    }
    /// Decides the step.
    fn decide<'a>(&'a self, cx: StepContext<'a>) -> BoxFuture<'a, anyhow::Result<Decision>>;
    /// The model server the steps call, if any (checked once before the first episode).
    fn client(&self) -> Option<&ChatClient> {
        None
    }
}

/// Always `[FORWARD]` (the paper's Fixed baseline).
#[derive(Debug, Clone, Copy, Default)]
pub struct Fixed;

impl Policy for Fixed {
    fn name(&self) -> String {
        "fixed".into()
    }
    fn decide<'a>(&'a self, _: StepContext<'a>) -> BoxFuture<'a, anyhow::Result<Decision>> {
        Box::pin(async { Ok(Decision::action(Action::Forward)) })
    }
}

/// A uniformly random move (FORWARD, LEFT/RIGHT ROTATE, STOP): a pure function of the seed,
/// the episode and the step, so resumed, sharded and parallel runs pick the same actions.
#[derive(Debug, Clone, Copy)]
pub struct Random {
    pub seed: u64,
}

fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Random {
    /// The action at a step.
    pub fn pick(&self, ep: &Episode, key: TimeKey) -> Action {
        let mut h = splitmix(self.seed);
        for b in ep.id.to_string().bytes() {
            h = splitmix(h ^ b as u64);
        }
        h = splitmix(h ^ key.tenths() as u64);
        Action::MOVES[(h % 4) as usize]
    }
}

impl Policy for Random {
    fn name(&self) -> String {
        format!("random (seed {})", self.seed)
    }
    fn decide<'a>(&'a self, cx: StepContext<'a>) -> BoxFuture<'a, anyhow::Result<Decision>> {
        let a = self.pick(cx.ep, cx.key);
        Box::pin(async move { Ok(Decision::action(a)) })
    }
}

/// Replays the predictions (action, thought, state, raw reply, tokens) of an earlier run.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The earlier run folder.
    pub run: PathBuf,
}

impl Policy for Replay {
    fn name(&self) -> String {
        format!("replay {}", self.run.display())
    }
    fn reports_tokens(&self) -> bool {
        true
    }
    fn prepare(&self, ep: &Episode, key: TimeKey) -> anyhow::Result<Prepared> {
        let dir = self.run.join(ep.id.to_string());
        let r = EpisodeRun::load(&dir)?;
        let t = key.to_string();
        let p = r
            .predictions()
            .iter()
            .find(|p| p.time == t)
            .with_context(|| format!("{}: the replayed run has no prediction at {t}; replay a run made over the same steps", dir.display()))?;
        let tok = r
            .tokens
            .as_deref()
            .unwrap_or(&[])
            .iter()
            .find(|x| x.time == t);
        Ok(Prepared {
            replay: Some(Decision {
                reply: Reply {
                    thought: p.thought.clone(),
                    action: p.action.clone(),
                    state: p.state.clone(),
                },
                raw_reply: p
                    .extra
                    .get("raw_reply")
                    .and_then(|v| v.as_str())
                    .map(str::to_string),
                reasoning: p
                    .extra
                    .get("reasoning")
                    .and_then(|v| v.as_str())
                    .map(str::to_string),
                prompt_tokens: tok.and_then(|x| x.token_prompt),
                completion_tokens: tok.and_then(|x| x.token_completion),
                retries: 0,
            }),
            ..Prepared::default()
        })
    }
    fn decide<'a>(&'a self, cx: StepContext<'a>) -> BoxFuture<'a, anyhow::Result<Decision>> {
        Box::pin(async move { cx.prepared.replay.context("replay step was not prepared") })
    }
}

/// The `depth-rule` baseline; see [`depth_rule`].
pub struct DepthRule {
    /// Where the matrix comes from.
    pub depth: Arc<dyn DepthInputs>,
    /// Matrix size (columns, rows).
    pub size: (usize, usize),
}

/// Metres of free space straight ahead that let the robot walk on; nearer than this, it has
/// walked up to something.
pub(crate) const CLEAR_AHEAD_M: f32 = 1.5;

/// Share of the farther side's distance the centre needs, on relative depth, to walk on.
pub(crate) const CLEAR_AHEAD_RELATIVE: f32 = 0.5;

/// A deterministic heuristic on a depth matrix (rows top to bottom, columns left to right).
///
/// It looks at the band of rows from a third of the way down to the middle row (the
/// horizon of A2A's level camera: what stands at the camera's height; below the middle the
/// ground itself comes within a few metres), split into left, centre and right thirds of
/// the columns, and takes the nearest value of each:
/// - metres: centre farther than [`CLEAR_AHEAD_M`] → `[FORWARD]`, else `[STOP]` — A2A
///   walks end in front of the person or thing the instruction names, and this rule stops
///   at the first thing in its way;
/// - relative depth (disparity-like, larger = nearer) has no scale: values become `1 / v`,
///   the robot walks on when the centre is at least [`CLEAR_AHEAD_RELATIVE`] of the farther
///   side's distance, otherwise rotates towards the side whose nearest value is farther
///   (`[LEFT ROTATE]` on a tie), and never stops (arrival needs metres).
pub(crate) fn depth_rule(m: &[Vec<f32>], units: DepthUnits) -> (Action, String) {
    let rows = m.len();
    let cols = m.iter().map(Vec::len).min().unwrap_or(0);
    if rows == 0 || cols == 0 {
        return (Action::Forward, "empty depth matrix: walking on".into());
    }
    let band = &m[rows / 3..=rows / 2];
    let to_dist = |v: f32| match units {
        DepthUnits::Metres => v,
        DepthUnits::Relative if v > 0.0 => 1.0 / v,
        DepthUnits::Relative => f32::INFINITY,
    };
    let nearest = |c0: usize, c1: usize| -> f32 {
        band.iter()
            .flat_map(|r| r[c0..c1].iter().copied())
            .filter(|v| !v.is_nan())
            .map(to_dist)
            .fold(f32::INFINITY, f32::min)
    };
    let (a, b) = (cols / 3, (2 * cols).div_ceil(3));
    let l = if a > 0 { nearest(0, a) } else { f32::INFINITY };
    let c = nearest(a.min(b - 1), b);
    let r = if b < cols {
        nearest(b, cols)
    } else {
        f32::INFINITY
    };
    let why = format!("nearest in the band ahead: left {l:.2}, centre {c:.2}, right {r:.2}");
    match units {
        DepthUnits::Metres if c > CLEAR_AHEAD_M => {
            (Action::Forward, format!("{why}; the way ahead is clear"))
        }
        DepthUnits::Metres => (
            Action::Stop,
            format!("{why}; something is close ahead, so this is where the walk ends"),
        ),
        DepthUnits::Relative if c >= CLEAR_AHEAD_RELATIVE * l.max(r).min(f32::MAX) => {
            (Action::Forward, format!("{why}; the way ahead is clear"))
        }
        DepthUnits::Relative if r > l => (
            Action::RightRotate,
            format!("{why}; more room on the right"),
        ),
        DepthUnits::Relative => (Action::LeftRotate, format!("{why}; more room on the left")),
    }
}

impl Policy for DepthRule {
    fn name(&self) -> String {
        "depth-rule".into()
    }
    fn prepare(&self, ep: &Episode, key: TimeKey) -> anyhow::Result<Prepared> {
        Ok(Prepared {
            matrix: Some(self.depth.matrix(ep, key, self.size.0, self.size.1)?),
            ..Prepared::default()
        })
    }
    fn decide<'a>(&'a self, cx: StepContext<'a>) -> BoxFuture<'a, anyhow::Result<Decision>> {
        let units = self.depth.units();
        Box::pin(async move {
            let m = cx
                .prepared
                .matrix
                .context("depth-rule step was not prepared")?;
            let (a, thought) = depth_rule(&m, units);
            let mut d = Decision::action(a);
            d.reply.thought = Some(thought);
            Ok(d)
        })
    }
}

/// The paper's methods: a VLM sees the frame (and depth) and answers with tags.
pub struct Vlm {
    /// The chat client.
    pub client: ChatClient,
    /// Prompt templates.
    pub templates: Arc<Templates>,
    /// What depth the model gets.
    pub representation: Representation,
    /// Depth source.
    pub depth: Arc<dyn DepthInputs>,
    /// Matrix size (columns, rows).
    pub size: (usize, usize),
    /// Longest frame side sent.
    pub max_image_side: Option<u32>,
}

impl Vlm {
    /// The system and user messages of a step.
    pub fn messages(
        &self,
        stl: &[Subtask],
        states: &SubtaskStates,
        prepared: &Prepared,
    ) -> Vec<Message> {
        let units = self.depth.units();
        let system = self
            .templates
            .system(self.representation, self.size.0, self.size.1, units);
        let user = self.templates.user_for(
            self.representation,
            &states.merged(stl),
            prepared.matrix_text.as_deref(),
        );
        vec![
            Message {
                role: Role::System,
                text: system,
                images: Vec::new(),
            },
            Message {
                role: Role::User,
                text: user,
                images: prepared.images.clone(),
            },
        ]
    }
}

impl Policy for Vlm {
    fn name(&self) -> String {
        format!(
            "{} via {}",
            self.representation.as_str(),
            self.client.endpoint
        )
    }
    fn calls_model(&self) -> bool {
        true
    }
    fn client(&self) -> Option<&ChatClient> {
        Some(&self.client)
    }
    fn prepare(&self, ep: &Episode, key: TimeKey) -> anyhow::Result<Prepared> {
        let frame = frame_jpeg(&ep.frame_path(key), self.max_image_side)?;
        let mut images = vec![Image {
            mime: "image/jpeg",
            data: Arc::new(frame),
        }];
        if self.representation.uses_map() {
            images.push(Image {
                mime: "image/png",
                data: Arc::new(self.depth.map_png(ep, key)?),
            });
        }
        let matrix_text = if self.representation.uses_matrix() {
            Some(self.depth.matrix_text(ep, key, self.size.0, self.size.1)?)
        } else {
            None
        };
        Ok(Prepared {
            images,
            matrix_text,
            ..Prepared::default()
        })
    }
    fn decide<'a>(&'a self, cx: StepContext<'a>) -> BoxFuture<'a, anyhow::Result<Decision>> {
        Box::pin(async move {
            let messages = self.messages(cx.stl, cx.states, &cx.prepared);
            let r = self.client.chat(&messages, cx.sink).await?;
            Ok(Decision {
                reply: parse(&r.content),
                raw_reply: Some(r.content),
                reasoning: (!r.reasoning.is_empty()).then_some(r.reasoning),
                prompt_tokens: r.prompt_tokens,
                completion_tokens: r.completion_tokens,
                retries: r.retries,
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_rule_walks_stops_and_turns_on_relative_depth() {
        // Rows 0–2 (sky, canopy) and the bottom rows (the ground) are not looked at.
        let sky_and_ground = |band: &[f32]| {
            let mut rows = vec![vec![0.2; 6]; 9];
            rows[3] = band.to_vec();
            rows[4] = band.to_vec();
            for r in &mut rows[5..] {
                *r = vec![0.5; 6];
            }
            rows
        };
        let open = sky_and_ground(&[9.0; 6]);
        assert_eq!(depth_rule(&open, DepthUnits::Metres).0, Action::Forward);
        let post_ahead = sky_and_ground(&[9.0, 9.0, 1.2, 1.4, 9.0, 9.0]);
        let (a, why) = depth_rule(&post_ahead, DepthUnits::Metres);
        assert_eq!(a, Action::Stop);
        assert!(why.contains("centre 1.20"), "{why}");
        // Something close at the side only: walk on.
        let bush_left = sky_and_ground(&[0.5, 0.5, 3.0, 3.0, 9.0, 9.0]);
        assert_eq!(
            depth_rule(&bush_left, DepthUnits::Metres).0,
            Action::Forward
        );
        // Relative (larger = nearer): turn towards the room, never stop.
        let wall_right_open = sky_and_ground(&[1.0, 1.0, 2.0, 2.0, 0.1, 0.1]);
        assert_eq!(
            depth_rule(&wall_right_open, DepthUnits::Relative).0,
            Action::RightRotate
        );
        let wall_left_open = sky_and_ground(&[0.1, 0.1, 2.0, 2.0, 1.0, 1.0]);
        assert_eq!(
            depth_rule(&wall_left_open, DepthUnits::Relative).0,
            Action::LeftRotate
        );
        assert_eq!(depth_rule(&[], DepthUnits::Metres).0, Action::Forward);
    }
}
