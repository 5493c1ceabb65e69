//! Running one library call from Python: without the GIL, on a worker thread, while the
//! calling thread watches for Ctrl-C (`Python::check_signals` every 50 ms) and draws the
//! progress on `sys.stderr` (so that notebooks show it). A panic becomes a
//! `SubmergeError`, never a `PanicException`.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use pyo3::prelude::*;
use submerge_core::progress::Progress;

use crate::error::{SubmergeError, to_py};

/// How often the calling thread looks at signals and redraws the bar.
const POLL: Duration = Duration::from_millis(50);
/// How often the bar is redrawn.
const REDRAW: Duration = Duration::from_millis(250);

/// The progress of a call, shared between the worker and the calling thread.
#[derive(Default)]
pub struct Shared {
    label: Mutex<String>,
    total: AtomicU64,
    done: AtomicU64,
    cancelled: AtomicBool,
}

impl Progress for Shared {
    fn start(&self, label: &str, total: u64) {
        *self.label.lock().unwrap_or_else(|e| e.into_inner()) = label.to_string();
        self.total.store(total, Ordering::Relaxed);
        self.done.store(0, Ordering::Relaxed);
    }
    fn advance(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
    }
    fn cancelled(&self) -> bool {
        self.cancelled.load(Ordering::Relaxed)
    }
}

impl Shared {
    /// The bar's text: `label  done/total (p%)`.
    fn line(&self) -> String {
        let label = self.label.lock().unwrap_or_else(|e| e.into_inner()).clone();
        let (done, total) = (
            self.done.load(Ordering::Relaxed),
            self.total.load(Ordering::Relaxed),
        );
        if label.is_empty() || total == 0 {
            return String::new();
        }
        let percent = 100 * done.min(total) / total;
        format!("submerge: {label} {done}/{total} ({percent}%)")
    }
}

/// Writes `text` to Python's `sys.stderr` after a carriage return, padded over the last.
fn draw(py: Python<'_>, text: &str, width: &mut usize) {
    let padded = format!("\r{text:<w$}", w = *width);
    *width = text.len();
    if let Ok(stderr) = py.import("sys").and_then(|s| s.getattr("stderr")) {
        let _ = stderr.call_method1("write", (padded,));
        let _ = stderr.call_method0("flush");
    }
}

/// Runs `work` without the GIL on a worker thread (in a pool of `threads` threads, or
/// rayon's global pool), watching for Ctrl-C and drawing the progress when `show`.
pub fn run<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    show: bool,
    work: impl FnOnce(&Shared) -> submerge_core::Result<T> + Send,
) -> PyResult<T> {
    let pool = match threads {
        Some(0) => {
            return Err(SubmergeError::new_err(
                "`threads`: expected a positive number",
            ));
        }
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| SubmergeError::new_err(format!("`threads`: {e}")))?,
        ),
        None => None,
    };
    let shared = Shared::default();
    let mut interrupt: Option<PyErr> = None;
    let started = Instant::now();
    let outcome = py.detach(|| {
        std::thread::scope(|scope| {
            let worker = scope.spawn(|| match &pool {
                Some(p) => p.install(|| work(&shared)),
                None => work(&shared),
            });
            let (mut width, mut drawn) = (0, started);
            while !worker.is_finished() {
                std::thread::sleep(POLL);
                Python::attach(|py| {
                    if interrupt.is_none()
                        && let Err(e) = py.check_signals()
                    {
                        shared.cancelled.store(true, Ordering::Relaxed);
                        interrupt = Some(e);
                    }
                    if show && drawn.elapsed() >= REDRAW && started.elapsed() >= REDRAW {
                        draw(py, &shared.line(), &mut width);
                        drawn = Instant::now();
                    }
                });
            }
            if width > 0 {
                Python::attach(|py| draw(py, "", &mut width));
                Python::attach(|py| draw(py, "", &mut 0));
            }
            worker.join()
        })
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    match outcome {
        Ok(result) => result.map_err(to_py),
        Err(panic) => Err(SubmergeError::new_err(format!(
            "internal error (a bug in submerge: please report it with the inputs): {}",
            panic_text(&panic)
        ))),
    }
}

/// The message of a panic's payload.
fn panic_text(panic: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = panic.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = panic.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic".into()
    }
}
