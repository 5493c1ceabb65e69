//! The flags of every command, apart from what the commands do.

use std::path::PathBuf;

use clap::{Args, CommandFactory, Parser, Subcommand};
use submerge_core::Error;
use submerge_core::descriptors::Metric;
use submerge_core::distances::Screening;
use submerge_core::input::TimeUnit;
use submerge_core::input::ground_truth::GtFormat;
use submerge_core::join::RelativePose;
use submerge_core::rules::Rule;
use submerge_core::shards::Shard;
use submerge_core::vpr_eval::{Layout, Mode, Thresholds};
use submerge_report::plot::Dpi;

/// How much of a multimap SLAM run could place recognition join, and how much of it correctly?
#[derive(Debug, Parser)]
#[command(name = "submerge", version, long_version = long_version(), about, long_about = None)]
pub struct Cli {
    /// Worker threads (default: RAYON_NUM_THREADS, else all cores).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// No progress bars.
    #[arg(long, short, global = true)]
    pub quiet: bool,
    /// The command.
    #[command(subcommand)]
    pub command: Command,
}

/// `--version`: the version, the JPEG decoder (it moves ORB's scores) and the ONNX support.
fn long_version() -> &'static str {
    static TEXT: std::sync::LazyLock<String> = std::sync::LazyLock::new(|| {
        let onnx = if cfg!(feature = "onnx") {
            "tract"
        } else {
            "not built (feature onnx)"
        };
        format!(
            "{}\nJPEG decoder: {}\nONNX models: {onnx}",
            env!("CARGO_PKG_VERSION"),
            submerge_describe::images::JPEG_DECODER
        )
    });
    TEXT.as_str()
}

/// The long flags (as `eps-dist`) of the subcommand being run and the global ones, by
/// which its messages name the library's parameters (`eps_dist`, `--eps-dist`).
#[derive(Debug, Clone, Default)]
pub struct Flags(std::collections::BTreeSet<String>);

impl Flags {
    /// The flags of the subcommand path `path` (`["describe", "hdc"]`) and the global ones;
    /// none for `report` and `demo`, whose parameters are `experiments.toml` keys, named as
    /// the library names them.
    pub fn of(path: &[String]) -> Flags {
        if matches!(path.first().map(String::as_str), Some("report" | "demo")) {
            return Flags::default();
        }
        let root = Cli::command();
        let longs = |c: &clap::Command| {
            c.get_arguments()
                .filter_map(|a| a.get_long().map(str::to_string))
                .collect::<Vec<_>>()
        };
        let mut out: std::collections::BTreeSet<String> = longs(&root).into_iter().collect();
        let mut command = &root;
        for name in path {
            let Some(sub) = command.find_subcommand(name) else {
                break;
            };
            command = sub;
            out.extend(longs(sub));
        }
        Flags(out)
    }

    /// The flag of the library's parameter `field` (`--eps-dist` for `eps_dist`), if the
    /// command has one.
    pub fn flag(&self, field: &str) -> Option<String> {
        let flag = field.replace('_', "-");
        self.0.contains(&flag).then(|| format!("--{flag}"))
    }

    /// A text of the library (a warning) with the parameters it names in backticks shown
    /// as flags; other backticked words stay as they are.
    pub fn text(&self, message: &str) -> String {
        submerge_core::error::map_parameters(message, |field| self.flag(field))
    }

    /// The one line of a failed command: the chain of `e`, the library's error in it
    /// written with its parameters as flags ([`Error::render`]: the field of a parameter
    /// error by matching), what the command line added as it is.
    pub fn error(&self, e: &anyhow::Error) -> String {
        let mut parts = Vec::new();
        for cause in e.chain() {
            if let Some(library) = cause.downcast_ref::<Error>() {
                parts.push(library.render(&|field| self.flag(field)));
                // The library's error holds its causes in its message.
                break;
            }
            parts.push(cause.to_string());
        }
        parts.join(": ").replace('\n', " ")
    }
}

/// A file named by a method: `NAME=PATH`, or a bare path named by its file stem.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedPath {
    /// The method's name.
    pub name: String,
    /// The file.
    pub path: PathBuf,
}

impl std::str::FromStr for NamedPath {
    type Err = Error;
    fn from_str(spec: &str) -> Result<Self, Error> {
        let (name, path) = match spec.split_once('=') {
            Some((name, path)) if !name.is_empty() && !path.is_empty() => {
                (name.to_string(), PathBuf::from(path))
            }
            Some(_) => return Err(Error::Value(format!("{spec:?}: expected NAME=PATH"))),
            None => {
                let path = PathBuf::from(spec);
                let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
                (stem.unwrap_or_else(|| spec.to_string()), path)
            }
        };
        Ok(NamedPath { name, path })
    }
}

