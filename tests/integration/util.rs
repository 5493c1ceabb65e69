//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use ndarray::Array2;

/// Whether what a test compares with is there: an outside implementation (a Python
/// package, a program such as `evo_ape`) or the real data of `../shared/data`. When it is
/// not (`available` false), `missing` says what is missing and how to get it:
/// under `SUBMERGE_REQUIRE_ORACLES` (which `.ci/run` sets) the test fails with it;
/// otherwise `skipped: <test>: <missing>` goes straight to stderr (shown without
/// `--nocapture` too) and the answer is false, for the test to return.
#[track_caller]
pub fn oracle(missing: &str, available: bool) -> bool {
    if available {
        return true;
    }
    // libtest runs each test on a thread named after it.
    let thread = std::thread::current();
    let test = thread.name().unwrap_or("a test");
    if std::env::var_os("SUBMERGE_REQUIRE_ORACLES").is_some_and(|v| !v.is_empty()) {
        panic!("SUBMERGE_REQUIRE_ORACLES is set but {test} is missing its oracle: {missing}");
    }
    // Not `eprintln!`: libtest captures that unless `--nocapture`.
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "skipped: {test}: {missing}");
    false
}

/// A file of `../shared/data`, or `None` when the folder is absent, as it is in a user's
/// clone ([`oracle`]: a skip with a note, a failure under `SUBMERGE_REQUIRE_ORACLES`).
#[track_caller]
pub fn shared_data(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel);
    let missing = format!(
        "{} is missing (../shared/data sits beside the project's CI, not in a user's clone)",
        p.display()
    );
    oracle(&missing, p.exists()).then_some(p)
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&p, text).unwrap();
    p
}

/// Writes an `f64` matrix as `.npy`.
pub fn write_npy_f64(dir: &Path, name: &str, rows: &[Vec<f64>]) -> PathBuf {
    let dim = rows.first().map_or(0, |r| r.len());
    let a = Array2::from_shape_fn((rows.len(), dim), |(i, j)| rows[i][j]);
    let p = dir.join(name);
    ndarray_npy::write_npy(&p, &a).unwrap();
    p
}

/// The submerge binary.
pub fn submerge() -> Command {
    Command::new(env!("CARGO_BIN_EXE_submerge"))
}

