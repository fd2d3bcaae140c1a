//! Command-line arguments (clap derive).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use gasp_runtime::model::ModelConfig;

/// Bytes in a GiB.
pub const GIB: u64 = 1 << 30;

/// A whole number from `MIN` to `MAX`.
fn whole<const MIN: usize, const MAX: usize>(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(n) if (MIN..=MAX).contains(&n) => Ok(n),
        _ if MAX == usize::MAX => Err(format!("must be a whole number of at least {MIN}")),
        _ => Err(format!("must be a whole number from {MIN} to {MAX}")),
    }
}

const HIDDEN: usize = ModelConfig::MAX_HIDDEN;
const DEPTH: usize = ModelConfig::MAX_DEPTH;
const ANY: usize = usize::MAX;
/// The largest whole number TOML holds (its integers are `i64`): a training run's counts and
/// seed are written to its `config.toml`.
const TOML: usize = i64::MAX as usize;

/// A training run's seed: a whole number TOML holds.
fn seed(s: &str) -> Result<u64, String> {
    whole::<0, TOML>(s).map(|n| n as u64)
}

/// The most passes a learning bench repeats: each pass's time is kept for the median.
const REPEATS: usize = 1_000_000;

#[derive(Parser, Debug)]
#[command(
    name = "gasp",
    version,
    about = "Goal-Aware Sparse Planner: PDDL planning, classical and learned"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// Limits of the whole command, every phase of it (accepted before or after the subcommand).
#[derive(Args, Debug, Clone)]
pub struct LimitArgs {
    /// Stop after this many seconds in all: parsing, grounding, search, shortening and
    /// writing (`inf`: no limit).
    #[arg(
        long,
        global = true,
        value_name = "SEC",
        allow_hyphen_values = true,
        value_parser = seconds
    )]
    pub time_limit: Option<Seconds>,
    /// Memory the command may use, such as 512M or 4G (no unit: MiB; `inf`: all this process
    /// may have); default: three quarters of the least of the machine's memory, `ulimit -v`,
    /// `ulimit -d` and the control group's memory limit.
    #[arg(
        long,
        global = true,
        value_name = "SIZE",
        allow_hyphen_values = true,
        value_parser = memory
    )]
    pub max_memory: Option<Memory>,
}

impl LimitArgs {
    /// Refuses a limit given both before and after the subcommand (clap would keep the
    /// second silently): `args` are the raw command-line arguments.
    pub fn check_given_once(args: &[std::ffi::OsString]) -> Result<(), String> {
        for flag in ["--time-limit", "--max-memory"] {
            let given = args
                .iter()
                .filter_map(|a| a.to_str())
                .take_while(|&a| a != "--")
                .filter(|a| *a == flag || a.strip_prefix(flag).is_some_and(|r| r.starts_with('=')))
                .count();
            if given > 1 {
                return Err(format!(
                    "{flag} is given {given} times (before and after the subcommand?): give it once"
                ));
            }
        }
        Ok(())
    }
}

/// A validated `--time-limit` (`None`: no limit).
#[derive(Clone, Copy, Debug)]
pub struct Seconds(pub Option<std::time::Duration>);

/// A validated `--max-memory` in bytes (`None`: the machine's memory).
#[derive(Clone, Copy, Debug)]
pub struct Memory(pub Option<u64>);

fn seconds(text: &str) -> Result<Seconds, String> {
    crate::limits::parse_seconds(text).map(Seconds)
}