impl NamedPath {
    /// `(name, path)`, as the library takes named files.
    pub fn pair(&self) -> (String, PathBuf) {
        (self.name.clone(), self.path.clone())
    }
}

/// The pairs of named files.
pub fn pairs(named: &[NamedPath]) -> Vec<(String, PathBuf)> {
    named.iter().map(NamedPath::pair).collect()
}

/// A comma-separated list of rules (`time,vpr,comb:2,10,2`).
#[derive(Debug, Clone, PartialEq)]
pub struct RuleList(pub Vec<Rule>);

impl std::str::FromStr for RuleList {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        Rule::parse_list(s).map(RuleList)
    }
}

/// Exactly one rule, for `join` (clap names the flag).
fn one_rule(s: &str) -> Result<Rule, Error> {
    match Rule::parse_list(s)?[..] {
        [rule] => Ok(rule),
        ref rules => Err(Error::Value(format!(
            "expected one rule, found {}",
            rules.len()
        ))),
    }
}

/// A PNG resolution, checked by the library.
fn dpi(s: &str) -> Result<Dpi, Error> {
    let v: u32 = s.parse().map_err(|_| {
        Error::Value(format!(
            "expected a whole number of dots per inch, found {s:?}"
        ))
    })?;
    Dpi::new(v)
}

/// The resolution of the PNG figures (`report`, `demo`, `join`, `vpr-eval --plot`).
#[derive(Debug, Args)]
pub struct FigureArgs {
    /// Resolution of the PNG figures, in dots per inch (figures are sized in inches: 3.5 in
    /// for one column, 7 in for two; SVG and PDF are vector).
    #[arg(long, default_value = "300", value_name = "DPI", value_parser = dpi)]
    pub dpi: Dpi,
}

/// The command a bench measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BenchCommand {
    /// `evaluate` with every rule (the full table, with the GEMM ceiling and NumPy).
    Evaluate,
    /// `vpr-eval --slam` (the sequence against itself).
    VprEval,
    /// `join` with the vpr rule.
    Join,
}

impl BenchCommand {
    /// The command's name.
    pub fn name(self) -> &'static str {
        match self {
            BenchCommand::Evaluate => "evaluate",
            BenchCommand::VprEval => "vpr-eval",
            BenchCommand::Join => "join",
        }
    }
}

impl std::str::FromStr for BenchCommand {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        match s {
            "evaluate" => Ok(BenchCommand::Evaluate),
            "vpr-eval" => Ok(BenchCommand::VprEval),
            "join" => Ok(BenchCommand::Join),
            _ => Err(Error::Value(format!(
                "{s:?}: expected evaluate, vpr-eval or join"
            ))),
        }
    }
}

/// A frame count of `bench --frames`: at least 2, `_` allowed between digits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameCount(pub usize);

impl std::str::FromStr for FrameCount {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self, Error> {
        let n = s.trim().replace('_', "").parse::<usize>().ok();
        match n.filter(|&n| n >= 2) {
            Some(n) => Ok(FrameCount(n)),
            None => Err(Error::Value(format!(
                "{s:?}: expected frame counts of at least 2"
            ))),
        }
    }
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Precision-coverage curves and AUC of joining rules on one run.
    Evaluate(EvaluateArgs),
    /// Simulate multimap SLAM sessions (or tracking losses over a real ground truth).
    Simulate(SimulateArgs),
    /// Evaluate every dataset of an experiments.toml: tables, figures, report.html.
    Report(ReportArgs),
    /// The whole pipeline on the built-in simulated campus dataset.
    Demo(DemoArgs),
    /// Frame-level precision-recall of VPR methods (the VPR tutorial's metrics).
    VprEval(Box<VprEvalArgs>),
    /// Join the submaps with a rule at a threshold: joined trajectories, ATE, figures.
    Join(JoinArgs),
    /// Train a bag-of-words vocabulary on images.
    Vocabulary(VocabularyArgs),
    /// Compute descriptors of images: ORB-BOW, HDC of local features, an ONNX model.
    Describe(DescribeArgs),
    /// Merge the partial results of every shard (--shard I/N --partial FILE) into what the
    /// unsharded command writes.
    Merge(MergeArgs),
    /// Time evaluate (or vpr-eval, join) on generated inputs of any size, with its peak
    /// memory on 1 and 2 threads (and the NumPy baseline with --numpy).
    Bench(BenchArgs),
}