/// Runs submerge with `args`, asserting success; returns stdout.
pub fn run_ok(args: &[&str]) -> String {
    let out = submerge().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "submerge {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// Runs submerge with `args`, asserting success; returns stdout and stderr.
pub fn run_ok_with_stderr(args: &[&str]) -> (String, String) {
    let out = submerge().args(args).output().unwrap();
    let err = stderr(&out);
    assert!(out.status.success(), "submerge {args:?} failed: {err}");
    (String::from_utf8(out.stdout).unwrap(), err)
}

/// Runs submerge with `args`, asserting failure; returns the output.
pub fn run_err(args: &[&str]) -> Output {
    let out = submerge().args(args).output().unwrap();
    assert!(
        !out.status.success(),
        "submerge {args:?} should have failed; stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    out
}

/// Stderr as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The path as a `&str`.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Simulates campus sessions and writes them (with `experiments.toml`) into `dir`.
pub fn simulated(dir: &Path, sessions: usize, seed: u64, fps: f64, minutes: (f64, f64)) {
    use submerge_core::simulate::write::write_dataset;
    use submerge_core::simulate::{SimulationConfig, simulate_campus};
    let mut config = SimulationConfig::default();
    config.sessions = sessions;
    config.seed = seed;
    config.fps = fps;
    config.minutes = minutes;
    let sessions = simulate_campus(&config);
    write_dataset(dir, &sessions).unwrap();
}

/// Whether `python3` can import `modules` (e.g. "numpy, scipy"), the outside
/// implementation a test compares with; [`oracle`] when not, saying what to install.
#[track_caller]
pub fn python_imports(modules: &str, install: &str) -> bool {
    let ok = Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output()
        .is_ok_and(|o| o.status.success());
    oracle(&format!("python3 cannot import {modules} ({install})"), ok)
}

/// Runs `vpr-eval --database NAME=DB --queries Q --gt GT --json JSON` and returns its AUC
/// and recall at 1.
pub fn vpr_eval_auc_r1(
    name: &str,
    db: &Path,
    queries: &Path,
    gt: &Path,
    json: &Path,
) -> (f64, f64) {
    let database = format!("{name}={}", s(db));
    run_ok(&[
        "vpr-eval",
        "--database",
        &database,
        "--queries",
        s(queries),
        "--gt",
        s(gt),
        "--json",
        s(json),
    ]);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    let metric = |pointer: &str| {
        doc.pointer(pointer)
            .or_else(|| doc.pointer(&format!("/methods/0{pointer}")))
            .and_then(serde_json::Value::as_f64)
            .unwrap()
    };
    (metric("/auc"), metric("/recall_at_k/1"))
}

/// Runs submerge with `args` (which write `out`) once per thread count, and returns the
/// bytes of `out` after each run.
pub fn output_on_threads(args: &[&str], out: &Path, threads: &[&str]) -> Vec<Vec<u8>> {
    threads
        .iter()
        .map(|t| {
            let status = submerge()
                .env("RAYON_NUM_THREADS", t)
                .args(args)
                .status()
                .unwrap();
            assert!(status.success(), "submerge {args:?} on {t} threads failed");
            std::fs::read(out).unwrap()
        })
        .collect()
}

/// The Corridor images and ground truth of `../shared/data/vpr-corridor`: the query and
/// reference folders and `ground_truth.csv`, or `None` when absent ([`shared_data`]).
#[track_caller]
pub fn corridor() -> Option<(PathBuf, PathBuf, PathBuf)> {
    Some((
        shared_data("vpr-corridor/query")?,
        shared_data("vpr-corridor/ref")?,
        shared_data("vpr-corridor/ground_truth.csv")?,
    ))
}

/// Runs `python3 tests/fixtures/SCRIPT ARGS...`, asserting success.
pub fn run_python_script(script: &str, args: &[&Path]) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(script);
    let status = Command::new("python3")
        .arg(&path)
        .args(args)
        .status()
        .unwrap();
    assert!(status.success(), "python3 {} failed", path.display());
}

/// Runs a submerge call that must fail on bad input: exit status 1, one line on stderr
/// that starts with `error: ` and contains `expected`, no panic, and `out` not written.
pub fn expect_one_line_error(args: &[&str], expected: &str, out: &Path) {
    let result = run_err(args);
    let e = stderr(&result);
    assert_eq!(result.status.code(), Some(1), "{args:?}: {e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{args:?}: one line: {e}");
    assert!(e.starts_with("error: "), "{args:?}: {e}");
    assert!(
        e.contains(expected),
        "{args:?}: expected {expected:?} in {e}"
    );
    assert!(!e.contains("panicked"), "{args:?}: {e}");
    assert!(!out.exists(), "{args:?} left {}", out.display());
}

/// A `submerge` command line built flag by flag (ripgrep's `TestCommand`):
/// `Cli::run("evaluate", &slam, &gt).method("d", &npy).flag("--rules", "vpr").ok()`.
#[derive(Debug, Clone, Default)]
pub struct Cli {
    args: Vec<String>,
}

impl Cli {
    /// `submerge COMMAND...`; `command` may hold a subcommand too (`"describe hdc"`).
    pub fn new(command: &str) -> Self {
        Cli {
            args: command.split_whitespace().map(str::to_string).collect(),
        }
    }

    /// One more argument.
    pub fn arg(mut self, a: impl std::fmt::Display) -> Self {
        self.args.push(a.to_string());
        self
    }

    /// A flag and its value.
    pub fn flag(self, name: &str, value: impl std::fmt::Display) -> Self {
        self.arg(name).arg(value)
    }

    /// A flag and a path.
    pub fn path(self, name: &str, p: &Path) -> Self {
        self.flag(name, p.display())
    }

    /// The arguments, for the helpers that take a slice.
    pub fn args(&self) -> Vec<&str> {
        self.args.iter().map(String::as_str).collect()
    }

    /// Runs it, asserting success; returns stdout.
    pub fn ok(&self) -> String {
        run_ok(&self.args())
    }

    /// Runs it, asserting the one-line error that contains `expected` and that `out` was
    /// not written ([`expect_one_line_error`]).
    pub fn fails_with(&self, expected: &str, out: &Path) {
        expect_one_line_error(&self.args(), expected, out);
    }

    /// `submerge COMMAND --slam SLAM --gt GT`: the common flags from files already there.
    pub fn run(command: &str, slam: &Path, gt: &Path) -> Self {
        Cli::new(command).slam(slam).gt(gt)
    }

    /// `submerge COMMAND` on a session folder of [`simulated`] or `demo`: its `slam.txt`
    /// and `gt.txt`.
    pub fn session(command: &str, session: &Path) -> Self {
        Cli::run(command, &session.join("slam.txt"), &session.join("gt.txt"))
    }

    /// `--slam PATH`.
    pub fn slam(self, p: &Path) -> Self {
        self.path("--slam", p)
    }

    /// `--gt PATH`.
    pub fn gt(self, p: &Path) -> Self {
        self.path("--gt", p)
    }

    /// `--descriptors SPEC...`, each spec as given (`NAME=PATH`, or a malformed one).
    pub fn descriptors<T: std::fmt::Display>(self, specs: impl IntoIterator<Item = T>) -> Self {
        specs.into_iter().fold(self.arg("--descriptors"), Cli::arg)
    }

    /// `--descriptors NAME=PATH`, one method.
    pub fn method(self, name: &str, p: &Path) -> Self {
        self.descriptors([format!("{name}={}", p.display())])
    }

    /// `--json PATH`.
    pub fn json(self, p: &Path) -> Self {
        self.path("--json", p)
    }

    /// `--out PATH`.
    pub fn out(self, p: &Path) -> Self {
        self.path("--out", p)
    }

    /// `-q`.
    pub fn quiet(self) -> Self {
        self.arg("-q")
    }

    /// More arguments, each as given.
    pub fn args_from<T: std::fmt::Display>(self, more: impl IntoIterator<Item = T>) -> Self {
        more.into_iter().fold(self, Cli::arg)
    }

    /// The `Command`, to set its environment or read its output as it is.
    pub fn command(&self) -> Command {
        let mut c = submerge();
        c.args(&self.args);
        c
    }

    /// Runs it, asserting success; returns stdout and stderr.
    pub fn ok_with_stderr(&self) -> (String, String) {
        run_ok_with_stderr(&self.args())
    }

    /// Runs it, asserting failure; returns the output.
    pub fn err(&self) -> Output {
        run_err(&self.args())
    }

    /// Runs it, asserting failure; returns stderr.
    pub fn err_text(&self) -> String {
        stderr(&self.err())
    }
}

/// A temporary folder, removed when dropped (ripgrep's `Dir`).
#[derive(Debug)]
pub struct TestDir(tempfile::TempDir);

impl TestDir {
    /// A new empty folder.
    pub fn new() -> Self {
        TestDir(tempfile::tempdir().unwrap())
    }

    /// Its path.
    pub fn path(&self) -> &Path {
        self.0.path()
    }

    /// `name` inside it (not created).
    pub fn join(&self, name: impl AsRef<Path>) -> PathBuf {
        self.0.path().join(name)
    }

    /// Writes `text` to `name` inside it ([`write`]) and returns the path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        write(self.path(), name, text)
    }

    /// Writes an `f64` matrix as `name` inside it ([`write_npy_f64`]) and returns the path.
    pub fn npy(&self, name: &str, rows: &[Vec<f64>]) -> PathBuf {
        write_npy_f64(self.path(), name, rows)
    }

    /// A run of the given texts written here as `slam.txt` and `gt.txt`
    /// ([`RunOnDisk::from_text`]); the run keeps the folder.
    pub fn into_run(self, slam: &str, gt: &str) -> RunOnDisk {
        RunOnDisk::from_text(self.path(), slam, gt).keeping(self)
    }
}