fn memory(text: &str) -> Result<Memory, String> {
    crate::limits::parse_memory(text).map(Memory)
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// The main job on a built-in default, no files needed: train a small policy on
    /// droneworld_simple with the size curriculum (or `--quick`: take the shipped one) and
    /// evaluate it against gbfs-ff and bfs on unseen larger grids.
    #[command(allow_negative_numbers = true)]
    Demo(DemoArgs),
    /// Solve a PDDL problem and print the plan in IPC format.
    #[command(allow_negative_numbers = true)]
    Plan(PlanArgs),
    /// Check a plan against a domain and problem; report the first failing step.
    #[command(allow_negative_numbers = true)]
    Validate(ValidateArgs),
    /// Write a droneworld problem following the project's problem conventions.
    #[command(allow_negative_numbers = true)]
    Generate(GenerateArgs),
    /// Summarize a domain (and a problem, grounded).
    #[command(allow_negative_numbers = true)]
    Inspect(InspectArgs),
    /// Benchmarks that print their figures as JSON lines.
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Print the Rust module the domain compiler generates for a domain file.
    #[command(allow_negative_numbers = true)]
    Compile(CompileArgs),
    /// Policy checkpoints: create an untrained one, or describe one and check it fits a domain.
    #[command(subcommand)]
    Model(ModelCommand),
    /// Draw the curves of training runs: one figure per metric, one curve per run.
    Plot(PlotArgs),
    /// Evaluate a trained policy (GBFS-GNN and greedy) against gbfs-ff and breadth-first
    /// search (and Fast Downward's lama-first when `fast-downward` is on PATH) on unseen
    /// generated problems: a table, CSV files and success-rate plots in the output directory.
    Eval(EvalArgs),
    /// Train a policy by PPO with the size curriculum: a run directory with the resolved
    /// config, per-iteration metrics, checkpoints and the final model. Resumable.
    #[command(allow_negative_numbers = true)]
    Train(TrainArgs),
}

/// A range of sizes or counts, `A..B` (inclusive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Range(pub usize, pub usize);

fn range(s: &str) -> Result<Range, String> {
    let expected =
        || format!("expected A..B with whole numbers A <= B (such as 5..15), found `{s}`");
    let (a, b) = s.split_once("..").ok_or_else(expected)?;
    let (a, b) = (
        a.trim().parse::<usize>().map_err(|_| expected())?,
        b.trim().parse::<usize>().map_err(|_| expected())?,
    );
    if a > b {
        return Err(format!("the range {a}..{b} is inverted: expected A <= B"));
    }
    Ok(Range(a, b))
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum PresetArg {
    Paper,
    Fast,
}

#[derive(Args, Debug)]
#[command(group = clap::ArgGroup::new("run").required(true).args(["out", "resume"]))]
pub struct TrainArgs {
    /// The domain: droneworld_simple, droneworld_scan, blocksworld, or a PDDL domain file
    /// (with --problems). With --resume, a file of the run's domain that moved: it must have
    /// the structure its checkpoint records.
    #[arg(long)]
    pub domain: Option<String>,
    /// A domain file's grid sidecar (default: DOMAIN with extension .toml, if it exists;
    /// resuming without one, the grid layout the run's checkpoint records).
    #[arg(long, value_name = "FILE")]
    pub sidecar: Option<PathBuf>,
    /// A folder of problems of the domain, trained on smallest first (size k is the k-th).
    #[arg(long, value_name = "DIR")]
    pub problems: Option<PathBuf>,
    /// The curriculum's base and largest size, A..B.
    #[arg(long, value_parser = range, value_name = "A..B")]
    pub curriculum: Option<Range>,
    /// droneworld_scan: the number of targets of each problem, drawn from A..B.
    #[arg(long, value_parser = range, value_name = "A..B")]
    pub targets: Option<Range>,
    /// The baseline: sizes drawn uniformly from the curriculum's range.
    #[arg(long)]
    pub random_sizes: bool,
    /// Every hyperparameter as TOML, over its preset (the flags override it).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The preset without --config (default: fast).
    #[arg(long, value_enum)]
    pub preset: Option<PresetArg>,
    #[arg(long, value_parser = whole::<1, TOML>)]
    pub iterations: Option<usize>,
    /// Episodes an iteration.
    #[arg(long, value_parser = whole::<1, TOML>)]
    pub episodes: Option<usize>,
    #[arg(long, value_parser = seed)]
    pub seed: Option<u64>,
    /// Iterations between checkpoints.
    #[arg(long, value_parser = whole::<1, TOML>)]
    pub checkpoint_every: Option<usize>,
    /// Worker threads (0: one per core). The run does not depend on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// The run directory to create (or to continue, if it holds a run of the same config).
    #[arg(long, value_name = "RUN_DIR")]
    pub out: Option<PathBuf>,
    /// Continue the run in RUN_DIR from its last checkpoint.
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
}

#[derive(Subcommand, Debug)]
pub enum ModelCommand {
    /// Write an untrained policy for a domain: PATH.safetensors (weights) and PATH.json
    /// (model config, feature layout, the domain's structure and grid layout). A grid
    /// domain's sidecar is --sidecar, else DOMAIN with extension `.toml`, read when it exists.
    #[command(allow_negative_numbers = true)]
    Init(ModelInitArgs),
    /// Describe a checkpoint as JSON; with --domain, check that it can read that domain
    /// (without a checkpoint: the one shipped for the domain's structure).
    #[command(allow_negative_numbers = true)]
    Info(ModelInfoArgs),
}

#[derive(Args, Debug)]
pub struct GraphArgs {
    #[arg(long, value_enum, default_value = "sparse")]
    pub mode: GraphModeArg,
    /// Leave out the goal channels and goal-aware spatial features (the paper's ablation).
    #[arg(long)]
    pub no_goal_features: bool,
    /// How the spatial features measure positions.
    #[arg(long, value_enum, default_value = "side")]
    pub spatial: ScaleArg,
    /// With `--spatial cells`: offsets and distances are capped at this many cells (default
    /// 8).
    #[arg(long, value_name = "CELLS", value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub horizon: Option<u32>,
    /// With `--spatial cells`: the domain's heading constants do not read the step in their
    /// direction.
    #[arg(long)]
    pub no_headings: bool,
    /// With `--spatial cells`: `step` counts Manhattan cells, not the agent's moves.
    #[arg(long)]
    pub no_paths: bool,
}

#[derive(Args, Debug)]
pub struct ModelInitArgs {
    pub domain: PathBuf,
    /// The domain's grid sidecar (default: DOMAIN with extension .toml, if it exists).
    #[arg(long, value_name = "FILE")]
    pub sidecar: Option<PathBuf>,
    /// Checkpoint path, without extension (or ending in .safetensors or .json).
    #[arg(short = 'o', long)]
    pub output: PathBuf,
    /// The untrained network of this checkpoint: its configuration, seed, layout and rewards
    /// (the trained network's initial weights when it was trained from that seed), the
    /// baseline `gasp eval` runs beside it.
    #[arg(
        long,
        value_name = "CKPT",
        conflicts_with_all = ["hidden", "blocks", "mlp_layers", "model_seed", "heads", "mode", "no_goal_features", "spatial", "horizon", "no_headings", "no_paths"]
    )]
    pub like: Option<PathBuf>,
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub graph: GraphArgs,
}