/// `submerge bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Frame counts to run, comma-separated (a scaling table).
    #[arg(
        long,
        default_value = "25000",
        value_name = "N,N,...",
        value_delimiter = ','
    )]
    pub frames: Vec<FrameCount>,
    /// Descriptor dimensions.
    #[arg(long, default_value_t = 4096, value_name = "D")]
    pub dim: usize,
    /// Submaps.
    #[arg(long, default_value_t = 200, value_name = "M")]
    pub submaps: usize,
    /// Write the descriptors as float16 (memory-mapped and converted per tile).
    #[arg(long)]
    pub half: bool,
    /// Also run the NumPy/SciPy baseline on the same files.
    #[arg(long)]
    pub numpy: bool,
    /// The baseline script (default: `bench/numpy_baseline.py` of the repository the
    /// executable was built in, found from the executable's folder, else from the current
    /// folder).
    #[arg(long, value_name = "PATH")]
    pub numpy_script: Option<PathBuf>,
    /// The Python interpreter for the baseline.
    #[arg(long, default_value = "python3", value_name = "PATH")]
    pub python: PathBuf,
    /// Skip the baseline above this many frames (its dense N x N matrices need 8 N^2 bytes).
    #[arg(long, default_value_t = 25000, value_name = "N")]
    pub numpy_max_frames: usize,
    /// Keep the generated inputs in this folder (default: a temporary folder, removed).
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
    /// Seconds spent measuring each GEMM ceiling.
    #[arg(long, default_value_t = 3.0, value_name = "S")]
    pub ceiling_seconds: f64,
    /// Seed of the generated inputs.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The command measured: evaluate, vpr-eval (--slam) or join (the vpr rule).
    #[arg(
        long,
        default_value = "evaluate",
        value_name = "evaluate|vpr-eval|join"
    )]
    pub command: BenchCommand,
    /// The threshold of --command join.
    #[arg(long, default_value_t = 0.32, value_name = "TAU")]
    pub join_threshold: f64,
    /// Screenings to compare, comma-separated, run one after the other on the same inputs
    /// (e.g. f32,auto: the first is the baseline of the speed-up column).
    #[arg(
        long,
        default_value = "auto",
        value_name = "auto|bf16|int8|int16|f32|f64,...",
        value_delimiter = ','
    )]
    pub screening: Vec<Screening>,
}

