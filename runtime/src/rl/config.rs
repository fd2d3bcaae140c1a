//! Every hyperparameter of a training run in one TOML file, on top of a preset.
//!
//! A file names its preset (`preset = "paper"` or `"fast"`; the paper's when absent) and sets
//! any field of [`TrainConfig`] over it, section by section (`[ppo]`, `[curriculum]`, ...).
//! A key that does not exist or a value of the wrong type is a located error (file:line:col,
//! as for PDDL); values out of their range are refused by [`TrainConfig::validate`].
//!
//! Rationale: the file is checked against the paper's preset first, which locates every
//! error, and only then merged over the preset it names: checking the merged table instead
//! would lose the file's positions.

use std::sync::Arc;

use gasp_compiler::{Error, ErrorKind, Source, Span};
use serde::{Deserialize, Serialize};

use super::curriculum::{CurriculumError, Replay, Schedule, SizeRange};
use super::env::{EnvConfig, RewardConfig, StepLimit};
use super::ppo::PpoConfig;
use crate::graph::{GraphConfig, SpatialScale};
use crate::model::{Heads, ModelConfig};
use crate::nn::AdamConfig;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Preset {
    /// The paper's values: hidden 512, 100 iterations of 100 episodes.
    #[default]
    Paper,
    /// Small and quick, for a laptop, and scale-free: hidden 32, the scale-free spatial
    /// features and heads that read no global (they generalize from small grids to large
    /// ones, [`crate::graph::SpatialScale`], [`Heads`]), 300 iterations of 32 episodes,
    /// minibatches of 128 states, the learning rate 1e-3 decaying linearly, a looser KL stop
    /// (0.05) and a curriculum that grows after 16 successes in a row.
    Fast,
}

/// How the learning rate changes over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LrSchedule {
    /// `learning_rate` throughout (the paper).
    #[default]
    Constant,
    /// From `learning_rate` at the first iteration down linearly towards 0 at the last.
    Linear,
}

/// PPO and its optimizer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoSection {
    /// Clipping ratio (paper: 0.2).
    pub clip: f32,
    pub value_coef: f32,
    /// Entropy bonus (paper: 0.01).
    pub entropy_coef: f32,
    /// Global-norm gradient clipping; 0 turns it off.
    pub max_grad_norm: f32,
    /// Discount (paper: 0.99).
    pub gamma: f32,
    /// GAE's lambda.
    pub gae_lambda: f32,
    /// Adam's learning rate (paper: 1e-4).
    pub learning_rate: f32,
    pub lr_schedule: LrSchedule,
    /// Gradient steps an iteration at most (paper: 20).
    pub max_gradient_steps: usize,
    /// An iteration stops its gradient steps once the approximate KL exceeds this (paper:
    /// 0.01).
    pub target_kl: f32,
    /// States a gradient step's minibatch holds (paper: 200).
    pub batch: usize,
    /// Weight of the imitation term (0: the paper's PPO alone; [`super::imitation`]).
    pub imitation: f32,
    /// The imitation term labels the states of problems with at most this many reachable
    /// states; larger problems train by PPO alone.
    pub imitation_states: usize,
}

impl Default for PpoSection {
    fn default() -> PpoSection {
        let ppo = PpoConfig::default();
        PpoSection {
            clip: ppo.clip,
            value_coef: ppo.value_coef,
            entropy_coef: ppo.entropy_coef,
            max_grad_norm: ppo.max_grad_norm.unwrap_or(0.0),
            gamma: 0.99,
            gae_lambda: 0.95,
            learning_rate: 1e-4,
            lr_schedule: LrSchedule::Constant,
            max_gradient_steps: 20,
            target_kl: 0.01,
            batch: 200,
            imitation: 0.0,
            imitation_states: DEFAULT_IMITATION_STATES,
        }
    }
}