#[derive(Args, Debug)]
pub struct ModelInfoArgs {
    /// Checkpoint path, without extension (or ending in .safetensors or .json); default, with
    /// --domain: the one shipped in models/ for the domain's structure.
    pub checkpoint: Option<PathBuf>,
    /// A domain file the checkpoint must fit (same structure and layout of features).
    #[arg(long)]
    pub domain: Option<PathBuf>,
    /// The domain's grid sidecar (default: DOMAIN with extension .toml if it exists, else the
    /// grid layout the checkpoint records).
    #[arg(long, value_name = "FILE", requires = "domain")]
    pub sidecar: Option<PathBuf>,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchKind {
    /// Breadth-first search (optimal for unit costs).
    Bfs,
    /// A* with h_max (optimal).
    AstarHmax,
    /// Greedy best-first search with h_add.
    GbfsHadd,
    /// Greedy best-first search with h_FF and preferred operators.
    GbfsFf,
    /// Follow a trained policy's most probable action into a state not yet visited (`plan`
    /// only; `--model`, else the checkpoint shipped for the domain's structure), at most
    /// `--max-expansions` steps (default: the training environment's step limit, 8 per unit
    /// of the grid's side, once for each target and once for the goal).
    Policy,
    /// GBFS-GNN: greedy best-first search guided by a trained policy and value (`plan` only;
    /// `--model`, else the checkpoint shipped for the domain's structure).
    GbfsGnn,
}

#[derive(Args, Debug, Clone)]
pub struct SearchArgs {
    /// The search algorithm.
    #[arg(long, value_enum, default_value = "gbfs-ff")]
    pub search: SearchKind,
    /// Stop after this many expansions.
    #[arg(long, value_name = "N")]
    pub max_expansions: Option<u64>,
    /// Successor generator: the domain's compiled code if `domains/` has a domain of the same
    /// structure (auto falls back to the interpreted grounder otherwise), or the grounder
    /// (classical searches; default auto).
    #[arg(long, value_enum)]
    pub engine: Option<EngineArg>,
    /// Shorten the plan found by local searches of this depth between its states (0: off).
    #[arg(long, value_name = "DEPTH", default_value_t = 3)]
    pub shorten: usize,
    /// Greedy searches (gbfs-ff, gbfs-hadd, gbfs-gnn): improve the plan by plan neighbourhood
    /// graph search, the neighbourhood growing up to this many states (0: off; default
    /// 100000).
    #[arg(long, value_name = "STATES")]
    pub neighbourhood: Option<usize>,
    /// GBFS-GNN without its greedy descent (the paper's search: the priorities alone choose
    /// every expansion).
    #[arg(long)]
    pub no_descent: bool,
    /// Classical greedy searches: evaluate a state when it is selected (lazy) or generated
    /// (eager); default lazy.
    #[arg(long, value_enum)]
    pub evaluation: Option<EvaluationArg>,
    /// Classical greedy searches: among states of equal value expand the newest (lifo) or
    /// oldest (fifo); default fifo.
    #[arg(long, value_enum)]
    pub ties: Option<TiesArg>,
    /// gbfs-ff: alternate h_FF with the landmark-count heuristic, as LAMA does (lazy
    /// evaluation only); default on, off with --evaluation eager.
    #[arg(long, value_enum, value_name = "on|off")]
    pub landmarks: Option<SwitchArg>,
    /// Lazy greedy searches: start over with the other tie-breaking after this many
    /// expansions without a plan (0: never); default 500000 with landmarks, else never.
    #[arg(long, value_name = "N")]
    pub restart_after: Option<u64>,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SwitchArg {
    On,
    Off,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum EvaluationArg {
    Lazy,
    Eager,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TiesArg {
    Lifo,
    Fifo,
}

#[derive(Args, Debug)]
pub struct PlanArgs {
    pub domain: PathBuf,
    pub problem: PathBuf,
    #[command(flatten)]
    pub search: SearchArgs,
    /// Write the plan here instead of standard output.
    #[arg(short = 'o', long = "output", value_name = "PLAN")]
    pub output: Option<PathBuf>,
    /// Write the search statistics as JSON.
    #[arg(long, value_name = "FILE")]
    pub stats_json: Option<PathBuf>,
    /// Write the learned search's trace here: JSON lines, one per policy step or GBFS-GNN
    /// expansion (the state's value, the action taken or that led there and its
    /// probability, the policy's entropy and its five most probable actions).
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// The policy checkpoint of `--search policy` and `gbfs-gnn` (path without extension, or
    /// ending in .safetensors or .json); default: the one shipped in models/ for the domain's
    /// structure, whatever the file's or the domain's name.
    #[arg(long, value_name = "CKPT")]
    pub model: Option<PathBuf>,
    /// The domain's grid sidecar for `--search policy` and `gbfs-gnn` (default: DOMAIN with
    /// extension .toml if it exists, else the grid layout the checkpoint records); it must
    /// say what the checkpoint records.
    #[arg(long, value_name = "FILE")]
    pub sidecar: Option<PathBuf>,
    /// Print timings and sizes of each phase on standard error.
    #[arg(short, long)]
    pub verbose: bool,
}

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// The problems' domain (built in).
    #[arg(long, value_enum)]
    pub domain: GenerateDomain,
    /// Sizes, comma-separated: grid sides, or numbers of blocks for blocksworld.
    #[arg(long, value_delimiter = ',', required = true, value_name = "W,W,...")]
    pub widths: Vec<usize>,
    /// Problems a size.
    #[arg(long, default_value_t = 20)]
    pub n: usize,
    /// droneworld_scan's targets: K, or A..B (problem k has A + k mod (B - A + 1)).
    #[arg(long, value_parser = count_or_range, value_name = "K|A..B")]
    pub targets: Option<Range>,
    /// Fraction of the remaining cells that are obstacles.
    #[arg(long, default_value_t = 0.1)]
    pub obstacles: f64,
    /// Each planner's time limit on each problem (the global --time-limit bounds the whole
    /// evaluation).
    #[arg(long, value_parser = seconds, default_value = "30", value_name = "SECONDS")]
    pub run_time_limit: Seconds,
    /// The policy checkpoint; default: the one shipped in models/ for the domain.
    #[arg(long, value_name = "CKPT")]
    pub model: Option<PathBuf>,
    /// Where the problems, the CSV files and the plots go.
    #[arg(long, short = 'o', value_name = "DIR")]
    pub out: PathBuf,
}

fn count_or_range(s: &str) -> Result<Range, String> {
    match s.trim().parse::<usize>() {
        Ok(k) => Ok(Range(k, k)),
        Err(_) => range(s),
    }
}

#[derive(Args, Debug)]
pub struct DemoArgs {
    /// Use the checkpoint shipped in models/ instead of training one.
    #[arg(long)]
    pub quick: bool,
    /// Training iterations (the fast preset's other settings, curriculum 5..15).
    #[arg(long, default_value_t = 100, value_parser = whole::<1, TOML>)]
    pub iterations: usize,
    /// The evaluation's grid sides.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "25,50",
        value_name = "W,W,..."
    )]
    pub widths: Vec<usize>,
    /// Problems a size.
    #[arg(long, default_value_t = 10)]
    pub n: usize,
    /// Where the training run and the evaluation go.
    #[arg(long, short = 'o', default_value = "gasp-demo", value_name = "DIR")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct ValidateArgs {
    pub domain: PathBuf,
    pub problem: PathBuf,
    pub plan: PathBuf,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
#[value(rename_all = "snake_case")]
pub enum GenerateDomain {
    DroneworldSimple,
    DroneworldScan,
    /// Random towers for domains/blocksworld.pddl.
    Blocksworld,
}

#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// Which domain the problem is for.
    #[arg(long, value_enum)]
    pub domain: GenerateDomain,
    /// Grid columns (the droneworld domains).
    #[arg(long)]
    pub width: Option<usize>,
    /// Grid rows (default: the width).
    #[arg(long)]
    pub height: Option<usize>,
    /// Fraction of the remaining cells that are obstacles (default 0.1).
    #[arg(long)]
    pub obstacles: Option<f64>,
    /// Targets to scan (droneworld_scan only; default 1 there, 0 for droneworld_simple).
    #[arg(long)]
    pub targets: Option<usize>,
    /// Blocks (blocksworld).
    #[arg(long)]
    pub blocks: Option<usize>,
    /// Random seed; the same arguments always give the same file.
    #[arg(long)]
    pub seed: u64,
    /// Write the problem here instead of standard output.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct CompileArgs {
    pub domain: PathBuf,
}

#[derive(Args, Debug)]
pub struct InspectArgs {
    pub domain: PathBuf,
    pub problem: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Time parsing, grounding and one search; print one JSON line.
    #[command(allow_negative_numbers = true)]
    Search(BenchSearchArgs),
    /// Time loading a problem (the syntax tree, the checked model) and preparing it for each
    /// engine (grounding, compiled instantiation); print one JSON line with the least time of
    /// each phase over the repeats and the parsing throughput in MB/s.
    #[command(allow_negative_numbers = true)]
    Load(BenchLoadArgs),
    /// Forward + backward passes of the PPO loss on a batch of generated droneworld_simple
    /// states, in chunks as training cuts them; print one JSON line with the graph sizes,
    /// peak memory, the time of a pass and the states per second.
    #[command(allow_negative_numbers = true)]
    Memory(BenchMemoryArgs),
    /// Latency of encoding one droneworld_simple state and one forward pass of the network.
    #[command(allow_negative_numbers = true)]
    Forward(BenchForwardArgs),
    /// Episodes played by an untrained policy on generated drone problems (the rollouts of
    /// training): environment steps per second, as one JSON line.
    #[command(allow_negative_numbers = true)]
    Rollout(BenchRolloutArgs),
    /// Coverage and plan length on a corpus of IPC problems (one directory a family, each
    /// with its domain.pddl): every planner on every problem under the same time limit, every
    /// plan validated; a table of each family's coverage and the plan lengths against
    /// lama-first (when `fast-downward` is on PATH; else against the first planner).
    Corpus(BenchCorpusArgs),
}

#[derive(Args, Debug)]
pub struct BenchCorpusArgs {
    /// The corpus: directories of a domain.pddl and problems.
    #[arg(default_value = "../shared/pddl/ipc", value_name = "DIR")]
    pub corpus: PathBuf,
    /// The planners, comma-separated: gbfs-ff (gasp plan's defaults) with options
    /// overriding them after colons (gbfs-ff:eager:fifo; options lazy, eager, lifo, fifo,
    /// landmarks, no-landmarks, restart=EXPANSIONS, neighbourhood=STATES)
    /// and lama-first (Fast Downward); default: gbfs-ff, and lama-first when `fast-downward`
    /// is on PATH.
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub planners: Option<Vec<String>>,
    /// Only these families (directory names), comma-separated.
    #[arg(long, value_delimiter = ',', value_name = "LIST")]
    pub families: Vec<String>,
    /// Each planner's time limit on each problem (the global --time-limit bounds the whole
    /// benchmark).
    #[arg(long, value_parser = seconds, default_value = "30", value_name = "SECONDS")]
    pub run_time_limit: Seconds,
    /// Write the runs as CSV here (one line a planner and problem).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraphModeArg {
    /// An edge only where a fact relates two objects.
    Sparse,
    /// An edge for every ordered pair of objects.
    Full,
}

impl GraphModeArg {
    pub fn mode(self) -> gasp_runtime::graph::GraphMode {
        match self {
            GraphModeArg::Sparse => gasp_runtime::graph::GraphMode::Sparse,
            GraphModeArg::Full => gasp_runtime::graph::GraphMode::Full,
        }
    }
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScaleArg {
    /// The paper's: coordinates and offsets divided by the grid's side.
    Side,
    /// Scale-free: offsets in cells capped at the horizon, their signs and their direction.
    Cells,
}

/// The network's shape.
#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Width of every latent (the paper: 512).
    #[arg(
        long,
        default_value_t = 512,
        value_parser = whole::<1, HIDDEN>,
        allow_negative_numbers = true
    )]
    pub hidden: usize,
    /// GN blocks (the paper: 2).
    #[arg(
        long,
        default_value_t = 2,
        value_parser = whole::<1, DEPTH>,
        allow_negative_numbers = true
    )]
    pub blocks: usize,
    /// Layers of every MLP.
    #[arg(
        long,
        default_value_t = 2,
        value_parser = whole::<1, DEPTH>,
        allow_negative_numbers = true
    )]
    pub mlp_layers: usize,
    /// Seed of the initial weights.
    #[arg(long, default_value_t = 0)]
    pub model_seed: u64,
    /// What the action and value heads read besides the actions and the constants.
    #[arg(long, value_enum, default_value = "global")]
    pub heads: HeadsArg,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeadsArg {
    /// The last block's global too (the paper's).
    Global,
    /// Nothing else: only what lies within reach of the actions' arguments and the constants.
    Local,
}