/// `submerge vpr-eval`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct VprEvalArgs {
    /// Similarity matrices as NAME=PATH (.npy, higher = more similar); several may follow.
    #[arg(long, value_name = "NAME=PATH", num_args = 1..)]
    pub similarity: Vec<NamedPath>,
    /// The matrices hold distances (lower = more similar): they are negated.
    #[arg(long)]
    pub distance: bool,
    /// Database descriptors as NAME=PATH (.npy or .npz, rows = image order); several may follow.
    #[arg(long, value_name = "NAME=PATH", num_args = 1..)]
    pub database: Vec<NamedPath>,
    /// Query descriptors, one file per --database method in the same order.
    #[arg(long, value_name = "PATH", num_args = 1..)]
    pub queries: Vec<PathBuf>,
    /// Ground truth: VPR-Bench CSV (query,matching_references) or a boolean .npy in the
    /// matrix's layout; with --slam, the ground-truth trajectory (any evaluate format).
    #[arg(
        long,
        value_name = "PATH",
        required_unless_present_any = ["positions", "db_positions", "query_positions"]
    )]
    pub gt: Option<PathBuf>,
    /// Benchmark ground truth: an .npz with the positions of both sets, utmDb and utmQ
    /// (and posDistThr), as Patch-NetVLAD's dataset_gt_files.
    #[arg(long, value_name = "PATH")]
    pub positions: Option<PathBuf>,
    /// Benchmark ground truth: the database images' positions (.npy or text N x 2|3, or a
    /// list of image paths named path/@utm_east@utm_north@...).
    #[arg(long, value_name = "PATH")]
    pub db_positions: Option<PathBuf>,
    /// Benchmark ground truth: the queries' positions (as --db-positions).
    #[arg(long, value_name = "PATH")]
    pub query_positions: Option<PathBuf>,
    /// Benchmark: a database image within this distance of a query is a positive
    /// (inclusive; default 25, or posDistThr of --positions).
    #[arg(long, value_name = "M")]
    pub radius: Option<f64>,
    /// Benchmark: the N of R@N (over all queries), comma-separated.
    #[arg(
        long,
        default_value = "1,5,10,20",
        value_delimiter = ',',
        value_name = "N,..."
    )]
    pub recall_values: Vec<usize>,
    /// Benchmark: write each query's first predictions, their distances, its number of
    /// positives and the rank of its first positive (.npz).
    #[arg(long, value_name = "PATH")]
    pub predictions: Option<PathBuf>,
    /// One sequence against itself: its trajectory (as evaluate reads it) ...
    #[arg(long, value_name = "PATH")]
    pub slam: Option<PathBuf>,
    /// Time unit of --slam (and --query-slam) (default: ns when any timestamp exceeds 1e10,
    /// else s).
    #[arg(long, value_name = "s|ns")]
    pub slam_time_unit: Option<TimeUnit>,
    /// ... and its descriptors as NAME=PATH (rows in frame order, or .npz with timestamps).
    #[arg(long, value_name = "NAME=PATH", num_args = 1..)]
    pub descriptors: Vec<NamedPath>,
    /// Ground-truth format with --slam (default: detected).
    #[arg(long, value_name = "F")]
    pub gt_format: Option<GtFormat>,
    /// KITTI times file with --slam.
    #[arg(long, value_name = "PATH")]
    pub gt_times: Option<PathBuf>,
    /// Two sequences: the query trajectory (with --slam as the database) ...
    #[arg(long, value_name = "PATH")]
    pub query_slam: Option<PathBuf>,
    /// ... its ground truth (any evaluate format, detected) ...
    #[arg(long, value_name = "PATH")]
    pub query_gt: Option<PathBuf>,
    /// ... and its descriptor files, one per --descriptors method in the same order.
    #[arg(long, value_name = "PATH", num_args = 1..)]
    pub query_descriptors: Vec<PathBuf>,
    /// With --slam: pairs closer in time than this (seconds) are left out.
    #[arg(long, default_value_t = 30.0, value_name = "S")]
    pub exclude_window: f64,
    /// With --slam: a true match is closer than this (metres, strict <).
    #[arg(long, default_value_t = 10.0, value_name = "M")]
    pub eps_dist: f64,
    /// With --slam: ... and turned by less than this (degrees, strict <).
    #[arg(long, default_value_t = 20.0, value_name = "DEG")]
    pub eps_rot: f64,
    /// With --slam or positions: the descriptor metric (similarity = cosine, or minus the
    /// distance; euclidean ranks as faiss' IndexFlatL2).
    #[arg(long, default_value = "cosine", value_name = "cosine|euclidean")]
    pub metric: Metric,
    /// Soft ground truth (entries neither true nor false), same formats.
    #[arg(long, value_name = "PATH")]
    pub gt_soft: Option<PathBuf>,
    /// Layout of the matrix files.
    #[arg(
        long,
        default_value = "query-by-db",
        value_name = "query-by-db|db-by-query"
    )]
    pub layout: Layout,
    /// multi: every entry is a decision; single: the best database entry per query.
    #[arg(long, default_value = "multi", value_name = "multi|single")]
    pub mode: Mode,
    /// exact (every distinct value) or N (the tutorial's N linearly spaced thresholds).
    #[arg(long, default_value = "exact", value_name = "exact|N")]
    pub thresholds: Thresholds,
    /// The K of the tutorial's Recall@K (over the queries with a true match), comma-separated.
    #[arg(long, default_value = "1,5,10", value_delimiter = ',')]
    pub k: Vec<usize>,
    /// Also report precision and recall at this threshold.
    #[arg(long, value_name = "T")]
    pub at: Option<f64>,
    /// Write the results as JSON.
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    /// Draw the PR curves of all methods (.png, .svg or .pdf).
    #[arg(long, value_name = "PATH")]
    pub plot: Option<PathBuf>,
    /// The PNG's resolution.
    #[command(flatten)]
    pub figures: FigureArgs,
    /// Where the timings go; --screening is accepted for symmetry with evaluate and join:
    /// vpr-eval's products are f64 (with positions: f32 in one fixed order), exact,
    /// whatever it says.
    #[command(flatten)]
    pub compute: ComputeArgs,
    /// One shard of the run (database and queries: a range of database rows; a sequence
    /// against itself: a range of tile pairs).
    #[command(flatten)]
    pub shard: ShardArgs,
}

