//! The ranking corpus: a dataset and a run folder on disk, as a user's would be, where each
//! episode is one scenario with a known cause, and the measure of how `agrivln misalign`
//! ranks its cases on them (crates/claims/src/cases.rs: the STOP that failed an episode
//! after a mismatch first).
//!
//! The episodes are the project's synthetic episodes with distractors (what `agrivln synth
//! --distractors` writes); the run is what `agrivln run` writes for an MDE run on the exact
//! depth with the 16×9 matrix. Each step with a claim gets a thought of a phrasing family of
//! data/families.toml, drawn on that step's frame with the corpus's own labels
//! ([`generate`](super::generate)), so whether each claim is misaligned is known from the
//! label maps, not from the finder. The actions are chosen so the evaluator
//! (`agrivln_eval::score_actions`) ends each episode as its scenario says; a draw whose score
//! differs is thrown away, so the scenario labels are the generator's alone.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde_json::Value;

use super::family::{Align, Family};
use super::frames::Frame;
use super::generate;
use super::label::Thought;
use super::shuffle::shuffle;
use agrivln_core::episode::{Action, Episode, EpisodeId, Place, TimeKey};
use agrivln_core::fsio;
use agrivln_core::run::{Prediction, PredictionCore, RunManifest, StopType};
use agrivln_depth::MatrixSize;
use agrivln_eval::{EpisodeScore, Params, score_actions};
use agrivln_synth::rng::Rng;
use agrivln_synth::writer::{WriteOptions, write_episode};
use agrivln_synth::{GroundTruth, SynthEpisode, SynthSpec};

/// Episodes of the regression draw: enough for two or more of each scenario, few enough
/// that rendering their claim frames stays a matter of seconds.
pub const DEFAULT_EPISODES: usize = 30;
/// The most episodes one draw may have (the episode numbers stay small).
pub const MAX_EPISODES: usize = 600;
/// The name of the run folder under the kept folder's `runs/`.
pub const RUN_NAME: &str = "mde-matrix";
/// A failed STOP stops at least this far short of the label stop (metres): clear of the
/// 2 m success radius, so rounding of the path length cannot turn it into a success.
const FAIL_NE: f64 = 2.2;
/// Synthetic episodes drawn per episode before giving up on a scenario.
const ATTEMPTS: u64 = 8;
/// Stop keys tried per draw.
const TRIES: usize = 4;
/// Frames are written small: misalign reads the depth and the label maps, never the
/// pictures, and the ray caster's cost is per pixel.
const FRAME_SIZE: (usize, usize) = (64, 36);

/// What an episode was made to show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scenario {
    /// (a) A STOP short of the target whose thought gives the target a depth that is
    /// another object's: the failure the finder is for.
    MisalignedStop,
    /// (b) A STOP short of the target whose claims are all aligned (a misaligned claim may
    /// come earlier, on a right action).
    AlignedStop,
    /// (c) A successful STOP whose thought holds a misaligned claim.
    Success,
    /// (d) A wrong action after a misaligned claim, then a STOP short of the target with
    /// no misaligned claim, then repeat STOPs with misaligned claims.
    WrongAction,
    /// (e) Never a STOP; misaligned claims on right actions.
    NoStop,
    /// (e) No depth claim at all.
    NoClaims,
}

impl Scenario {
    pub const ALL: [Scenario; 6] = [
        Scenario::MisalignedStop,
        Scenario::AlignedStop,
        Scenario::Success,
        Scenario::WrongAction,
        Scenario::NoStop,
        Scenario::NoClaims,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Scenario::MisalignedStop => "failing STOP, misaligned claim",
            Scenario::AlignedStop => "failing STOP, aligned claim",
            Scenario::Success => "successful STOP, misaligned claim",
            Scenario::WrongAction => "wrong action after misaligned claim, repeat STOPs",
            Scenario::NoStop => "never stops",
            Scenario::NoClaims => "no claims",
        }
    }

    /// Shares of a draw, in tenths: the scenario under test a third, the rest spread.
    fn share(self) -> usize {
        match self {
            Scenario::MisalignedStop => 3,
            Scenario::AlignedStop | Scenario::Success | Scenario::WrongAction => 2,
            Scenario::NoStop | Scenario::NoClaims => 1,
        }
    }
}

/// What a step with a claim is, by the generator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Role {
    /// The STOP the evaluator's scan ended the episode at.
    DecidingStop,
    /// A STOP after the one that decided the episode.
    RepeatStop,
    /// A wrong action before the episode was decided.
    WrongAction,
    /// A right action.
    RightAction,
}

/// One step with claims.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlannedStep {
    /// The time key as written in predict.json.
    pub time: String,
    pub action: String,
    pub role: Role,
    /// The family its thought was written in.
    pub family: String,
    /// Some claim of its thought is misaligned (by the label maps).
    pub misaligned: bool,
    /// The tier the ranking rule gives its claims by the generator's labels (cases.rs's
    /// numbers); `None` when no claim is misaligned, so no case is expected.
    pub tier: Option<u8>,
}

