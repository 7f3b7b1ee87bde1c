//! A synthetic episode from its recipe: the spec stored in info.json (`"synth"`) is all it
//! takes to rebuild the route, the scene, the instruction, every frame and every depth map.

use image::RgbImage;
use ndarray::Array2;
use serde_json::{Value, json};

use super::camera::Camera;
use super::instruction::instruction;
use super::layout::Layout;
use super::render::{render_depth, render_rgb};
use super::rng::{Rng, mix64};
use super::scene::Scene;
use super::scenes::{self, SceneText};
use super::trajectory::{Move, Trajectory, turn_ms, walk_ms};
use agrivln_core::episode::episode::step_keys;
use agrivln_core::episode::{Action, Complexity, Place, TimeKey};

/// Version of the generator. Bump it whenever output for a given spec changes, so cached
/// ground-truth depth from an older generator is never mistaken for the current one.
/// (2: the faster BVH visits shapes in another order, which changes which of two exactly
/// coincident surfaces a few pixels show. 3: the village gate stands across the path, not
/// edge-on along it; exact ties between coincident faces go to the lower object index, so
/// later changes to the tree leave pixels alone.)
pub const VERSION: u32 = 3;

/// Colour frame size (A2A).
pub const FRAME_SIZE: (usize, usize) = (1280, 720);

/// Depth map size, rows × columns: the frame resized to 640×360 (docs/a2a-format.md,
/// "Depth folders").
pub const DEPTH_SHAPE: (usize, usize) = (360, 640);

/// Seeds stay below 2⁵³ so the JSON number survives readers that parse it as a double.
const SEED_MASK: u64 = (1 << 53) - 1;

/// The recipe of one synthetic episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SynthSpec {
    /// Scene class.
    pub scene: Place,
    /// Episode seed (< 2⁵³).
    pub seed: u64,
    /// Low (FORWARD, STOP) or high (with turns) complexity.
    pub complexity: Complexity,
    /// Generator version.
    pub version: u32,
    /// Near objects at the edges of the view at the stop (`synth --distractors`).
    pub distractors: bool,
}

impl SynthSpec {
    /// The spec of episode `index` (from 1) of `scene` in a run with `seed`. Complexity
    /// alternates with scene and index, so any run of two or more episodes has both.
    pub fn derive(seed: u64, scene: Place, index: u32) -> SynthSpec {
        let scene_no = Place::ALL.iter().position(|&p| p == scene).unwrap_or(0) as u64;
        let s = mix64(seed ^ mix64(scene_no + 1) ^ mix64(u64::from(index) << 32)) & SEED_MASK;
        let complexity = if (scene_no + u64::from(index)) % 2 == 0 {
            Complexity::High
        } else {
            Complexity::Low
        };
        SynthSpec {
            scene,
            seed: s,
            complexity,
            version: VERSION,
            distractors: false,
        }
    }

    /// The `"synth"` value stored in info.json (`"distractors": true` only when set, so
    /// episodes without them keep their bytes).
    pub fn to_json(&self) -> Value {
        let mut v = json!({
            "scene": self.scene.as_str(),
            "seed": self.seed,
            "complexity": self.complexity.as_str(),
            "version": self.version,
        });
        if self.distractors {
            v["distractors"] = Value::Bool(true);
        }
        v
    }

    /// Reads the `"synth"` value; the error says which field is wrong.
    pub fn from_json(v: &Value) -> Result<SynthSpec, String> {
        let field = |k: &str| v.get(k).ok_or_else(|| format!("\"synth\" has no \"{k}\""));
        let scene = field("scene")?
            .as_str()
            .ok_or("\"synth.scene\" is not a string")?
            .parse::<Place>()?;
        let seed = field("seed")?
            .as_u64()
            .filter(|&s| s <= SEED_MASK)
            .ok_or("\"synth.seed\" is not a whole number below 2^53")?;
        let complexity = match field("complexity")?.as_str() {
            Some("low") => Complexity::Low,
            Some("high") => Complexity::High,
            _ => return Err("\"synth.complexity\" must be \"low\" or \"high\"".into()),
        };
        let version = field("version")?
            .as_u64()
            .ok_or("\"synth.version\" is not a whole number")? as u32;
        let distractors = match v.get("distractors") {
            None => false,
            Some(d) => d
                .as_bool()
                .ok_or("\"synth.distractors\" must be true or false")?,
        };
        Ok(SynthSpec {
            scene,
            seed,
            complexity,
            version,
            distractors,
        })
    }