/// `submerge simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Folder to write the sessions and experiments.toml into.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of sessions over the campus.
    #[arg(long, default_value_t = 5)]
    pub sessions: usize,
    /// Seed: the same seed gives the same files.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Camera frames per second.
    #[arg(long, default_value_t = 2.0)]
    pub fps: f64,
    /// Shortest session, minutes.
    #[arg(long, default_value_t = 40.0)]
    pub min_minutes: f64,
    /// Longest session, minutes.
    #[arg(long, default_value_t = 80.0)]
    pub max_minutes: f64,
    /// Simulate tracking losses and descriptors over this real ground truth instead.
    #[arg(long, value_name = "PATH")]
    pub from_gt: Option<PathBuf>,
    /// Format of --from-gt (default: detected).
    #[arg(long, value_name = "F")]
    pub gt_format: Option<GtFormat>,
    /// KITTI times file of --from-gt.
    #[arg(long, value_name = "PATH")]
    pub gt_times: Option<PathBuf>,
    /// Name of the --from-gt session (default: the ground truth's folder and file name).
    #[arg(long)]
    pub name: Option<String>,
}

/// `submerge report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The experiments file.
    #[arg(long, value_name = "PATH")]
    pub config: PathBuf,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "submerge-report")]
    pub out: PathBuf,
    /// Title of report.html.
    #[arg(long, default_value = "submerge report")]
    pub title: String,
    /// The PNGs' resolution.
    #[command(flatten)]
    pub figures: FigureArgs,
    /// One shard of the datasets (consecutive; each evaluated whole).
    #[command(flatten)]
    pub shard: ShardArgs,
}

/// `submerge demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder (the simulated data go into DIR/data).
    #[arg(long, value_name = "DIR", default_value = "submerge-demo")]
    pub out: PathBuf,
    /// Number of simulated sessions.
    #[arg(long, default_value_t = 5)]
    pub sessions: usize,
    /// Seed of the simulation.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The PNGs' resolution.
    #[command(flatten)]
    pub figures: FigureArgs,
}

/// `submerge evaluate`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct EvaluateArgs {
    /// Multimap trajectory: a tum-submap file (t tx ty tz qx qy qz qw submap) or a folder
    /// with one trajectory file per submap (id = the number in the file name).
    #[arg(long, value_name = "PATH")]
    pub slam: PathBuf,
    /// Time unit of the trajectory (default: ns when any timestamp exceeds 1e10, else s).
    #[arg(long, value_name = "s|ns")]
    pub slam_time_unit: Option<TimeUnit>,
    /// Ground truth of the run.
    #[arg(long, value_name = "PATH")]
    pub gt: PathBuf,
    /// How frames meet the ground truth and what counts as the same place.
    #[command(flatten)]
    pub ground_truth: GroundTruthArgs,
    /// Descriptors of VPR methods as NAME=PATH (.npy rows in frame order, or .npz with
    /// descriptors and timestamps); several may follow one flag.
    #[arg(long, value_name = "NAME=PATH", num_args = 1..)]
    pub descriptors: Vec<NamedPath>,
    /// Rules, comma-separated: time, vpr, comb1, comb2, comb:TAU_TIME,F_TIME,F_VPR
    /// [default: time,vpr,comb1,comb2; time alone without descriptors].
    #[arg(long, value_name = "RULES")]
    pub rules: Option<RuleList>,
    /// Descriptor distance.
    #[arg(long, default_value = "cosine", value_name = "cosine|euclidean")]
    pub metric: Metric,
    /// Timestamps of every input image, tracked or not: adds the tracked fraction.
    #[arg(long, value_name = "PATH")]
    pub frame_times: Option<PathBuf>,
    /// The SLAM system's own merging: lines SUBMAP MAP, the map that holds each submap at
    /// the end of the run (unlisted: the map of its own id). Adds its point to the curves.
    #[arg(long, value_name = "PATH")]
    pub slam_merges: Option<PathBuf>,
    /// ORB-SLAM3's console output: counts its maps, merges, loops, resets and tracking
    /// failures (the paper's Table 1).
    #[arg(long, value_name = "PATH")]
    pub slam_log: Option<PathBuf>,
    /// Write the results as JSON to this file.
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    /// Write results.json and one CSV per curve into this folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// How the frame pairs are screened, and where the timings go.
    #[command(flatten)]
    pub compute: ComputeArgs,
    /// One shard of the run.
    #[command(flatten)]
    pub shard: ShardArgs,
}

/// The flags of one shard of a run split over processes or machines (a Slurm job array):
/// shared by evaluate, vpr-eval and report.
#[derive(Debug, Args)]
pub struct ShardArgs {
    /// Compute only shard I of N (0 <= I < N, e.g. $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT)
    /// and write its partial result to --partial; `submerge merge` writes the whole output.
    #[arg(long, value_name = "I/N", value_parser = shard, requires = "partial")]
    pub shard: Option<Shard>,
    /// Where the shard's partial result goes.
    #[arg(long, value_name = "FILE", requires = "shard")]
    pub partial: Option<PathBuf>,
}