/// One episode of the draw.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Planned {
    /// `farm_1`.
    pub episode: String,
    pub scenario: Scenario,
    /// The evaluator's success and navigation error for the run's predictions.
    pub sr: u8,
    pub ne: f64,
    /// The STOP that decided the episode, if one did.
    pub stop: Option<String>,
    pub steps: Vec<PlannedStep>,
}

/// A draw written to disk.
#[derive(Debug, Clone)]
pub struct Made {
    pub seed: u64,
    /// The dataset folder (`{root}/dataset`).
    pub dataset: PathBuf,
    /// The run folder (`{root}/runs/mde-matrix`).
    pub run: PathBuf,
    pub episodes: Vec<Planned>,
}

/// The seed's scenarios for `n` episodes: shares of [`Scenario::share`], each present once
/// there are six episodes, in an order drawn from the seed.
pub fn scenarios(seed: u64, n: usize) -> Vec<Scenario> {
    let mut out: Vec<Scenario> = Vec::with_capacity(n);
    if n >= Scenario::ALL.len() {
        out.extend(Scenario::ALL);
    }
    // The rest by largest remainder of the shares.
    let total: usize = Scenario::ALL.iter().map(|s| s.share()).sum();
    while out.len() < n {
        let next = Scenario::ALL
            .iter()
            .copied()
            .max_by(|a, b| {
                let deficit = |s: Scenario| {
                    let want = s.share() as f64 * (out.len() + 1) as f64 / total as f64;
                    want - out.iter().filter(|&&x| x == s).count() as f64
                };
                deficit(*a).total_cmp(&deficit(*b)).then(b.cmp(a))
            })
            .expect("scenarios exist");
        out.push(next);
    }
    shuffle(&mut out, &mut Rng::new(seed ^ 0x7261_6e6b));
    out
}

/// Writes the draw of `seed` with `n` episodes under `root` (`dataset/`, `runs/mde-matrix/`,
/// `scenarios.json`). The exact depth of the claim frames lands in the ground-truth cache
/// (`agrivln_synth::cache_root`), where the finder reads it again.
pub fn write(root: &Path, seed: u64, n: usize) -> Result<Made, String> {
    if n == 0 || n > MAX_EPISODES {
        return Err(format!(
            "a ranking draw has 1 to {MAX_EPISODES} episodes, not {n}"
        ));
    }
    let families = super::family::builtin()?;
    let dataset = root.join("dataset");
    let run = root.join("runs").join(RUN_NAME);
    for d in [&dataset, &run] {
        std::fs::create_dir_all(d).map_err(|e| format!("{}: {e}", d.display()))?;
    }
    let episodes: Vec<Planned> = scenarios(seed, n)
        .into_par_iter()
        .enumerate()
        .map(|(j, s)| episode(&dataset, &run, seed, j, s, &families))
        .collect::<Result<_, _>>()?;
    let mut m = RunManifest::new("mde");
    m.representation = Some("matrix".into());
    m.estimator = Some("ground-truth".into());
    m.matrix = Some(MatrixSize::DEFAULT.to_string());
    m.seed = Some(seed);
    fsio::write_json(&RunManifest::path(&run), &m, 3).map_err(|e| e.to_string())?;
    fsio::write_json(&root.join("scenarios.json"), &episodes, 2).map_err(|e| e.to_string())?;
    Ok(Made {
        seed,
        dataset,
        run,
        episodes,
    })
}

/// A seed for one episode's draws, its own stream: the other episodes keep theirs when
/// one needs another attempt.
fn stream(seed: u64, j: usize, attempt: u64) -> u64 {
    let mut h = Rng::new(seed ^ 0x005e_ed0f_7a4c).next_u64();
    for x in [j as u64, attempt] {
        h = Rng::new(h ^ x).next_u64();
    }
    h
}

/// Makes episode `j` of the draw: a synthetic episode written to the dataset, its
/// predictions written to the run, drawn again until the evaluator agrees with `scenario`.
fn episode(
    dataset: &Path,
    run: &Path,
    seed: u64,
    j: usize,
    scenario: Scenario,
    families: &[Family],
) -> Result<Planned, String> {
    let place = Place::ALL[j % Place::ALL.len()];
    let id = EpisodeId {
        place,
        num: (j / Place::ALL.len() + 1) as u32,
    };
    let dir = dataset.join(id.to_string());
    for attempt in 0..ATTEMPTS {
        let s = stream(seed, j, attempt);
        let spec = SynthSpec {
            distractors: true,
            ..SynthSpec::derive(s, place, id.num)
        };
        let ep = SynthEpisode::generate(spec)?;
        write_dataset_episode(&dir, &ep)?;
        let (episode, _) = Episode::load(id, &dir).map_err(|e| e.to_string())?;
        let gt = GroundTruth::open(&dir).map_err(|e| e.to_string())?;
        let mut rng = Rng::new(s);
        if let Some((preds, planned)) = plan(&episode, &gt, scenario, families, &mut rng)? {
            let out = run.join(id.to_string());
            std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            agrivln_core::run::dir::write_predictions(&out, &preds).map_err(|e| e.to_string())?;
            return Ok(planned);
        }
    }
    Err(format!(
        "{id}: none of {ATTEMPTS} synthetic episodes fits the scenario \"{}\"",
        scenario.name()
    ))
}

