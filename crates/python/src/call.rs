//! Running one library call from Python: without the GIL, on a worker thread, while the
//! calling thread watches for Ctrl-C (`Python::check_signals` every 50 ms) and draws the
//! progress on `sys.stderr` (so that notebooks show it). A panic, in the worker or in the
//! conversion of the arguments ([`guard`]), becomes a `SubmergeError`, never a
//! `PanicException`.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pyo3::prelude::*;
use submerge_core::progress::Progress;

use crate::error::{SubmergeError, keyword, to_py};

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
/// rayon's global pool), watching for Ctrl-C and drawing the progress when `show`. On
/// Ctrl-C it returns `KeyboardInterrupt` at once; the worker, told to stop, ends at its next
/// check on its own, and its result is dropped.
pub fn run<T: Send + 'static>(
    py: Python<'_>,
    threads: Option<usize>,
    show: bool,
    work: impl FnOnce(&Shared) -> submerge_core::Result<T> + Send + 'static,
) -> PyResult<T> {
    let pool = match threads {
        Some(0) => {
            return Err(keyword("threads", "expected a positive number"));
        }
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| keyword("threads", e))?,
        ),
        None => None,
    };
    let shared = Arc::new(Shared::default());
    let worker = {
        let shared = Arc::clone(&shared);
        std::thread::Builder::new()
            .name("submerge".into())
            .spawn(move || match pool {
                Some(p) => p.install(|| work(&shared)),
                None => work(&shared),
            })
            .map_err(|e| SubmergeError::new_err(format!("cannot start a thread: {e}")))?
    };
    let mut interrupt: Option<PyErr> = None;
    let started = Instant::now();
    py.detach(|| {
        let (mut width, mut drawn) = (0, started);
        while !worker.is_finished() && interrupt.is_none() {
            std::thread::sleep(POLL);
            Python::attach(|py| {
                if let Err(e) = py.check_signals() {
                    shared.cancelled.store(true, Ordering::Relaxed);
                    interrupt = Some(e);
                } else if show && drawn.elapsed() >= REDRAW && started.elapsed() >= REDRAW {
                    draw(py, &shared.line(), &mut width);
                    drawn = Instant::now();
                }
            });
        }
        if width > 0 {
            Python::attach(|py| {
                draw(py, "", &mut width);
                draw(py, "", &mut 0);
            });
        }
    });
    if let Some(e) = interrupt {
        return Err(e);
    }
    match worker.join() {
        Ok(result) => result.map_err(to_py),
        Err(panic) => Err(internal(&panic)),
    }
}

/// Runs `f` (the conversion of a call's arguments, with the GIL held), turning a panic into
/// a `SubmergeError` instead of a `PanicException`.
pub fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|p| Err(internal(&p)))
}

/// The error of a panic: a bug, named as one.
fn internal(panic: &Box<dyn std::any::Any + Send>) -> PyErr {
    crate::error::internal(format!(
        "internal error (a bug in submerge: please report it with the inputs): {}",
        panic_text(panic)
    ))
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