/// A run written to a folder, as a user's files would be: a multimap trajectory in TUM
/// with a submap column, its ground truth in TUM, and descriptors as `.npy`.
#[derive(Debug, Clone)]
pub struct RunOnDisk {
    /// The folder.
    pub dir: PathBuf,
    /// `slam.txt` (or the file or folder of [`RunOnDisk::of_files`]).
    pub slam: PathBuf,
    /// `gt.txt` (or the file of [`RunOnDisk::of_files`]).
    pub gt: PathBuf,
    /// Each method's name and `.npy` file.
    pub descriptors: Vec<(String, PathBuf)>,
    /// The temporary folder the run lies in when it owns it ([`RunOnDisk::temp`],
    /// [`RunOnDisk::keeping`]): removed when the run and its clones are dropped.
    _tmp: Option<std::sync::Arc<TestDir>>,
}

impl RunOnDisk {
    /// Frames at `times` (seconds) in `submaps`, at ground-truth positions `x` along a
    /// line, with an identity SLAM pose each.
    pub fn new(dir: &Path, times: &[f64], submaps: &[i64], x: &[f64]) -> Self {
        let (slam, gt) = Self::line_texts(times, submaps, x);
        RunOnDisk::from_text(dir, &slam, &gt)
    }

    /// [`RunOnDisk::new`] in a temporary folder of its own, removed with the run.
    pub fn temp(times: &[f64], submaps: &[i64], x: &[f64]) -> Self {
        let (slam, gt) = Self::line_texts(times, submaps, x);
        TestDir::new().into_run(&slam, &gt)
    }