/// Problem sizes: the curriculum, or sizes uniform in the same range.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CurriculumSection {
    pub base: usize,
    pub max: usize,
    /// Successes in a row that grow the size.
    pub threshold: usize,
    /// The baseline: every episode's size uniform in `base..=max`.
    pub random_sizes: bool,
    /// The share of episodes that play a size drawn uniformly from `base` up to the size the
    /// curriculum has reached, so earlier sizes are not forgotten ([`Schedule`]).
    pub replay: f32,
}

impl Default for CurriculumSection {
    fn default() -> CurriculumSection {
        CurriculumSection {
            base: 5,
            max: 15,
            threshold: 10,
            random_sizes: false,
            replay: 0.0,
        }
    }
}

/// Greedy evaluation during training.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EvalSection {
    /// Iterations between evaluations.
    pub every: usize,
    /// Unseen problems an evaluation runs (paper: 20).
    pub problems: usize,
    /// The fixed larger size evaluated beside the current one.
    pub larger_size: usize,
}

impl Default for EvalSection {
    fn default() -> EvalSection {
        EvalSection {
            every: 5,
            problems: 20,
            larger_size: 20,
        }
    }
}

/// The network's shape (the rest of [`ModelConfig`] keeps its defaults).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelSection {
    /// Width of every latent (paper: 512).
    pub hidden: usize,
    /// GN blocks (paper: 2).
    pub blocks: usize,
    pub mlp_layers: usize,
    /// Seed of the initial weights.
    pub seed: u64,
    /// How the spatial features measure positions: `side`, the paper's division by the
    /// grid's side, or `cells`, scale-free ([`SpatialScale`]).
    pub spatial: Scale,
    /// With `cells`, the offsets and distances are capped at this many cells.
    pub horizon: u32,
    /// With `cells`, the domain's heading constants read the `step` of the agent's neighbour
    /// in their direction ([`SpatialScale::Cells`]).
    pub headings: bool,
    /// With `cells`, `step` counts the agent's moves around what its moves cannot enter,
    /// not Manhattan cells ([`SpatialScale::Cells`]).
    pub paths: bool,
    /// What the heads read besides the actions and the constants ([`Heads`]): `global`,
    /// `local`, or `auto`, local on a grid domain (whose global is a mean over its cells)
    /// and global on any other.
    pub heads: HeadsChoice,
}

/// [`ModelSection::heads`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HeadsChoice {
    #[default]
    Global,
    Local,
    Auto,
}

/// Reachable states of a problem the imitation term explores at most
/// ([`PpoSection::imitation_states`]): a 15x15 droneworld_scan problem with three targets has
/// 7,200.
pub const DEFAULT_IMITATION_STATES: usize = 100_000;

/// Keeps a curriculum's replay draws apart from the other streams of the run's seed.
const REPLAY_STREAM: u64 = 0x7265_706c_6179_0000;

/// The cells the scale-free spatial features see before they cap ([`SpatialScale::Cells`]).
pub const DEFAULT_HORIZON: u32 = 8;

/// The name of a [`SpatialScale`] in a configuration file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    #[default]
    Side,
    Cells,
}

impl ModelSection {
    /// The graph the network reads.
    pub fn graph(&self) -> GraphConfig {
        GraphConfig {
            spatial: match self.spatial {
                Scale::Side => SpatialScale::Side,
                Scale::Cells => SpatialScale::Cells {
                    horizon: self.horizon,
                    headings: self.headings,
                    paths: self.paths,
                },
            },
            ..GraphConfig::default()
        }
    }
}

impl Default for ModelSection {
    fn default() -> ModelSection {
        let m = ModelConfig::default();
        ModelSection {
            hidden: m.hidden,
            blocks: m.blocks,
            mlp_layers: m.mlp_layers,
            seed: m.seed,
            spatial: Scale::Side,
            horizon: DEFAULT_HORIZON,
            headings: true,
            paths: true,
            heads: HeadsChoice::Global,
        }
    }
}