/// A shard `I/N`; clap names the flag, so the message is the value's alone.
fn shard(s: &str) -> Result<Shard, Error> {
    Shard::parse(s).map_err(|e| e.for_field(None))
}

/// `submerge merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The partial files of every shard (any order), as `--shard I/N --partial FILE` wrote
    /// them.
    #[arg(value_name = "PARTIAL", required = true, num_args = 1..)]
    pub partials: Vec<PathBuf>,
    /// Write the results as JSON (what the unsharded command's --json writes).
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    /// evaluate: write results.json and one CSV per curve into this folder; report: the
    /// report's folder (needed).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// vpr-eval: draw the PR curves of all methods (.png, .svg or .pdf).
    #[arg(long, value_name = "PATH")]
    pub plot: Option<PathBuf>,
    /// vpr-eval: write each query's predictions to this .npz.
    #[arg(long, value_name = "PATH")]
    pub predictions: Option<PathBuf>,
    /// The PNG's resolution.
    #[command(flatten)]
    pub figures: FigureArgs,
    /// Write the seconds of every step and the peak memory as JSON to this file.
    #[arg(long, value_name = "PATH")]
    pub timings: Option<PathBuf>,
}

/// The flags of the screening products and the timings, shared by evaluate, join and
/// vpr-eval.
#[derive(Debug, Args)]
pub struct ComputeArgs {
    /// Precision of the products that screen frame pairs: auto (bf16 on Intel AMX, else
    /// 16-bit integers where they are faster than f32 on this CPU, else f32), bf16, int8,
    /// int16, f32 or f64. Every result is exact, so all give the same output.
    #[arg(
        long,
        default_value = "auto",
        value_name = "auto|bf16|int8|int16|f32|f64"
    )]
    pub screening: Screening,
    /// Write the seconds of every step, the peak memory and the screening kernel that ran
    /// as JSON to this file.
    #[arg(long, value_name = "PATH")]
    pub timings: Option<PathBuf>,
}

/// `submerge join`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct JoinArgs {
    /// Multimap trajectory (as evaluate reads it).
    #[arg(long, value_name = "PATH")]
    pub slam: PathBuf,
    /// Time unit of the trajectory (default: ns when any timestamp exceeds 1e10, else s).
    #[arg(long, value_name = "s|ns")]
    pub slam_time_unit: Option<TimeUnit>,
    /// Ground truth of the run: confirms edges, gives the ATE, and --relative-pose gt.
    /// Only frames with ground truth are joined, as evaluate uses them.
    #[arg(long, value_name = "PATH")]
    pub gt: Option<PathBuf>,
    /// How frames meet the ground truth and what counts as the same place (which confirms
    /// edges).
    #[command(flatten)]
    pub ground_truth: GroundTruthArgs,
    /// The VPR method's descriptors as NAME=PATH (needed by the vpr and comb rules).
    #[arg(long, value_name = "NAME=PATH")]
    pub descriptors: Option<NamedPath>,
    /// The rule: time, vpr, comb1, comb2 or comb:TAU_TIME,F_TIME,F_VPR.
    #[arg(long, value_name = "R", value_parser = one_rule)]
    pub rule: Rule,
    /// The threshold (seconds for the time rule, a descriptor distance otherwise).
    #[arg(long, value_name = "TAU", required_unless_present = "threshold_from")]
    pub threshold: Option<f64>,
    /// Take the threshold from a report's summary.json instead: the one its datasets
    /// choose together for this rule and descriptor (see --held-out).
    #[arg(long, value_name = "SUMMARY.json", conflicts_with = "threshold")]
    pub threshold_from: Option<PathBuf>,
    /// With --threshold-from: the threshold transferred to this dataset of the report
    /// (chosen by the others), for joining one of the report's own runs honestly.
    #[arg(long, value_name = "DATASET")]
    pub held_out: Option<String>,
    /// Transforms of VPR edges from matched frames taken at the same place, or from their
    /// ground-truth relative pose (an upper bound).
    #[arg(long, default_value = "same-place", value_name = "same-place|gt")]
    pub relative_pose: RelativePose,
    /// Descriptor distance.
    #[arg(long, default_value = "cosine", value_name = "cosine|euclidean")]
    pub metric: Metric,
    /// Thresholds of the trade-off plot, spread over the range where the rule merges
    /// submaps (0: none).
    #[arg(long, default_value_t = 24, value_name = "N")]
    pub tradeoff_points: usize,
    /// Output folder: joined_<k>.tum per component, join.json, tradeoff.csv, figures.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Also write the JSON document here.
    #[arg(long, value_name = "PATH")]
    pub json: Option<PathBuf>,
    /// The PNGs' resolution.
    #[command(flatten)]
    pub figures: FigureArgs,
    /// How the frame pairs are screened, and where the timings go.
    #[command(flatten)]
    pub compute: ComputeArgs,
}

