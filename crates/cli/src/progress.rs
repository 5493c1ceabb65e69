//! Progress bars on stderr, drawn only when stderr is a terminal.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::timings::StageTime;
use indicatif::{ProgressBar, ProgressStyle};
use submerge_core::distances::{Kernel, ScreeningStats};
use submerge_core::progress::Progress;

use super::args::Flags;

/// `--quiet`, for every command.
static QUIET: AtomicBool = AtomicBool::new(false);

/// Turns the bars off for the whole run (`--quiet`).
pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
}

/// Whether `--quiet` was given.
pub fn is_quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// An indicatif bar per stage; silent when stderr is not a terminal or when quiet.
pub struct Bar {
    enabled: bool,
    bar: Mutex<Option<ProgressBar>>,
    times: Mutex<Vec<StageTime>>,
    screenings: Mutex<Vec<ScreeningStats>>,
    warnings: Mutex<Vec<String>>,
}

impl Bar {
    /// A bar that draws when stderr is a terminal and `--quiet` was not given.
    pub fn new() -> Self {
        Bar {
            enabled: !QUIET.load(Ordering::Relaxed) && std::io::stderr().is_terminal(),
            bar: Mutex::new(None),
            times: Mutex::new(Vec::new()),
            screenings: Mutex::new(Vec::new()),
            warnings: Mutex::new(Vec::new()),
        }
    }

    /// Prints the library's warnings so far on stderr, parameters shown as flags. Called
    /// once the command's work succeeded: a failed command prints its error alone.
    pub fn print_warnings(&self, flags: &Flags) {
        for message in self.warnings.lock().expect("progress lock").drain(..) {
            eprintln!("warning: {}", flags.text(&message));
        }
    }

    /// Writes the `--timings` file: every step so far, the total since `started`, the peak
    /// resident memory, the thread count and the screenings (the kernel of the first;
    /// `products` where the command's products are not screened; none where nothing ran).
    pub fn write_timings(
        &self,
        path: &std::path::Path,
        started: std::time::Instant,
        products: Option<Kernel>,
    ) -> anyhow::Result<()> {
        let screenings = self.screenings.lock().expect("progress lock").clone();
        let timings = crate::timings::Timings {
            stages: self.stage_times(),
            total_seconds: started.elapsed().as_secs_f64(),
            peak_memory_bytes: crate::timings::peak_memory_bytes(),
            threads: rayon::current_num_threads(),
            screening: screenings
                .first()
                .map(|s| s.kernel.clone())
                .or(products.map(|k| k.name().to_string())),
            screenings,
        };
        let text = serde_json::to_string_pretty(&timings)?;
        submerge_report::write_atomic(path, text.as_bytes())?;
        Ok(())
    }

    /// The steps reported so far, in order.
    pub fn stage_times(&self) -> Vec<StageTime> {
        self.times.lock().expect("progress lock").clone()
    }
}

impl Progress for Bar {
    fn start(&self, label: &str, total: u64) {
        if !self.enabled {
            return;
        }
        let bar = ProgressBar::new(total);
        bar.set_style(
            ProgressStyle::with_template("{msg:>8} [{bar:40}] {pos}/{len}, eta {eta}")
                .expect("valid template")
                .progress_chars("=> "),
        );
        bar.set_message(label.to_string());
        *self.bar.lock().expect("progress lock") = Some(bar);
    }

    fn advance(&self, n: u64) {
        if let Some(b) = self.bar.lock().expect("progress lock").as_ref() {
            b.inc(n);
        }
    }

    fn timed(&self, name: &str, seconds: f64) {
        self.times.lock().expect("progress lock").push(StageTime {
            stage: name.to_string(),
            seconds,
        });
    }

    fn finish(&self) {
        if let Some(b) = self.bar.lock().expect("progress lock").take() {
            b.finish_and_clear();
        }
    }

    fn screened(&self, stats: &ScreeningStats) {
        self.screenings
            .lock()
            .expect("progress lock")
            .push(stats.clone());
    }

    fn warn(&self, message: &str) {
        self.warnings
            .lock()
            .expect("progress lock")
            .push(message.to_string());
    }
}