    /// A short name for cache folders, e.g. `farm-low-s123-v2` (`-d` after it with
    /// distractors, whose frames differ).
    pub(crate) fn cache_key(&self) -> String {
        format!(
            "{}-{}-s{}-v{}{}",
            self.scene,
            self.complexity.as_str(),
            self.seed,
            self.version,
            if self.distractors { "-d" } else { "" }
        )
    }
}

/// A generated episode: route, scene and words, ready to render any frame.
#[derive(Debug, Clone)]
pub struct SynthEpisode {
    /// The recipe.
    pub spec: SynthSpec,
    /// The route.
    pub trajectory: Trajectory,
    pub scene: Scene,
    pub instruction: String,
    /// What the scene generator said about itself.
    pub text: SceneText,
    /// The near objects `--distractors` placed (none without it).
    pub distractors: Vec<super::distractors::Distractor>,
}

impl SynthEpisode {
    /// Builds the episode for `spec`. Fails only for a spec from another generator version.
    pub fn generate(spec: SynthSpec) -> Result<SynthEpisode, String> {
        SynthEpisode::check_version(&spec)?;
        let mut rng = Rng::new(spec.seed);
        let trajectory = plan(spec.scene, spec.complexity, &mut rng);
        let layout = Layout::new(&trajectory, scenes::target_ahead(spec.scene), 0.7);
        let generated = scenes::generate(spec.scene, &mut Rng::new(rng.next_u64()), &layout);
        let instruction = instruction(&generated.text, &trajectory.turns(), &mut rng);
        let (scene, distractors) = if spec.distractors {
            // Drawn from their own stream, so the rest of the episode is as without them.
            let ds = super::distractors::place(spec.seed, &trajectory);
            (super::distractors::add_to(generated.scene, &ds), ds)
        } else {
            (generated.scene, Vec::new())
        };
        Ok(SynthEpisode {
            spec,
            trajectory,
            scene,
            instruction,
            text: generated.text,
            distractors,
        })
    }

    /// Whether this generator can build `spec`: generation fails for nothing else.
    pub fn check_version(spec: &SynthSpec) -> Result<(), String> {
        if spec.version != VERSION {
            return Err(format!(
                "synthetic episode version {} cannot be rebuilt by this agrivln (generator version {VERSION}); regenerate it with `agrivln synth`",
                spec.version
            ));
        }
        Ok(())
    }

    /// The time keys that need frames: every step up to the label stop + 0.4 s.
    pub fn keys(&self) -> Vec<TimeKey> {
        step_keys(self.trajectory.stop_time())
    }

    /// The camera at time key `key`.
    pub fn camera(&self, key: TimeKey) -> Camera {
        let p = self.trajectory.pose_at(key.seconds());
        Camera::robot(p.x as f32, p.z as f32, p.yaw as f32)
    }

    /// The colour frame at `key` (`width`×`height`; A2A uses [`FRAME_SIZE`]).
    pub fn frame(&self, key: TimeKey, width: usize, height: usize) -> RgbImage {
        let grain_seed = (mix64(self.spec.seed ^ u64::from(key.tenths())) >> 32) as u32;
        render_rgb(&self.scene, &self.camera(key), width, height, grain_seed)
    }

    /// The exact depth at `key`, [`DEPTH_SHAPE`], metres along the optical axis.
    pub fn depth(&self, key: TimeKey) -> Array2<f32> {
        render_depth(&self.scene, &self.camera(key), DEPTH_SHAPE.1, DEPTH_SHAPE.0)
    }

    /// The label map at `key`, [`DEPTH_SHAPE`]: what each depth pixel shows.
    pub fn labels(&self, key: TimeKey) -> Array2<u8> {
        super::labels::render_labels(&self.scene, &self.camera(key), DEPTH_SHAPE.1, DEPTH_SHAPE.0)
    }
}