/// Writes one episode folder whole (a temporary folder renamed into place), as `agrivln
/// synth` does.
fn write_dataset_episode(dir: &Path, ep: &SynthEpisode) -> Result<(), String> {
    let tmp = fsio::temp_name(dir);
    let opts = WriteOptions {
        frame_size: FRAME_SIZE,
        ..WriteOptions::default()
    };
    write_episode(&tmp, ep, &opts, &|| {}).map_err(|e| e.to_string())?;
    fsio::replace_dir(&tmp, dir).map_err(|e| e.to_string())
}

/// The label's action at `t` as a model that follows it writes it: in a `[WAIT]` segment
/// the movement before it (the judge accepts either neighbour's).
fn follow(episode: &Episode, t: f64) -> Action {
    let segs = &episode.labels.segments;
    match episode.labels.segment_index_at(t) {
        Some(i) if segs[i].action == Action::Wait => segs[..i]
            .iter()
            .rev()
            .chain(&segs[i + 1..])
            .map(|s| s.action)
            .find(|&a| a != Action::Wait)
            .unwrap_or(Action::Forward),
        Some(i) => segs[i].action,
        None => Action::Forward,
    }
}

fn score(episode: &Episode, keys: &[TimeKey], acts: &[Action]) -> EpisodeScore {
    let predictions = keys
        .iter()
        .zip(acts)
        .map(|(k, a)| PredictionCore {
            time: k.to_string(),
            action: Some(a.as_str().to_string()),
            judge: None,
        })
        .collect();
    score_actions(episode, predictions)
}

/// The deciding STOP at step `i` with a claim as `want` says, and with chance `chance` an
/// earlier right action whose claim is as `before` says.
fn deciding_stop(
    claimed: &mut Vec<Claimed>,
    i: usize,
    want: Want,
    acts: &[Action],
    rng: &mut Rng,
    chance: f32,
    before: Want,
) {
    claimed.push(Claimed {
        index: i,
        role: Role::DecidingStop,
        want,
    });
    if rng.chance(chance)
        && let Some(j) = right_before(i, acts, rng)
    {
        claimed.push(Claimed {
            index: j,
            role: Role::RightAction,
            want: before,
        });
    }
}

/// A step among the ten before `end` whose action is no STOP.
fn right_before(end: usize, acts: &[Action], rng: &mut Rng) -> Option<usize> {
    let lo = end.saturating_sub(10);
    let c: Vec<usize> = (lo..end).filter(|&j| acts[j] != Action::Stop).collect();
    (!c.is_empty()).then(|| *rng.pick(&c))
}

/// What a claim step's thought must hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Want {
    /// A misaligned claim about the target.
    MisalignedTarget,
    /// A misaligned claim about anything.
    Misaligned,
    /// Claims, all aligned, one about the target.
    Aligned,
}

/// A step the plan gives a claim.
struct Claimed {
    index: usize,
    role: Role,
    want: Want,
}