/// The ground-truth flags `evaluate` and `join` share.
#[derive(Debug, Args)]
pub struct GroundTruthArgs {
    /// Ground-truth format: tum, euroc, kitti, nclt, newer-college (default: detected).
    #[arg(long, value_name = "F")]
    pub gt_format: Option<GtFormat>,
    /// KITTI times file (default: times.txt beside the poses).
    #[arg(long, value_name = "PATH")]
    pub gt_times: Option<PathBuf>,
    /// Ground-truth place radius in metres (strict <).
    #[arg(long, default_value_t = 10.0, value_name = "M")]
    pub eps_dist: f64,
    /// Ground-truth orientation difference in degrees (strict <).
    #[arg(long, default_value_t = 20.0, value_name = "DEG")]
    pub eps_rot: f64,
    /// Nearest ground-truth sample tolerance, seconds.
    #[arg(long, default_value_t = 0.02, value_name = "S")]
    pub t_max_diff: f64,
    /// Interpolate ground truth when both bracketing samples are within this, seconds.
    #[arg(long, default_value_t = 0.1, value_name = "S")]
    pub gt_max_gap: f64,
}

/// Where the images come from: a folder (file names in lexicographic order) or a list.
#[derive(Debug, Args)]
pub struct ImagesArgs {
    /// A folder of images (PNG, JPEG, TIFF), taken in the lexicographic order of their names.
    #[arg(long, value_name = "DIR", conflicts_with = "image_list")]
    pub images: Option<PathBuf>,
    /// A list of image paths, one per line (relative to the list; TUM rgb.txt works).
    #[arg(long, value_name = "FILE")]
    pub image_list: Option<PathBuf>,
}

/// How ORB features are extracted.
#[derive(Debug, Args)]
pub struct OrbArgs {
    /// ORB features per image (ORB-SLAM3's default).
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub features: usize,
}

/// `submerge vocabulary`.
#[derive(Debug, Args)]
pub struct VocabularyArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: VocabularyCommand,
}

/// The vocabulary commands.
#[derive(Debug, Subcommand)]
pub enum VocabularyCommand {
    /// Train a DBoW2 vocabulary (ORBvoc.txt format) on the ORB features of images.
    Train(TrainArgs),
}

/// `submerge vocabulary train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// The training images.
    #[command(flatten)]
    pub images: ImagesArgs,
    /// The ORB features.
    #[command(flatten)]
    pub orb: OrbArgs,
    /// Branching factor.
    #[arg(long, default_value_t = 10)]
    pub k: usize,
    /// Levels.
    #[arg(long, default_value_t = 6)]
    pub levels: usize,
    /// Seed of the k-means++ seeding.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The vocabulary file to write (text, as ORB-SLAM's ORBvoc.txt).
    #[arg(long, value_name = "VOC.txt")]
    pub out: PathBuf,
}

/// `submerge describe`.
#[derive(Debug, Args)]
pub struct DescribeArgs {
    /// The method.
    #[command(subcommand)]
    pub command: DescribeCommand,
}

/// The native descriptors.
#[derive(Debug, Subcommand)]
pub enum DescribeCommand {
    /// ORB-BOW: ORB features as ORB-SLAM3 extracts them, as a DBoW2 bag of words.
    OrbBow(OrbBowArgs),
    /// HDC: local features (from files, or ORB features of images) aggregated by
    /// hyperdimensional computing into one vector per image (as HDC-DELF).
    Hdc(HdcArgs),
    /// An ONNX model (NetVLAD, CosPlace, MixVPR, ...) run on images, outputs L2-normalised.
    Onnx(OnnxArgs),
}