/// What a run trains on: the domain and where its problems come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProblemsSection {
    /// The domain: a built-in one's name or a PDDL domain file.
    pub domain: String,
    /// A domain file's grid sidecar; empty for the one beside it (the domain file's path with
    /// extension `.toml`), if there is one.
    pub sidecar: String,
    /// A folder of problems ordered by size; empty for the domain's generator.
    pub folder: String,
    /// Fraction of a generated grid's cells that are obstacles.
    pub obstacles: f64,
    /// The number of targets of a droneworld_scan problem is drawn uniformly from
    /// `min_targets..=max_targets`.
    pub min_targets: usize,
    pub max_targets: usize,
}

impl Default for ProblemsSection {
    fn default() -> ProblemsSection {
        ProblemsSection {
            domain: "droneworld_simple".into(),
            sidecar: String::new(),
            folder: String::new(),
            obstacles: 0.1,
            min_targets: 1,
            max_targets: 1,
        }
    }
}

/// A whole training run's configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    pub preset: Preset,
    pub seed: u64,
    pub iterations: usize,
    /// Episodes an iteration (paper: 100).
    pub episodes: usize,
    /// Iterations between checkpoints.
    pub checkpoint_every: usize,
    pub problems: ProblemsSection,
    pub model: ModelSection,
    pub ppo: PpoSection,
    pub curriculum: CurriculumSection,
    pub rewards: RewardConfig,
    pub step_limit: StepLimit,
    pub eval: EvalSection,
}

impl Default for TrainConfig {
    fn default() -> TrainConfig {
        TrainConfig::preset(Preset::Paper)
    }
}

impl TrainConfig {
    pub fn preset(preset: Preset) -> TrainConfig {
        let paper = TrainConfig {
            preset,
            seed: 0,
            iterations: 100,
            episodes: 100,
            checkpoint_every: 10,
            problems: ProblemsSection::default(),
            model: ModelSection::default(),
            ppo: PpoSection::default(),
            curriculum: CurriculumSection::default(),
            rewards: RewardConfig::default(),
            step_limit: StepLimit::default(),
            eval: EvalSection::default(),
        };
        match preset {
            Preset::Paper => paper,
            Preset::Fast => TrainConfig {
                iterations: 300,
                episodes: 32,
                checkpoint_every: 25,
                model: ModelSection {
                    hidden: 32,
                    spatial: Scale::Cells,
                    heads: HeadsChoice::Auto,
                    ..ModelSection::default()
                },
                ppo: PpoSection {
                    learning_rate: 1e-3,
                    lr_schedule: LrSchedule::Linear,
                    target_kl: 0.05,
                    batch: 128,
                    ..PpoSection::default()
                },
                curriculum: CurriculumSection {
                    threshold: 16,
                    ..CurriculumSection::default()
                },
                eval: EvalSection {
                    every: 25,
                    ..EvalSection::default()
                },
                ..paper
            },
        }
    }

    /// The configuration of a TOML file: its preset with the file's values over it.
    pub fn parse(source: &Arc<Source>) -> Result<TrainConfig, Error> {
        let located = |e: toml::de::Error| {
            let span = e.span().unwrap_or(0..1);
            Error::new(
                ErrorKind::Malformed {
                    message: format!("invalid training configuration: {}", e.message()),
                },
                source.clone(),
                Span::new(span.start, span.end.max(span.start + 1)),
                "here",
            )
        };
        let checked: TrainConfig = toml::from_str(source.text()).map_err(located)?;
        let file: toml::Table = toml::from_str(source.text()).map_err(located)?;
        let mut merged =
            toml::Table::try_from(TrainConfig::preset(checked.preset)).map_err(|e| {
                Error::new(
                    ErrorKind::Malformed {
                        message: format!("cannot write the preset as TOML: {e}"),
                    },
                    source.clone(),
                    Span::new(0, 1),
                    "",
                )
            })?;
        merge(&mut merged, file);
        toml::Value::Table(merged).try_into().map_err(located)
    }