/// Plans a route: low complexity walks straight to the target; high complexity walks,
/// maybe pauses, turns in place, walks on (sometimes turning once more), then stops.
fn plan(place: Place, complexity: Complexity, rng: &mut Rng) -> Trajectory {
    let fwd = |m: f64| Move {
        action: Action::Forward,
        ms: walk_ms(m),
    };
    let (lo, hi) = scenes::turn_range(place);
    let mut moves = Vec::new();
    match complexity {
        Complexity::Low => moves.push(fwd(f64::from(rng.range(6.0, 8.5)))),
        Complexity::High => {
            moves.push(fwd(f64::from(rng.range(3.0, 4.6))));
            let turns = if rng.chance(0.25) { 2 } else { 1 };
            for k in 0..turns {
                if rng.chance(0.5) {
                    moves.push(Move {
                        action: Action::Wait,
                        ms: 400 + 100 * rng.int(0, 4),
                    });
                }
                let left = rng.chance(0.5);
                let angle = f64::from(lo as f32 + (hi - lo) as f32 * rng.f32());
                moves.push(Move {
                    action: if left {
                        Action::LeftRotate
                    } else {
                        Action::RightRotate
                    },
                    ms: turn_ms(angle),
                });
                let len = if k + 1 == turns {
                    rng.range(2.6, 4.0)
                } else {
                    rng.range(1.8, 2.6)
                };
                moves.push(fwd(f64::from(len)));
            }
        }
    }
    moves.push(Move {
        action: Action::Stop,
        ms: 600 + 100 * rng.int(0, 4),
    });
    Trajectory { moves }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_round_trip_through_json() {
        for place in Place::ALL {
            let s = SynthSpec::derive(42, place, 3);
            assert_eq!(SynthSpec::from_json(&s.to_json()).unwrap(), s);
        }
        assert!(
            SynthSpec::from_json(
                &json!({"scene": "barn", "seed": 1, "complexity": "low", "version": 1})
            )
            .is_err()
        );
    }

    #[test]
    fn a_spec_from_another_generator_version_is_refused_with_the_advice() {
        let mut spec = SynthSpec::derive(42, Place::Farm, 1);
        spec.version = VERSION - 1;
        let e = SynthEpisode::generate(spec).unwrap_err();
        assert!(
            e.contains(&format!("version {}", VERSION - 1))
                && e.contains("regenerate it with `agrivln synth`"),
            "{e}"
        );
        assert!(SynthEpisode::generate(SynthSpec::derive(42, Place::Farm, 1)).is_ok());
    }

    #[test]
    fn runs_have_both_complexities_and_labels_fit_the_route() {
        let mut seen = std::collections::HashSet::new();
        for place in Place::ALL {
            let spec = SynthSpec::derive(7, place, 1);
            seen.insert(spec.complexity);
            let mut rng = Rng::new(spec.seed);
            let tr = plan(place, spec.complexity, &mut rng);
            let labels = tr.labels();
            assert_eq!(labels.segments[0].start, 0.0);
            for w in labels.segments.windows(2) {
                assert_eq!(w[0].end, w[1].start, "contiguous");
            }
            let stop = labels.segments.last().unwrap();
            assert_eq!(stop.action, Action::Stop);
            assert!(stop.end - stop.start >= 0.6 - 1e-9);
            let count = labels.movement_count();
            match spec.complexity {
                Complexity::Low => assert_eq!(count, 2),
                Complexity::High => assert!(count >= 3),
            }
            let fwd: f64 = labels
                .segments
                .iter()
                .filter(|s| s.action == Action::Forward)
                .map(|s| s.end - s.start)
                .sum();
            assert!((fwd * 1.3 - tr.length()).abs() < 1e-3);
            // The path walked equals the length: sum the legs of the route.
            let route = tr.route();
            let walked: f64 = route
                .windows(2)
                .map(|w| ((w[1].0 - w[0].0).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt())
                .sum();
            assert!(
                (walked - tr.length()).abs() < 1e-3,
                "{walked} vs {}",
                tr.length()
            );
        }
        assert_eq!(seen.len(), 2);
    }
}