/// Draws the actions and the claim steps of `scenario` on `episode`; `None` when this
/// episode cannot show it (too short to stop 2.2 m early, the target out of view).
fn plan(
    episode: &Episode,
    gt: &GroundTruth,
    scenario: Scenario,
    families: &[Family],
    rng: &mut Rng,
) -> Result<Option<(Vec<Prediction>, Planned)>, String> {
    let keys = episode.step_keys();
    let t_stop = episode.stop_time();
    let params = Params::default();
    let mut base: Vec<Action> = keys.iter().map(|k| follow(episode, k.seconds())).collect();
    if scenario == Scenario::NoStop {
        for a in &mut base {
            if *a == Action::Stop {
                *a = Action::Forward;
            }
        }
    }
    // The scan sees no STOP before τ/2 and none after the label stop.
    let scanned = |i: usize| {
        let t = keys[i].seconds();
        t >= params.window / 2.0 && t <= t_stop
    };
    let fails = matches!(
        scenario,
        Scenario::MisalignedStop | Scenario::AlignedStop | Scenario::WrongAction
    ) || (scenario == Scenario::NoClaims && rng.chance(0.5));
    let stops = !matches!(scenario, Scenario::NoStop);
    // Scoring is cheap and frames are not: the stops the evaluator ends as the scenario
    // says are found first, and only a few of them get frames.
    let stopped_at = |i: usize| {
        let mut acts = base.clone();
        acts[i] = Action::Stop;
        let s = score(episode, &keys, &acts);
        s.kind == StopType::ValidStop
            && s.stop_t == keys[i].seconds()
            && if fails {
                s.sr == 0 && s.ne >= FAIL_NE
            } else {
                s.sr == 1
            }
    };
    let mut candidates: Vec<usize> = (0..keys.len())
        .filter(|&i| scanned(i) && stopped_at(i))
        .collect();
    // The latest first: there the target is nearest and most likely covers cells of the
    // matrix, which a claim about it needs; a few of them in a drawn order.
    candidates.reverse();
    candidates.truncate(2 * TRIES);
    shuffle(&mut candidates, rng);
    let stop_candidates: Vec<Option<usize>> = if stops {
        candidates.into_iter().map(Some).collect()
    } else {
        vec![None]
    };
    for stop in stop_candidates.into_iter().take(TRIES) {
        let mut acts = base.clone();
        if let Some(i) = stop {
            acts[i] = Action::Stop;
        }
        let mut claimed: Vec<Claimed> = Vec::new();
        match (scenario, stop) {
            (Scenario::MisalignedStop, Some(i)) => {
                deciding_stop(
                    &mut claimed,
                    i,
                    Want::MisalignedTarget,
                    &acts,
                    rng,
                    0.5,
                    Want::Aligned,
                );
                if rng.chance(0.5) {
                    let n = rng.int(1, 2) as usize;
                    for j in (i + 1..keys.len()).take(n) {
                        acts[j] = Action::Stop;
                        claimed.push(Claimed {
                            index: j,
                            role: Role::RepeatStop,
                            want: Want::Misaligned,
                        });
                    }
                }
            }
            (Scenario::AlignedStop, Some(i)) => {
                deciding_stop(
                    &mut claimed,
                    i,
                    Want::Aligned,
                    &acts,
                    rng,
                    0.6,
                    Want::Misaligned,
                );
            }
            (Scenario::Success, Some(i)) => {
                deciding_stop(
                    &mut claimed,
                    i,
                    Want::Misaligned,
                    &acts,
                    rng,
                    0.5,
                    Want::Misaligned,
                );
            }
            (Scenario::WrongAction, Some(i)) => {
                // A wrong turn on a forward segment, a few steps before the stop.
                let c: Vec<usize> = (i.saturating_sub(12)..i.saturating_sub(1))
                    .filter(|&j| acts[j] == Action::Forward)
                    .collect();
                if c.is_empty() {
                    continue;
                }
                let w = *rng.pick(&c);
                acts[w] = *rng.pick(&[Action::LeftRotate, Action::RightRotate]);
                claimed.push(Claimed {
                    index: w,
                    role: Role::WrongAction,
                    want: Want::Misaligned,
                });
                if rng.chance(0.5) {
                    claimed.push(Claimed {
                        index: i,
                        role: Role::DecidingStop,
                        want: Want::Aligned,
                    });
                }
                let n = rng.int(1, 2) as usize;
                for j in (i + 1..keys.len()).take(n) {
                    acts[j] = Action::Stop;
                    claimed.push(Claimed {
                        index: j,
                        role: Role::RepeatStop,
                        want: Want::Misaligned,
                    });
                }
            }
            (Scenario::NoStop, _) => {
                let end = keys
                    .iter()
                    .position(|k| k.seconds() > t_stop)
                    .unwrap_or(keys.len());
                let n = rng.int(1, 2) as usize;
                // Not at the label stop itself, where the FORWARD is wrong.
                let mut c: Vec<usize> = (end.saturating_sub(12)..end)
                    .filter(|&j| follow(episode, keys[j].seconds()) != Action::Stop)
                    .collect();
                shuffle(&mut c, rng);
                for j in c.into_iter().take(n) {
                    claimed.push(Claimed {
                        index: j,
                        role: Role::RightAction,
                        want: Want::Misaligned,
                    });
                }
            }
            (Scenario::NoClaims, _) => {}
            (_, None) => unreachable!("only NoStop draws no stop"),
        }
        // The actions as the evaluator scores them: the scenario must still hold.
        let s = score(episode, &keys, &acts);
        let decided = match stop {
            Some(i) => s.kind == StopType::ValidStop && s.stop_t == keys[i].seconds(),
            None => s.kind == StopType::NoStop,
        };
        let judged_right = |j: usize| s.judges.get(j).copied().unwrap_or(false);
        let roles_hold = claimed.iter().all(|c| match c.role {
            Role::RightAction => judged_right(c.index),
            Role::WrongAction => !judged_right(c.index),
            Role::DecidingStop | Role::RepeatStop => true,
        });
        if !decided || (stop.is_some() && (s.sr == 0) != fails) || !roles_hold {
            continue;
        }
        // The thoughts, each on its own frame.
        let mut thoughts: BTreeMap<usize, (Thought, Option<u8>)> = BTreeMap::new();
        let mut ok = true;
        for c in &claimed {
            let f = frame(gt, episode.id, keys[c.index])?;
            let Some(t) = thought(&f, c.want, families, rng) else {
                ok = false;
                break;
            };
            let misaligned = t
                .claims
                .iter()
                .any(|l| !l.negation && l.truth.is_misaligned());
            let tier = misaligned.then_some(match c.role {
                Role::DecidingStop if s.sr == 0 => 0,
                Role::WrongAction => 1,
                _ => 2,
            });
            thoughts.insert(c.index, (t, tier));
        }
        if !ok {
            continue;
        }
        let mut preds = Vec::with_capacity(keys.len());
        let mut steps = Vec::new();
        for (i, (&k, &a)) in keys.iter().zip(&acts).enumerate() {
            let mut p = Prediction::new(k, Some(a.as_str()));
            let text = match thoughts.get(&i) {
                Some((t, tier)) => {
                    let c = claimed.iter().find(|c| c.index == i).expect("planned");
                    steps.push(PlannedStep {
                        time: k.to_string(),
                        action: a.as_str().to_string(),
                        role: c.role,
                        family: t.family.clone(),
                        misaligned: tier.is_some(),
                        tier: *tier,
                    });
                    format!("{} {}", t.text.trim_end(), closing(a, rng))
                }
                None => filler(a, rng).to_string(),
            };
            p.thought = Some(text);
            preds.push(p);
        }
        let planned = Planned {
            episode: episode.id.to_string(),
            scenario,
            sr: s.sr,
            ne: s.ne,
            stop: stop.map(|i| keys[i].to_string()),
            steps,
        };
        return Ok(Some((preds, planned)));
    }
    Ok(None)
}

