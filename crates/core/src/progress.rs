//! Progress reporting for long stages, kept apart from how it is shown: the library calls
//! a [`Progress`], the command line draws it.

/// Receives progress of a long computation. Every method has a no-op default.
pub trait Progress: Sync {
    /// A stage named `label` starts with `total` units of work.
    fn start(&self, _label: &str, _total: u64) {}
    /// `n` more units are done.
    fn advance(&self, _n: u64) {}
    /// The stage is over.
    fn finish(&self) {}
    /// A step of the pipeline named `name` took `seconds` (for `--timings`).
    fn timed(&self, _name: &str, _seconds: f64) {}
    /// A screening of frame pairs (`S_vpr` of one descriptor) is over: what it found.
    fn screened(&self, _stats: &ScreeningStats) {}
    /// A warning for the user, told as it arises (results keep them too).
    fn warn(&self, _message: &str) {}
    /// Whether the caller wants the computation stopped (Ctrl-C in Python). Long loops ask
    /// between tiles and skip the rest of their work; the result of a cancelled call is
    /// incomplete, and the front end that cancelled it discards it.
    fn cancelled(&self) -> bool {
        false
    }
}

/// Progress that forwards to another, each warning prefixed (`dataset: `).
pub struct Prefixed<'a> {
    /// Where everything goes.
    pub inner: &'a dyn Progress,
    /// Put before each warning.
    pub prefix: String,
}

impl Progress for Prefixed<'_> {
    fn start(&self, label: &str, total: u64) {
        self.inner.start(label, total);
    }
    fn advance(&self, n: u64) {
        self.inner.advance(n);
    }
    fn finish(&self) {
        self.inner.finish();
    }
    fn timed(&self, name: &str, seconds: f64) {
        self.inner.timed(name, seconds);
    }
    fn screened(&self, stats: &ScreeningStats) {
        self.inner.screened(stats);
    }
    fn warn(&self, message: &str) {
        self.inner.warn(&format!("{}{message}", self.prefix));
    }
    fn cancelled(&self) -> bool {
        self.inner.cancelled()
    }
}

/// Fails with [`crate::Error::Cancelled`] when `progress` asks to stop: a loop that skipped
/// its work for that reason ends its stage with this, before anything uses its result.
pub fn check_cancelled(progress: &dyn Progress) -> crate::error::Result<()> {
    match progress.cancelled() {
        true => Err(crate::error::Error::Cancelled),
        false => Ok(()),
    }
}

/// Runs `f` and reports its wall-clock time as step `name` to `progress`.
pub fn timed<T>(progress: &dyn Progress, name: &str, f: impl FnOnce() -> T) -> T {
    let start = std::time::Instant::now();
    let out = f();
    progress.timed(name, start.elapsed().as_secs_f64());
    out
}

/// Progress that is not shown.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}

/// Warnings kept for a result and told to the progress as they arise.
pub(crate) struct Warnings<'a> {
    progress: &'a dyn Progress,
    list: Vec<String>,
}

impl<'a> Warnings<'a> {
    /// No warnings yet; each one will be told to `progress`.
    pub(crate) fn new(progress: &'a dyn Progress) -> Self {
        Warnings {
            progress,
            list: Vec::new(),
        }
    }

    /// Tells and keeps each warning.
    pub(crate) fn extend(&mut self, warnings: impl IntoIterator<Item = String>) {
        for w in warnings {
            self.progress.warn(&w);
            self.list.push(w);
        }
    }

    /// The warnings kept, in the order they arose.
    pub(crate) fn into_list(self) -> Vec<String> {
        self.list
    }
}

/// What one screening found (for `--timings` and `submerge bench`).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ScreeningStats {
    /// The kernel that ran ([`crate::distances::Kernel::name`]).
    pub kernel: String,
    /// Submap pairs.
    pub submap_pairs: usize,
    /// Frame pairs the screening kept, in all (bf16's are narrowed by f32 dot products of
    /// the stored rows before they are measured).
    pub screened: usize,
    /// Frame pairs measured exactly, in all.
    pub candidates: usize,
    /// The most frame pairs measured for one submap pair.
    pub max_candidates: usize,
    /// Submap pairs whose window overflowed and that were screened again at the next
    /// precision (where most of a screening's pairs overflowed, all its pairs were
    /// screened again at once; its overflowed pairs count too).
    pub rescreened: usize,
    /// Of those, the pairs that were screened in f64 at last (after f32 screenings: all
    /// of them; after bf16: those that overflowed in f32 too).
    pub rescreened_f64: usize,
}