    /// The configuration as TOML, every field written (a run's `config.toml`), read back
    /// before it is returned: a text that would not read back as this very configuration is
    /// an error, never written.
    pub fn to_toml(&self) -> Result<String, String> {
        if let Some((key, value)) = beyond_toml(self) {
            return Err(beyond_toml_message(&key, value));
        }
        let text = toml::to_string(self)
            .map_err(|e| format!("the configuration cannot be written as TOML: {e}"))?;
        match TrainConfig::parse(&Source::new("config.toml", &text)) {
            Ok(back) if back == *self => Ok(text),
            Ok(_) => Err("the configuration written as TOML reads back differently".into()),
            Err(e) => Err(format!(
                "the configuration written as TOML does not read back: {e}"
            )),
        }
    }

    /// Refuses values out of their range, naming the key.
    pub fn validate(&self) -> Result<(), String> {
        if let Some((key, value)) = beyond_toml(self) {
            return Err(beyond_toml_message(&key, value));
        }
        let positive = [
            ("iterations", self.iterations),
            ("episodes", self.episodes),
            ("checkpoint_every", self.checkpoint_every),
            ("ppo.max_gradient_steps", self.ppo.max_gradient_steps),
            ("ppo.batch", self.ppo.batch),
            ("ppo.imitation_states", self.ppo.imitation_states),
            ("eval.every", self.eval.every),
            ("eval.problems", self.eval.problems),
            ("eval.larger_size", self.eval.larger_size),
        ];
        if let Some((key, _)) = positive.iter().find(|(_, v)| *v == 0) {
            return Err(format!("{key} must be at least 1"));
        }
        if self.problems.min_targets == 0 {
            return Err("problems.min_targets must be at least 1".into());
        }
        if self.problems.min_targets > self.problems.max_targets {
            return Err(format!(
                "the target range {}..{} is inverted",
                self.problems.min_targets, self.problems.max_targets
            ));
        }
        if !(0.0..1.0).contains(&self.problems.obstacles) {
            return Err(format!(
                "problems.obstacles must be in [0, 1), got {}",
                self.problems.obstacles
            ));
        }
        let unit = [
            ("ppo.gamma", self.ppo.gamma),
            ("ppo.gae_lambda", self.ppo.gae_lambda),
            ("curriculum.replay", self.curriculum.replay),
        ];
        if let Some((key, v)) = unit.iter().find(|(_, v)| !(0.0..=1.0).contains(v)) {
            return Err(format!("{key} must be in [0, 1], got {v}"));
        }
        let strictly_positive = [
            ("ppo.clip", self.ppo.clip),
            ("ppo.learning_rate", self.ppo.learning_rate),
            ("ppo.target_kl", self.ppo.target_kl),
        ];
        if let Some((key, v)) = strictly_positive
            .iter()
            .find(|(_, v)| !(v.is_finite() && *v > 0.0))
        {
            return Err(format!("{key} must be a positive number, got {v}"));
        }
        let non_negative = [
            ("ppo.value_coef", self.ppo.value_coef),
            ("ppo.entropy_coef", self.ppo.entropy_coef),
            ("ppo.max_grad_norm", self.ppo.max_grad_norm),
            ("ppo.imitation", self.ppo.imitation),
            ("rewards.move_penalty", self.rewards.move_penalty),
            ("step_limit.per_size", self.step_limit.per_size),
        ];
        if let Some((key, v)) = non_negative
            .iter()
            .find(|(_, v)| !(v.is_finite() && *v >= 0.0))
        {
            return Err(format!("{key} must be a number of at least 0, got {v}"));
        }
        let finite = [
            ("rewards.goal", self.rewards.goal),
            ("rewards.scan_bonus", self.rewards.scan_bonus),
        ];
        if let Some((key, v)) = finite.iter().find(|(_, v)| !v.is_finite()) {
            return Err(format!("{key} must be a finite number, got {v}"));
        }
        if self.model.horizon == 0 {
            return Err("model.horizon must be at least 1 cell".into());
        }
        self.model(false).validate().map_err(|e| e.to_string())?;
        self.schedule().map_err(|e| e.to_string())?;
        Ok(())
    }