/// The frame at `key` as the finder sees it: the matrix the prompt printed and the object
/// each cell shows (the corpus's frames are built the same way, src/frames.rs).
fn frame(gt: &GroundTruth, id: EpisodeId, key: TimeKey) -> Result<Frame, String> {
    let ep = gt.episode();
    let depth = gt.depth(key).map_err(|e| e.to_string())?;
    let labels = gt.labels(key).map_err(|e| e.to_string())?;
    crate::frames::frame_of(format!("{id}@{key}"), ep.spec.scene, key, ep, depth, labels)
}

/// A thought of some family on `frame` that holds what `want` asks, its labels checked
/// against the frame (src/check.rs); the families in an order drawn from `rng`.
fn thought(frame: &Frame, want: Want, families: &[Family], rng: &mut Rng) -> Option<Thought> {
    let mut order: Vec<&Family> = families.iter().filter(|f| !f.claims.is_empty()).collect();
    shuffle(&mut order, rng);
    let is_target = |i: u32| frame.truth.objects[i as usize].target;
    // A target too far to cover a cell can be named by no checkable claim: then the claim
    // is about another object (a distractor, the ground).
    let in_view = frame
        .truth
        .objects
        .iter()
        .zip(&frame.cells)
        .any(|(o, c)| o.target && !c.is_empty());
    for fam in order {
        let first = fam.claims.values().next().expect("claims");
        let variants: &[usize] = match (want, generate::variants(fam), first.align) {
            (Want::Aligned, 2, _) => &[0],
            (_, 2, _) => &[1],
            (Want::Aligned, _, Align::Misaligned) => continue,
            _ => &[0],
        };
        for &v in variants {
            let mut r = Rng::new(rng.next_u64());
            let Some(t) = generate::thought(frame, 0, fam, v, &mut r) else {
                continue;
            };
            let mis = |l: &super::label::ClaimLabel| !l.negation && l.truth.is_misaligned();
            let about_target = |l: &super::label::ClaimLabel| {
                l.object.as_ref().is_some_and(|o| is_target(o.index))
            };
            let fits = match want {
                Want::MisalignedTarget => t
                    .claims
                    .iter()
                    .any(|l| mis(l) && (about_target(l) || !in_view)),
                Want::Misaligned => t.claims.iter().any(mis),
                Want::Aligned => {
                    !t.claims.is_empty()
                        && !t.claims.iter().any(mis)
                        && t.claims
                            .iter()
                            .any(|l| !l.negation && (about_target(l) || !in_view))
                }
            };
            if fits && labels_hold(frame, &t) {
                return Some(t);
            }
        }
    }
    None
}

/// The corpus's own check of a thought's labels against its frame.
fn labels_hold(frame: &Frame, t: &Thought) -> bool {
    let c = super::Corpus {
        seed: 0,
        frames: vec![frame.clone()],
        families: Vec::new(),
        thoughts: vec![t.clone()],
    };
    super::check::check(&c).is_empty()
}

/// The sentence after a claim thought: what the step does, with no number, direction or
/// depth word of its own.
fn closing(a: Action, rng: &mut Rng) -> &'static str {
    let options: &'static [&'static str] = match a {
        Action::Stop => &[
            "So the target is reached and I stop.",
            "I have arrived at the destination, so the action is STOP.",
            "The goal is reached; stopping here.",
        ],
        Action::Forward => &[
            "The way is clear, so I keep walking.",
            "I continue along the path.",
            "Not there yet; moving on.",
        ],
        _ => &[
            "I turn to look for the target.",
            "The target is not where I expected, so I rotate.",
        ],
    };
    rng.pick::<&str>(options)
}