impl ModelArgs {
    pub fn config(&self) -> gasp_runtime::model::ModelConfig {
        gasp_runtime::model::ModelConfig {
            hidden: self.hidden,
            blocks: self.blocks,
            mlp_layers: self.mlp_layers,
            seed: self.model_seed,
            heads: match self.heads {
                HeadsArg::Global => gasp_runtime::model::Heads::Global,
                HeadsArg::Local => gasp_runtime::model::Heads::Local,
            },
            ..Default::default()
        }
    }
}

#[derive(Args, Debug)]
pub struct BenchMemoryArgs {
    #[arg(long, value_enum, default_value = "sparse")]
    pub mode: GraphModeArg,
    /// Grid width (and height) of the generated problems.
    #[arg(
        long,
        default_value_t = 10,
        value_parser = whole::<2, ANY>,
        allow_negative_numbers = true
    )]
    pub width: usize,
    /// States in the batch (one generated problem each, seeds seed.., initial states).
    #[arg(
        long,
        default_value_t = 200,
        value_parser = whole::<1, ANY>,
        allow_negative_numbers = true
    )]
    pub batch: usize,
    #[command(flatten)]
    pub model: ModelArgs,
    /// States a chunk holds: the batch is cut into chunks of consecutive states, each one
    /// thread's forward and backward pass (training's chunks hold 32).
    #[arg(
        long,
        default_value_t = 32,
        value_parser = whole::<1, ANY>,
        allow_negative_numbers = true
    )]
    pub chunk_states: usize,
    /// Edge budget of a chunk besides its states: a chunk holds at most this many edges in
    /// all (a larger state is a chunk of its own); default: training's, 16384.
    #[arg(
        long,
        default_value_t = gasp_runtime::rl::train::CHUNK_EDGES,
        value_parser = whole::<1, ANY>,
        allow_negative_numbers = true
    )]
    pub chunk_edges: usize,
    /// Passes over the batch, each a whole gradient; the figures are the median pass's.
    #[arg(
        long,
        default_value_t = 5,
        value_parser = whole::<1, REPEATS>,
        allow_negative_numbers = true
    )]
    pub repeats: usize,
    /// Worker threads (0: one per core). The result does not depend on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(Args, Debug)]