/// `submerge describe hdc`.
#[derive(Debug, Args)]
pub struct HdcArgs {
    /// Local features: a folder of .npz files, one per image (keypoints K x 2 as x, y in
    /// pixels; descriptors K x d; image_size as width, height), or one .npz with all of
    /// them concatenated plus counts (features per image).
    #[arg(long, value_name = "PATH", conflicts_with_all = ["images", "image_list"])]
    pub local_features: Option<PathBuf>,
    /// Or images, whose ORB features (bits as +1/-1) are aggregated.
    #[command(flatten)]
    pub images: ImagesArgs,
    /// The ORB features (with --images or --image-list).
    #[command(flatten)]
    pub orb: OrbArgs,
    /// Dimensions of the holistic vector.
    #[arg(long, default_value_t = 4096, value_name = "D")]
    pub dims: usize,
    /// Attractors along x (the image's width) of the position encoding.
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub grid_x: usize,
    /// Attractors along y (the image's height).
    #[arg(long, default_value_t = 7, value_name = "N")]
    pub grid_y: usize,
    /// Seed of the projection and the attractors.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Use the projection and attractors in this .npz (arrays projection D x d,
    /// x_attractors and y_attractors n x D) instead of seeded ones.
    #[arg(long, value_name = "BASIS.npz", conflicts_with_all = ["dims", "grid_x", "grid_y", "seed"])]
    pub basis: Option<PathBuf>,
    /// Also write the projection and attractors used, as such an .npz.
    #[arg(long, value_name = "BASIS.npz")]
    pub save_basis: Option<PathBuf>,
    /// The descriptors file: .npz (descriptors, float32, plus timestamps when known) or
    /// .npy (the matrix alone).
    #[arg(long, value_name = "DESC.npz")]
    pub out: PathBuf,
}

/// `submerge describe onnx`.
#[derive(Debug, Args)]
pub struct OnnxArgs {
    /// The model: one float32 input N x 3 x H x W, first output N x D.
    #[arg(long, value_name = "MODEL.onnx")]
    pub model: PathBuf,
    /// The images.
    #[command(flatten)]
    pub images: ImagesArgs,
    /// Input height and width (default: the model's, when fixed).
    #[arg(long, num_args = 2, value_names = ["H", "W"])]
    pub size: Option<Vec<usize>>,
    /// Channel means (RGB, on the [0, 1] scale) subtracted; ImageNet's by default.
    #[arg(long, num_args = 3, value_names = ["R", "G", "B"], allow_negative_numbers = true)]
    pub mean: Option<Vec<f32>>,
    /// Channel standard deviations divided by; ImageNet's by default.
    #[arg(long, num_args = 3, value_names = ["R", "G", "B"])]
    pub std: Option<Vec<f32>>,
    /// Images per inference call (when the model's batch axis is dynamic); calls run in
    /// parallel, and 1 is the fastest with tract.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub batch: usize,
    /// The descriptors file: .npz (descriptors, float32, plus timestamps when every image
    /// name is a number) or .npy.
    #[arg(long, value_name = "DESC.npz")]
    pub out: PathBuf,
}

/// `submerge describe orb-bow`.
#[derive(Debug, Args)]
pub struct OrbBowArgs {
    /// The images.
    #[command(flatten)]
    pub images: ImagesArgs,
    /// The ORB features.
    #[command(flatten)]
    pub orb: OrbArgs,
    /// The vocabulary (ORBvoc.txt, or one from `submerge vocabulary train`).
    #[arg(long, value_name = "VOC.txt")]
    pub vocabulary: PathBuf,
    /// The descriptors file: sparse CSR arrays (scipy.sparse.load_npz reads them), plus
    /// `timestamps` when every file name is a number.
    #[arg(long, value_name = "DESC.npz")]
    pub out: PathBuf,
    /// Write a dense `descriptors` matrix (images x words, float32) instead.
    #[arg(long)]
    pub dense: bool,
}

#[cfg(test)]
mod tests {
    use super::{Error, Flags};

    #[test]
    fn parameters_are_named_as_the_running_command_flags() {
        let flags = Flags::of(&["evaluate".to_string()]);
        let e = anyhow::Error::from(
            Error::parameter("eps_dist", "expected a positive number").context("descriptors d"),
        )
        .context("while evaluating");
        assert_eq!(
            flags.error(&e),
            "while evaluating: descriptors d: --eps-dist: expected a positive number"
        );
        // a field the command has no flag for stays as the library names it
        let e = anyhow::Error::from(Error::parameter("exclude_window", "expected seconds"));
        assert_eq!(flags.error(&e), "`exclude_window`: expected seconds");
        // report's parameters are experiments.toml keys
        let e = anyhow::Error::from(Error::parameter("eps_dist", "expected a positive number"));
        assert_eq!(
            Flags::of(&["report".to_string()]).error(&e),
            "`eps_dist`: expected a positive number"
        );
        // paths are never rewritten, messages are
        let e = anyhow::Error::from(Error::file(
            std::path::Path::new("`gt_format`.txt"),
            "see `gt_format`",
        ));
        assert_eq!(flags.error(&e), "`gt_format`.txt: see --gt-format");
    }
}