/// A thought without depth claims (most steps of a real run).
fn filler(a: Action, rng: &mut Rng) -> &'static str {
    let options: &'static [&'static str] = match a {
        Action::Stop => &[
            "I am at the destination described in the instruction, so I stop.",
            "The instruction is complete. STOP.",
        ],
        Action::Forward => &[
            "Following the instruction, I keep moving along the path toward the target.",
            "The path continues and nothing blocks it, so I go on.",
            "Subtask in progress: walking toward the target.",
        ],
        _ => &[
            "The instruction says to turn here, so I rotate.",
            "Turning as the instruction asks.",
        ],
    };
    rng.pick::<&str>(options)
}

// ---------------------------------------------------------------------------------------
// The measure.

/// The tier of a case from its name in misalign's JSON (crates/claims/src/cases.rs).
fn tier_number(name: &str) -> Option<u8> {
    Some(match name {
        "STOP that failed the episode, after mismatch" => 0,
        "wrong action after mismatch" => 1,
        "mismatch" => 2,
        "unchecked" => 3,
        "consistent" => 4,
        _ => return None,
    })
}

/// One ranked step: the cases of one step count once, at their best place.
#[derive(Debug, Clone, PartialEq)]
pub struct RankedStep {
    pub episode: String,
    pub time: String,
    pub tier: u8,
}

/// The steps of misalign's JSON report (`agrivln misalign --format json --limit 0`) in rank
/// order, each once.
pub fn ranked_steps(report: &Value) -> Result<Vec<RankedStep>, String> {
    let cases = report
        .get("cases")
        .and_then(Value::as_array)
        .ok_or("the report has no \"cases\" list")?;
    let total = report.get("cases_total").and_then(Value::as_u64);
    if total.is_some_and(|t| t as usize != cases.len()) {
        return Err(format!(
            "the report lists {} of its {} cases; run misalign with --limit 0",
            cases.len(),
            total.unwrap_or(0)
        ));
    }
    let mut out: Vec<RankedStep> = Vec::new();
    for c in cases {
        let s = |k: &str| c.get(k).and_then(Value::as_str).map(str::to_string);
        let (Some(episode), Some(time), Some(tier)) = (s("episode"), s("time"), s("tier")) else {
            return Err(format!("a case without episode, time or tier: {c}"));
        };
        let tier = tier_number(&tier).ok_or_else(|| format!("unknown tier {tier:?}"))?;
        if !out.iter().any(|r| r.episode == episode && r.time == time) {
            out.push(RankedStep {
                episode,
                time,
                tier,
            });
        }
    }
    Ok(out)
}

/// Where one (a) STOP ranks.
#[derive(Debug, Clone, PartialEq)]
pub struct Placed {
    pub episode: String,
    pub time: String,
    /// Its rank (from 1) and tier; `None` when it is no case.
    pub rank: Option<(usize, u8)>,
}

/// The figures of one draw.
#[derive(Debug, Clone)]
pub struct Figures {
    pub seed: u64,
    pub episodes: usize,
    /// Episodes per scenario.
    pub scenarios: BTreeMap<Scenario, usize>,
    /// The ranked steps (one per step with cases).
    pub ranked: usize,
    /// (a): the failing STOPs with a misaligned claim, each with its rank (from 1) and
    /// tier, `None` when it is no case at all.
    pub deciding: Vec<Placed>,
    /// How many of those are in tier 0.
    pub in_top_tier: usize,
    /// k = the number of (a) STOPs; how many of the top k steps are (a) STOPs.
    pub hits_at_k: usize,
    pub hits_at_5: usize,
    pub hits_at_10: usize,
    /// Steps in tier 0 that are no (a) STOP, with their scenario and role.
    pub intruders: Vec<(String, String, String)>,
    /// (c): successful STOPs found in tier 0.
    pub success_in_top_tier: Vec<String>,
    /// The best rank of a repeat STOP, and the worst rank of an (a) STOP.
    pub best_repeat: Option<usize>,
    pub worst_deciding: Option<usize>,
    /// Claim steps whose tier is the one the generator's labels give it, of those with a
    /// misaligned claim.
    pub tier_agreed: usize,
    pub tier_expected: usize,
}

impl Figures {
    pub fn k(&self) -> usize {
        self.deciding.len()
    }

    pub fn recall_top_tier(&self) -> f64 {
        ratio(self.in_top_tier, self.k())
    }

    /// The (a) STOPs that have a case at all (the finder flagged a claim of theirs).
    pub fn flagged(&self) -> usize {
        self.deciding.iter().filter(|d| d.rank.is_some()).count()
    }

    /// Of the (a) STOPs the finder flagged, the share in tier 0: the ranking's part alone,
    /// apart from claims the finder misses.
    pub fn flagged_in_top_tier(&self) -> f64 {
        ratio(self.in_top_tier, self.flagged())
    }

    pub fn precision_at_k(&self) -> f64 {
        ratio(self.hits_at_k, self.k())
    }

    pub fn precision_at_5(&self) -> f64 {
        ratio(self.hits_at_5, 5)
    }

    pub fn precision_at_10(&self) -> f64 {
        ratio(self.hits_at_10, 10)
    }