    /// The size schedule the configuration describes.
    pub fn schedule(&self) -> Result<Schedule, CurriculumError> {
        let c = &self.curriculum;
        let range = SizeRange::new(c.base, c.max)?;
        if c.random_sizes {
            Ok(Schedule::Random {
                range,
                seed: self.seed,
            })
        } else {
            let replay = Replay {
                share: c.replay,
                seed: self.seed ^ REPLAY_STREAM,
            };
            Schedule::curriculum(range, c.threshold, replay)
        }
    }

    /// The network of the run, on a grid domain if `grid`.
    pub fn model(&self, grid: bool) -> ModelConfig {
        ModelConfig {
            hidden: self.model.hidden,
            blocks: self.model.blocks,
            mlp_layers: self.model.mlp_layers,
            heads: match (self.model.heads, grid) {
                (HeadsChoice::Global, _) | (HeadsChoice::Auto, false) => Heads::Global,
                (HeadsChoice::Local, _) | (HeadsChoice::Auto, true) => Heads::Local,
            },
            seed: self.model.seed,
            ..ModelConfig::default()
        }
    }

    /// The optimizer of the run.
    pub fn adam(&self) -> AdamConfig {
        AdamConfig {
            lr: self.ppo.learning_rate,
            ..AdamConfig::default()
        }
    }

    /// The learning rate of iteration `iteration` (from 0).
    pub fn learning_rate_at(&self, iteration: u64) -> f32 {
        match self.ppo.lr_schedule {
            LrSchedule::Constant => self.ppo.learning_rate,
            LrSchedule::Linear => {
                let left = 1.0 - iteration as f64 / self.iterations.max(1) as f64;
                (f64::from(self.ppo.learning_rate) * left.max(0.0)) as f32
            }
        }
    }

    pub fn env(&self) -> EnvConfig {
        EnvConfig {
            rewards: self.rewards,
            step_limit: self.step_limit,
        }
    }
}

/// The first whole number of `config` (as `key`, with its section) that TOML cannot hold:
/// its integers are `i64`, a seed or a count is `u64` or `usize`.
fn beyond_toml(config: &TrainConfig) -> Option<(String, u64)> {
    fn find(value: &serde_json::Value, key: &str) -> Option<(String, u64)> {
        match value {
            serde_json::Value::Number(n) => n
                .as_u64()
                .filter(|&n| i64::try_from(n).is_err())
                .map(|n| (key.to_string(), n)),
            serde_json::Value::Object(fields) => fields.iter().find_map(|(k, v)| {
                let key = if key.is_empty() {
                    k.clone()
                } else {
                    format!("{key}.{k}")
                };
                find(v, &key)
            }),
            _ => None,
        }
    }
    find(&serde_json::to_value(config).ok()?, "")
}

fn beyond_toml_message(key: &str, value: u64) -> String {
    format!(
        "{key} = {value} is beyond what a run's config.toml can hold: TOML's whole numbers end \
         at {}",
        i64::MAX
    )
}