    /// The trajectory and ground-truth texts of [`RunOnDisk::new`].
    fn line_texts(times: &[f64], submaps: &[i64], x: &[f64]) -> (String, String) {
        let (mut slam, mut gt) = (String::new(), String::new());
        for ((t, j), x) in times.iter().zip(submaps).zip(x) {
            slam.push_str(&format!("{t} 0 0 0 0 0 0 1 {j}\n"));
            gt.push_str(&format!("{t} {x} 0 0 0 0 0 1\n"));
        }
        (slam, gt)
    }

    /// A run of the given texts written as `dir/slam.txt` and `dir/gt.txt`.
    pub fn from_text(dir: &Path, slam: &str, gt: &str) -> Self {
        let (slam, gt) = (write(dir, "slam.txt", slam), write(dir, "gt.txt", gt));
        RunOnDisk::of_files(dir, slam, gt)
    }

    /// A run of files already written in `dir`: `slam` (a file, or a folder of submap
    /// files) and `gt`.
    pub fn of_files(dir: &Path, slam: PathBuf, gt: PathBuf) -> Self {
        RunOnDisk {
            dir: dir.to_path_buf(),
            slam,
            gt,
            descriptors: Vec::new(),
            _tmp: None,
        }
    }

    /// The run, keeping the temporary folder `tmp` (where it lies) as long as it lives.
    pub fn keeping(mut self, tmp: TestDir) -> Self {
        self._tmp = Some(std::sync::Arc::new(tmp));
        self
    }

    /// The run with one more method's descriptors from a file already written.
    pub fn with_descriptor_file(mut self, name: &str, p: PathBuf) -> Self {
        self.descriptors.push((name.to_string(), p));
        self
    }

    /// `name` inside the run's folder (not created).
    pub fn join(&self, name: impl AsRef<Path>) -> PathBuf {
        self.dir.join(name)
    }

    /// Writes `text` to `name` inside the run's folder and returns the path.
    pub fn write(&self, name: &str, text: &str) -> PathBuf {
        write(&self.dir, name, text)
    }

    /// Writes an `f64` matrix as `name` inside the run's folder and returns the path.
    pub fn npy(&self, name: &str, rows: &[Vec<f64>]) -> PathBuf {
        write_npy_f64(&self.dir, name, rows)
    }

    /// The run with one more method's descriptors, one row per frame.
    pub fn with_descriptors(self, name: &str, rows: &[Vec<f64>]) -> Self {
        let p = write_npy_f64(&self.dir, &format!("{name}.npy"), rows);
        self.with_descriptor_file(name, p)
    }

    /// `submerge COMMAND --slam ... --gt ... --descriptors NAME=PATH...`.
    pub fn command(&self, command: &str) -> Cli {
        self.fill(Cli::new(command))
    }

    /// `cli` with the run's `--slam`, `--gt` and (if any) `--descriptors` added.
    pub fn fill(&self, cli: Cli) -> Cli {
        let cli = cli.slam(&self.slam).gt(&self.gt);
        if self.descriptors.is_empty() {
            return cli;
        }
        cli.descriptors(self.specs())
    }

    /// Each method's `NAME=PATH`, as `--descriptors` takes them.
    pub fn specs(&self) -> Vec<String> {
        self.descriptors
            .iter()
            .map(|(name, p)| format!("{name}={}", p.display()))
            .collect()
    }

    /// `submerge COMMAND --slam ... --gt ...`, without the run's descriptors.
    pub fn command_without_descriptors(&self, command: &str) -> Cli {
        Cli::run(command, &self.slam, &self.gt)
    }
}