    /// Every repeat STOP ranks below every (a) STOP (true when there are none).
    pub fn repeats_below(&self) -> bool {
        match (self.best_repeat, self.worst_deciding) {
            (Some(r), Some(d)) => r > d,
            _ => true,
        }
    }
}

fn ratio(a: usize, b: usize) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// Grades the ranking of misalign's JSON `report` on the draw `made`.
pub fn measure(made: &Made, report: &Value) -> Result<Figures, String> {
    let ranked = ranked_steps(report)?;
    let rank_of = |ep: &str, time: &str| {
        ranked
            .iter()
            .position(|r| r.episode == ep && r.time == time)
            .map(|p| (p + 1, ranked[p].tier))
    };
    let mut scenarios = BTreeMap::new();
    let mut deciding = Vec::new();
    let mut success_in_top_tier = Vec::new();
    let mut best_repeat: Option<usize> = None;
    let (mut tier_agreed, mut tier_expected) = (0, 0);
    for p in &made.episodes {
        *scenarios.entry(p.scenario).or_insert(0) += 1;
        for st in &p.steps {
            let got = rank_of(&p.episode, &st.time);
            if st.tier.is_some() {
                tier_expected += 1;
                tier_agreed += usize::from(got.map(|g| g.1) == st.tier);
            }
            match (p.scenario, st.role) {
                (Scenario::MisalignedStop, Role::DecidingStop) => {
                    deciding.push(Placed {
                        episode: p.episode.clone(),
                        time: st.time.clone(),
                        rank: got,
                    });
                }
                (Scenario::Success, Role::DecidingStop) if got.is_some_and(|g| g.1 == 0) => {
                    success_in_top_tier.push(format!("{} {}", p.episode, st.time));
                }
                (_, Role::RepeatStop) => {
                    if let Some((r, _)) = got {
                        best_repeat = Some(best_repeat.map_or(r, |b| b.min(r)));
                    }
                }
                _ => {}
            }
        }
    }
    let is_deciding = |r: &RankedStep| {
        deciding
            .iter()
            .any(|d| d.episode == r.episode && d.time == r.time)
    };
    let hits = |k: usize| ranked.iter().take(k).filter(|r| is_deciding(r)).count();
    let intruders = ranked
        .iter()
        .filter(|r| r.tier == 0 && !is_deciding(r))
        .map(|r| {
            let p = made.episodes.iter().find(|p| p.episode == r.episode);
            let role = p
                .and_then(|p| p.steps.iter().find(|s| s.time == r.time))
                .map_or("a step without planned claims".to_string(), |s| {
                    format!("{:?}", s.role)
                });
            (
                format!("{} {}", r.episode, r.time),
                p.map_or("?", |p| p.scenario.name()).to_string(),
                role,
            )
        })
        .collect();
    let worst_deciding = deciding.iter().filter_map(|d| d.rank.map(|g| g.0)).max();
    Ok(Figures {
        seed: made.seed,
        episodes: made.episodes.len(),
        scenarios,
        ranked: ranked.len(),
        in_top_tier: deciding
            .iter()
            .filter(|d| d.rank.is_some_and(|g| g.1 == 0))
            .count(),
        hits_at_k: hits(deciding.len()),
        hits_at_5: hits(5),
        hits_at_10: hits(10),
        deciding,
        intruders,
        success_in_top_tier,
        best_repeat,
        worst_deciding,
        tier_agreed,
        tier_expected,
    })
}