pub struct BenchRolloutArgs {
    #[arg(long, value_enum, default_value = "droneworld_simple")]
    pub domain: RolloutDomain,
    /// Grid side of the generated problems.
    #[arg(long, default_value_t = 10, value_parser = whole::<2, ANY>)]
    pub width: usize,
    /// Targets of droneworld_scan problems.
    #[arg(long, default_value_t = 1, value_parser = whole::<0, ANY>)]
    pub targets: usize,
    /// Episodes (one generated problem each, seeds seed..).
    #[arg(long, default_value_t = 20, value_parser = whole::<1, ANY>)]
    pub episodes: usize,
    #[arg(long, default_value_t = 64, value_parser = whole::<1, HIDDEN>)]
    pub hidden: usize,
    /// Worker threads (0: one per core). The episodes do not depend on it.
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
#[value(rename_all = "snake_case")]
pub enum RolloutDomain {
    DroneworldSimple,
    DroneworldScan,
}

#[derive(Args, Debug)]
pub struct BenchForwardArgs {
    #[arg(long, value_enum, default_value = "droneworld_simple")]
    pub domain: RolloutDomain,
    /// Targets of a droneworld_scan problem.
    #[arg(long, default_value_t = 1, value_parser = whole::<0, ANY>)]
    pub targets: usize,
    /// Steps of the walk whose states' successors are evaluated in full and incrementally
    /// (0: none).
    #[arg(long, default_value_t = 20, value_parser = whole::<0, ANY>)]
    pub walk: usize,
    #[arg(long, value_enum, default_value = "sparse")]
    pub mode: GraphModeArg,
    #[arg(
        long,
        default_value_t = 100,
        value_parser = whole::<2, ANY>,
        allow_negative_numbers = true
    )]
    pub width: usize,
    #[arg(
        long,
        default_value_t = 64,
        value_parser = whole::<1, HIDDEN>,
        allow_negative_numbers = true
    )]
    pub hidden: usize,
    #[arg(
        long,
        default_value_t = 2,
        value_parser = whole::<1, DEPTH>,
        allow_negative_numbers = true
    )]
    pub blocks: usize,
    #[arg(
        long,
        default_value_t = 2,
        value_parser = whole::<1, DEPTH>,
        allow_negative_numbers = true
    )]
    pub mlp_layers: usize,
    /// Timed repetitions (the median is printed).
    #[arg(
        long,
        default_value_t = 20,
        value_parser = whole::<1, REPEATS>,
        allow_negative_numbers = true
    )]
    pub repeats: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum EngineArg {
    /// Compiled when the domain matches a compiled one, else interpreted.
    Auto,
    /// The domain's compiled code; an error if there is none or the problem breaks its
    /// state packing.
    Compiled,
    /// The grounded task, interpreted, on packed states: each proved mutex group one
    /// small integer, every other fluent one bit.
    Interpreted,
    /// The grounded task, interpreted, on states of one bit per fluent: the baseline of the
    /// interpreted engine's state packing, for benchmarks.
    Unpacked,
    /// The grounded task, interpreted on states of one bit per fluent, testing every ground
    /// action in every state: the baseline of the interpreted engine's index of actions, for
    /// benchmarks.
    Unindexed,
}

#[derive(Args, Debug)]
pub struct BenchLoadArgs {
    pub domain: PathBuf,
    pub problem: PathBuf,
    /// Times each phase is run; the least time is printed.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    pub repeat: u32,
}

#[derive(Args, Debug)]
pub struct BenchSearchArgs {
    pub domain: PathBuf,
    pub problem: PathBuf,
    #[command(flatten)]
    pub search: SearchArgs,
    /// Breadth-first search only: expand the whole reachable space.
    #[arg(long)]
    pub exhaust: bool,
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// Training run directories, as `gasp train` writes them (config.toml, metrics.jsonl).
    #[arg(required = true, value_name = "RUN_DIR")]
    pub runs: Vec<PathBuf>,
    /// Directory of the figures (plot-METRIC.svg, ...); default: the runs' common parent.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[arg(long, value_enum, default_value = "svg")]
    pub format: PlotFormatArg,
    /// The horizontal axis: the iteration, the environment steps so far, or the seconds
    /// since the run started.
    #[arg(long = "x", value_enum, default_value = "iteration")]
    pub x: PlotXArg,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotFormatArg {
    Svg,
    /// Drawn with the font compiled in.
    Png,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotXArg {
    Iteration,
    EnvSteps,
    Seconds,
}