/// `over`'s values over `base`, tables merged key by key.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (key, value) in over {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<TrainConfig, Error> {
        TrainConfig::parse(&Source::new("train.toml", text))
    }

    #[test]
    fn a_file_sets_fields_over_its_preset() {
        assert_eq!(parse("").unwrap(), TrainConfig::preset(Preset::Paper));
        let c = parse("preset = \"fast\"\niterations = 3\n[ppo]\nclip = 0.3\n").unwrap();
        let fast = TrainConfig::preset(Preset::Fast);
        assert_eq!(c.iterations, 3);
        assert_eq!(c.ppo.clip, 0.3);
        assert_eq!(
            c.ppo.learning_rate, fast.ppo.learning_rate,
            "the rest of [ppo] stays"
        );
        assert_eq!(c.model.hidden, 32);
        assert_eq!(c.ppo.lr_schedule, LrSchedule::Linear);
        assert_eq!(c.episodes, fast.episodes);
        let paper = parse("[model]\nhidden = 128\n").unwrap();
        assert_eq!(paper.model.hidden, 128);
        assert_eq!(paper.model.blocks, 2);
        assert_eq!(paper.iterations, 100);
    }

    #[test]
    fn unknown_keys_and_wrong_types_are_located() {
        let check = |text: &str, line: usize, col: usize, message: &str| {
            let e = parse(text).unwrap_err();
            let loc = e.location();
            assert_eq!((loc.line, loc.col), (line, col), "{text}: {e}");
            assert!(e.to_string().contains(message), "{text}: {e}");
        };
        check(
            "iterations = 3\nepisodez = 4\n",
            2,
            1,
            "unknown field `episodez`",
        );
        check("[ppo]\nclip = \"wide\"\n", 2, 8, "invalid type: string");
        check("[curriculum]\nbase = -5\n", 2, 8, "invalid value");
        check("preset = \"slow\"\n", 1, 10, "unknown variant `slow`");
        check("[eval\nevery = 1", 1, 6, "invalid training configuration");
    }

    #[test]
    fn values_out_of_range_are_refused_with_their_key() {
        let check = |text: &str, expected: &str| {
            let c = parse(text).unwrap();
            assert_eq!(c.validate(), Err(expected.to_string()), "{text}");
        };
        check("episodes = 0", "episodes must be at least 1");
        check(
            "[model]\nhorizon = 0",
            "model.horizon must be at least 1 cell",
        );
        check("[ppo]\ngamma = 1.5", "ppo.gamma must be in [0, 1], got 1.5");
        check(
            "[curriculum]\nreplay = 1.25",
            "curriculum.replay must be in [0, 1], got 1.25",
        );
        check(
            "[ppo]\nimitation = -1.0",
            "ppo.imitation must be a number of at least 0, got -1",
        );
        check(
            "[ppo]\nimitation_states = 0",
            "ppo.imitation_states must be at least 1",
        );
        check(
            "[ppo]\nlearning_rate = 0.0",
            "ppo.learning_rate must be a positive number, got 0",
        );
        check(
            "[curriculum]\nbase = 15\nmax = 5",
            "the size range 15..5 is inverted: its base must not exceed its maximum",
        );
        check(
            "[curriculum]\nbase = 0\nmax = 3",
            "the size range 0..3 starts at 0: sizes start at 1",
        );
        assert_eq!(TrainConfig::preset(Preset::Paper).validate(), Ok(()));
        assert_eq!(TrainConfig::preset(Preset::Fast).validate(), Ok(()));
    }

    #[test]
    fn the_written_configuration_reads_back_the_same() {
        let mut c = TrainConfig::preset(Preset::Fast);
        c.seed = 9;
        c.curriculum.random_sizes = true;
        let text = c.to_toml().unwrap();
        assert_eq!(parse(&text).unwrap(), c);
        assert!(text.contains("random_sizes = true"), "{text}");
    }

    #[test]
    fn a_value_toml_cannot_hold_is_refused_naming_it() {
        let check = |set: fn(&mut TrainConfig), expected: &str| {
            let mut c = TrainConfig::preset(Preset::Fast);
            set(&mut c);
            assert_eq!(c.validate(), Err(expected.to_string()));
            assert_eq!(c.to_toml(), Err(expected.to_string()));
        };
        let end = "is beyond what a run's config.toml can hold: TOML's whole numbers end at \
                   9223372036854775807";
        check(
            |c| c.seed = 1 << 63,
            &format!("seed = 9223372036854775808 {end}"),
        );
        check(
            |c| c.iterations = usize::MAX,
            &format!("iterations = 18446744073709551615 {end}"),
        );
        check(
            |c| c.model.seed = u64::MAX,
            &format!("model.seed = 18446744073709551615 {end}"),
        );
        let mut largest = TrainConfig::preset(Preset::Fast);
        largest.seed = i64::MAX as u64;
        assert_eq!(parse(&largest.to_toml().unwrap()).unwrap(), largest);
    }
}