/// Runs the finder on the draw as `agrivln misalign --dataset DS --run RUN --format json
/// --limit 0` does (the same library calls and report), and returns its JSON.
pub fn misalign_json(made: &Made) -> Result<Value, String> {
    let (ds, _) =
        agrivln_core::episode::Dataset::discover(&made.dataset).map_err(|e| e.to_string())?;
    let episodes: Vec<Episode> = ds
        .load_all()
        .into_iter()
        .map(|r| r.map(|(e, _)| e).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let run = agrivln_claims::finder::find_run(&episodes, &made.run, &Default::default())
        .map_err(|e| format!("{e:#}"))?;
    if let Some(e) = run.errors.first() {
        return Err(e.clone());
    }
    let text = agrivln_claims::report::render(
        &[run],
        agrivln_claims::report::Format::Json,
        Default::default(),
    );
    serde_json::from_str(&text).map_err(|e| e.to_string())
}

/// The figures as text.
pub fn render(f: &Figures) -> String {
    let pct = |x: f64| format!("{:.1}%", 100.0 * x);
    let mut s = String::new();
    let mix: Vec<String> = f
        .scenarios
        .iter()
        .map(|(k, n)| format!("{n} {}", k.name()))
        .collect();
    let _ = writeln!(
        s,
        "Ranking corpus, seed {}: {} episodes ({}); {} steps with cases.",
        f.seed,
        f.episodes,
        mix.join(", "),
        f.ranked
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "- failing STOPs with a misaligned claim in the top tier (recall): {} ({} of {})",
        pct(f.recall_top_tier()),
        f.in_top_tier,
        f.k()
    );
    let _ = writeln!(
        s,
        "- of those the finder flagged, in the top tier: {} ({} of {})",
        pct(f.flagged_in_top_tier()),
        f.in_top_tier,
        f.flagged()
    );
    let _ = writeln!(
        s,
        "- precision@k, k = {}: {} ({} of the top {} steps)",
        f.k(),
        pct(f.precision_at_k()),
        f.hits_at_k,
        f.k()
    );
    let _ = writeln!(
        s,
        "- precision@5: {}; precision@10: {}",
        pct(f.precision_at_5()),
        pct(f.precision_at_10())
    );
    let ranks: Vec<String> = f
        .deciding
        .iter()
        .map(|d| match d.rank {
            Some((r, tier)) => format!("{} {}: #{r} (tier {tier})", d.episode, d.time),
            None => format!("{} {}: no case", d.episode, d.time),
        })
        .collect();
    let _ = writeln!(s, "- where each ranks: {}", ranks.join("; "));
    let _ = writeln!(
        s,
        "- successful STOPs in the top tier: {}",
        if f.success_in_top_tier.is_empty() {
            "none".to_string()
        } else {
            f.success_in_top_tier.join(", ")
        }
    );
    let _ = writeln!(
        s,
        "- repeat STOPs below every failing STOP: {} (best repeat #{}, worst failing STOP #{})",
        if f.repeats_below() { "yes" } else { "no" },
        f.best_repeat.map_or("-".into(), |r| r.to_string()),
        f.worst_deciding.map_or("-".into(), |r| r.to_string())
    );
    let _ = writeln!(
        s,
        "- steps with a misaligned claim in the tier their labels give: {} of {}",
        f.tier_agreed, f.tier_expected
    );
    for (step, scenario, role) in &f.intruders {
        let _ = writeln!(
            s,
            "- in the top tier, no failing misaligned STOP: {step} ({scenario}, {role})"
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(time: &str, role: Role, tier: Option<u8>) -> PlannedStep {
        PlannedStep {
            time: time.into(),
            action: "[STOP]".into(),
            role,
            family: "f".into(),
            misaligned: tier.is_some(),
            tier,
        }
    }

    fn case(episode: &str, time: &str, tier: &str) -> Value {
        serde_json::json!({"episode": episode, "time": time, "tier": tier})
    }

    #[test]
    fn each_step_counts_once_and_the_top_tier_is_graded_against_the_plan() {
        let planned = |episode: &str, scenario, steps| Planned {
            episode: episode.into(),
            scenario,
            sr: 0,
            ne: 3.0,
            stop: None,
            steps,
        };
        let made = Made {
            seed: 1,
            dataset: PathBuf::new(),
            run: PathBuf::new(),
            episodes: vec![
                planned(
                    "farm_1",
                    Scenario::MisalignedStop,
                    vec![
                        step("2'0", Role::DecidingStop, Some(0)),
                        step("2'2", Role::RepeatStop, Some(2)),
                    ],
                ),
                planned(
                    "farm_2",
                    Scenario::MisalignedStop,
                    vec![step("3'0", Role::DecidingStop, Some(0))],
                ),
                planned(
                    "farm_3",
                    Scenario::Success,
                    vec![step("4'0", Role::DecidingStop, Some(2))],
                ),
            ],
        };
        let top = "STOP that failed the episode, after mismatch";
        let report = serde_json::json!({
            "cases_total": 4,
            "cases": [
                case("farm_1", "2'0", top),
                // A second claim of the same step.
                case("farm_1", "2'0", top),
                case("farm_3", "4'0", top),
                case("farm_1", "2'2", "mismatch"),
            ],
        });
        let f = measure(&made, &report).unwrap();
        assert_eq!(f.ranked, 3);
        assert_eq!(f.k(), 2);
        assert_eq!((f.in_top_tier, f.hits_at_k, f.hits_at_5), (1, 1, 1));
        assert_eq!(f.deciding[1].rank, None, "farm_2's STOP is no case");
        assert_eq!(f.success_in_top_tier, ["farm_3 4'0"]);
        assert_eq!(f.intruders.len(), 1);
        assert_eq!((f.best_repeat, f.worst_deciding), (Some(3), Some(1)));
        assert!(f.repeats_below());
        assert_eq!((f.tier_agreed, f.tier_expected), (2, 4));
        // A listing cut short by --limit cannot be graded.
        let cut = serde_json::json!({"cases_total": 9, "cases": [case("farm_1", "2'0", top)]});
        assert!(measure(&made, &cut).unwrap_err().contains("--limit 0"));
        let odd = serde_json::json!({"cases": [case("farm_1", "2'0", "worst")]});
        assert!(measure(&made, &odd).is_err());
    }

    #[test]
    fn the_scenarios_follow_their_shares() {
        let s = scenarios(7, 30);
        let n = |x: Scenario| s.iter().filter(|&&y| y == x).count();
        assert_eq!(s.len(), 30);
        assert_eq!(n(Scenario::MisalignedStop), 8);
        assert!(Scenario::ALL.iter().all(|&x| n(x) >= 2));
        assert_eq!(scenarios(7, 3).len(), 3);
    }
}
