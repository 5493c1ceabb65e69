//! `submerge bench`: generate inputs of the sizes asked for, run `evaluate` (or `vpr-eval
//! --slam`, or `join`) on them in child processes (so each peak memory is its own): once
//! on the bench's threads for the timings, and on 1 and 2 threads for the peak memory; run
//! the NumPy/SciPy baseline on the same files when asked, and print one table.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::Instant;

use crate::timings::Timings;
use anyhow::{Context, Result, bail};
use serde::Deserialize;
use submerge_core::bench::{BenchFiles, BenchSize, write_bench_inputs};
use submerge_core::distances::tiles::kernel_throughput;
use submerge_core::distances::{Kernel, Screening, ScreeningStats};

use super::args::{BenchArgs, BenchCommand as Measured};
use super::progress::Bar;

/// What the baseline script prints as JSON.
#[derive(Debug, Deserialize)]
struct Baseline {
    total_seconds: f64,
    peak_memory_bytes: u64,
    gemm_gflops: f64,
    auc: std::collections::BTreeMap<String, f64>,
}

/// One run of a child process: its wall-clock seconds, peak resident memory and CPU
/// seconds (user + system), where the system reports them.
#[derive(Debug, Clone, Copy)]
struct ChildRun {
    wall: f64,
    peak: Option<u64>,
    cpu: Option<f64>,
}

/// One row of the table.
struct Row {
    frames: usize,
    dim: usize,
    submaps: usize,
    /// The screening asked for, and what its screenings found (summed over descriptors).
    screening: Screening,
    stats: Option<ScreeningStats>,
    /// The run on the bench's threads.
    run: ChildRun,
    /// The peak memory on 1 and on 2 threads.
    peaks: [Option<u64>; 2],
    /// `evaluate` only: S_vpr seconds and GFLOP/s, the other steps, every step.
    svpr: f64,
    gflops: f64,
    rest: f64,
    stages: Vec<crate::timings::StageTime>,
    baseline: Option<Baseline>,
    auc_diff: Option<f64>,
}

fn mb(bytes: u64) -> String {
    format!("{:.0}", bytes as f64 / (1 << 20) as f64)
}

fn mb_or_na(bytes: Option<u64>) -> String {
    bytes.map_or("n/a".to_string(), mb)
}

/// The generated run of `frames` frames that the flags ask for.
fn size_of(a: &BenchArgs, frames: usize) -> BenchSize {
    BenchSize {
        frames,
        dim: a.dim,
        submaps: a.submaps.min(frames),
        half: a.half,
        seed: a.seed,
    }
}

/// Runs `bench`.
pub fn run(a: &BenchArgs) -> Result<()> {
    let sizes = a.frames.iter().map(|f| f.0).collect::<Vec<_>>();
    for &frames in &sizes {
        size_of(a, frames).validate()?;
    }
    let measured = a.command;
    if a.numpy && measured != Measured::Evaluate {
        bail!(
            "--numpy compares evaluate only (not --command {})",
            a.command.name()
        );
    }
    if a.numpy {
        numpy_script(a.numpy_script.as_deref())?;
    }
    let (root, temporary) = match &a.dir {
        Some(d) => (d.clone(), false),
        None => (
            std::env::temp_dir().join(format!("submerge-bench-{}", std::process::id())),
            true,
        ),
    };
    let threads_now = rayon::current_num_threads();
    let ceilings = match measured {
        Measured::Evaluate => ceilings(a, threads_now),
        _ => Vec::new(),
    };
    let mut rows = Vec::new();
    let result = (|| -> Result<()> {
        for &frames in &sizes {
            let dir = root.join(format!("n{frames}-d{}", a.dim));
            rows.extend(bench_size(a, measured, frames, &dir, threads_now)?);
            if temporary {
                let _ = std::fs::remove_dir_all(&dir);
            }
        }
        Ok(())
    })();
    if temporary {
        let _ = std::fs::remove_dir_all(&root);
    }
    result?;
    match measured {
        Measured::Evaluate => print_table(&rows, &ceilings, threads_now, a.half),
        _ => print_command_table(&rows, measured, a, threads_now),
    }
    Ok(())
}

/// The throughput of the products of every kernel the screenings asked for run (GFLOP/s on
/// `threads` threads): each S_vpr is compared with its own kernel's ceiling.
fn ceilings(a: &BenchArgs, threads: usize) -> Vec<(Kernel, f64)> {
    let mut out: Vec<(Kernel, f64)> = Vec::new();
    for k in a.screening.iter().map(|s| s.kernel()) {
        if out.iter().any(|(seen, _)| *seen == k) {
            continue;
        }
        eprintln!(
            "measuring the {k} product ceiling on {threads} threads ({} s) ...",
            a.ceiling_seconds
        );
        out.push((k, kernel_throughput(k, a.dim, a.ceiling_seconds)));
    }
    out
}

/// Generates the inputs of one size and measures the command on them, once per screening
/// (one after the other, on the same files).
fn bench_size(
    a: &BenchArgs,
    measured: Measured,
    frames: usize,
    dir: &Path,
    threads: usize,
) -> Result<Vec<Row>> {
    let size = size_of(a, frames);
    eprintln!(
        "generating {frames} frames x {} dimensions in {} ...",
        a.dim,
        dir.display()
    );
    let files = write_bench_inputs(dir, &size, &Bar::new())?;
    let mut rows = Vec::new();
    for (k, &screening) in a.screening.iter().enumerate() {
        let numpy = a.numpy && k == 0;
        rows.push(bench_screening(
            a,
            (measured, screening),
            &files,
            dir,
            threads,
            numpy,
        )?);
    }
    Ok(rows)
}

/// Measures the command with one screening on `files` (and the NumPy baseline when
/// `numpy`).
fn bench_screening(
    a: &BenchArgs,
    (measured, screening): (Measured, Screening),
    files: &BenchFiles,
    dir: &Path,
    threads: usize,
    numpy: bool,
) -> Result<Row> {
    let name = measured.name();
    let frames: usize = files.submap_frames.iter().sum();
    // The peak runs write their outputs apart (`peak-` names), leaving the main run's.
    let run_on = |t: usize, prefix: &str| {
        let cmd = child_command((measured, screening), a, files, dir, t, prefix);
        run_timed(cmd, name, &dir.join(format!("{prefix}timings.json")))
    };
    eprintln!("submerge {name} --screening {screening} on {frames} frames, {threads} threads ...");
    let run = run_on(threads, "")?;
    let mut row = Row {
        frames,
        dim: a.dim,
        submaps: files.submap_frames.len(),
        screening,
        stats: None,
        run,
        peaks: [None; 2],
        svpr: 0.0,
        gflops: 0.0,
        rest: 0.0,
        stages: Vec::new(),
        baseline: None,
        auc_diff: None,
    };
    if measured == Measured::Evaluate {
        evaluate_details(a, files, dir, numpy, &mut row)?;
    }
    // The peak memory on 1 and 2 threads (the run above where the thread count is one).
    for (slot, t) in row.peaks.iter_mut().zip([1, 2]) {
        *slot = if t == threads {
            row.run.peak
        } else {
            eprintln!("submerge {name} on {frames} frames, {t} thread(s) (peak memory) ...");
            run_on(t, "peak-")?.peak
        };
    }
    Ok(row)
}

/// The child process measuring `measured` on `files` with `threads` worker threads; its
/// outputs go into `dir`, their names after `prefix`.
fn child_command(
    (measured, screening): (Measured, Screening),
    a: &BenchArgs,
    files: &BenchFiles,
    dir: &Path,
    threads: usize,
    prefix: &str,
) -> Command {
    let out = |name: &str| dir.join(format!("{prefix}{name}"));
    let exe = std::env::current_exe().unwrap_or_else(|_| PathBuf::from("submerge"));
    let mut cmd = Command::new(exe);
    cmd.arg("--threads").arg(threads.to_string());
    let screening = screening.to_string();
    let descriptors = format!("bench={}", files.descriptors.display());
    let inputs = |cmd: &mut Command| {
        cmd.arg("--slam")
            .arg(&files.slam)
            .arg("--gt")
            .arg(&files.gt)
            .arg("--descriptors")
            .arg(&descriptors);
    };
    match measured {
        Measured::Evaluate => {
            cmd.arg("evaluate");
            inputs(&mut cmd);
            cmd.args(["--rules", "time,vpr,comb1,comb2", "--json"])
                .arg(out("submerge.json"))
                .args(["--screening", &screening, "--timings"])
                .arg(out("timings.json"));
        }
        Measured::VprEval => {
            cmd.arg("vpr-eval");
            inputs(&mut cmd);
            cmd.arg("--json").arg(out("vpr-eval.json"));
            cmd.args(["--screening", &screening, "--timings"])
                .arg(out("timings.json"));
            return cmd;
        }
        Measured::Join => {
            cmd.arg("join");
            inputs(&mut cmd);
            cmd.args(["--rule", "vpr", "--screening", &screening, "--threshold"])
                .arg(a.join_threshold.to_string())
                .arg("--out")
                .arg(out("join"))
                .arg("--timings")
                .arg(out("timings.json"));
        }
    }
    cmd.arg("--quiet");
    cmd
}

/// Runs a child (see [`run_child`]) that writes its `--timings` to `timings`: its peak is
/// the high-water mark the child recorded itself (`VmHWM`), since the kernel's `wait4`
/// figure also counts what the bench process held when it started the child, before its
/// `exec`.
fn run_timed(cmd: Command, name: &str, timings: &Path) -> Result<ChildRun> {
    let _ = std::fs::remove_file(timings);
    let mut run = run_child(cmd, name)?;
    let own = std::fs::read_to_string(timings)
        .ok()
        .and_then(|t| serde_json::from_str::<Timings>(&t).ok())
        .and_then(|t| t.peak_memory_bytes);
    run.peak = own.or(run.peak);
    Ok(run)
}

/// Runs a child to its end, failing with its error output when it fails.
fn run_child(mut cmd: Command, name: &str) -> Result<ChildRun> {
    let start = Instant::now();
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("cannot run submerge {name}"))?;
    let mut pipe = child.stderr.take().context("the child's error output")?;
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = std::io::Read::read_to_string(&mut pipe, &mut text);
        text
    });
    let (status, peak, cpu) = wait_with_usage(child)?;
    let wall = start.elapsed().as_secs_f64();
    let stderr = reader.join().unwrap_or_default();
    if !status.success() {
        bail!("submerge {name} failed: {}", stderr.trim());
    }
    Ok(ChildRun { wall, peak, cpu })
}

/// Waits for `child`; with its peak resident memory (bytes) and CPU seconds, from the
/// kernel's accounting of that one process (`wait4`).
#[cfg(target_os = "linux")]
fn wait_with_usage(child: std::process::Child) -> Result<(ExitStatus, Option<u64>, Option<f64>)> {
    use std::os::unix::process::ExitStatusExt;
    let pid = libc::pid_t::try_from(child.id()).context("process id")?;
    let mut status: libc::c_int = 0;
    // SAFETY: `rusage` is plain data, for which all zeros is a valid value.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: `pid` is our own child, which nothing else waits for; `status` and
        // `usage` are valid for writes for the duration of the call.
        let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
        if r == pid {
            break;
        }
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            return Err(e).context("waiting for the child");
        }
    }
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    let cpu = seconds(usage.ru_utime) + seconds(usage.ru_stime);
    // Linux reports the peak in kilobytes.
    let peak = u64::try_from(usage.ru_maxrss).ok().map(|kb| kb * 1024);
    Ok((ExitStatus::from_raw(status), peak, Some(cpu)))
}

/// Waits for `child` (no per-process accounting here).
#[cfg(not(target_os = "linux"))]
fn wait_with_usage(
    mut child: std::process::Child,
) -> Result<(ExitStatus, Option<u64>, Option<f64>)> {
    Ok((child.wait().context("waiting for the child")?, None, None))
}

/// `evaluate`'s timings, its AUC, and the NumPy baseline when `numpy`.
fn evaluate_details(
    a: &BenchArgs,
    files: &BenchFiles,
    dir: &Path,
    numpy: bool,
    row: &mut Row,
) -> Result<()> {
    let timings: Timings = serde_json::from_str(
        &std::fs::read_to_string(dir.join("timings.json")).context("reading the timings")?,
    )
    .context("parsing the timings")?;
    row.svpr = timings
        .stages
        .iter()
        .filter(|s| s.stage.starts_with("S_vpr "))
        .map(|s| s.seconds)
        .sum();
    row.gflops = 2.0 * a.dim as f64 * files.cross_pairs() / row.svpr / 1e9;
    row.rest = timings.total_seconds - row.svpr;
    row.stages = timings.stages;
    row.stats = summed(&timings.screenings);
    let ours = auc_of(&dir.join("submerge.json"))?;
    if numpy && row.frames <= a.numpy_max_frames {
        let b = numpy_baseline(a, files, dir)?;
        row.auc_diff = Some(
            ours.iter()
                .map(|(rule, v)| b.auc.get(rule).map_or(f64::INFINITY, |w| (v - w).abs()))
                .fold(0.0, f64::max),
        );
        row.baseline = Some(b);
    }
    Ok(())
}

/// Runs the NumPy/SciPy baseline on the files.
/// The NumPy baseline script: `given`, else `bench/numpy_baseline.py` of the repository
/// the executable sits in (`target/<profile>/submerge`), else of the current folder.
fn numpy_script(given: Option<&Path>) -> Result<PathBuf> {
    const SCRIPT: &str = "bench/numpy_baseline.py";
    if let Some(p) = given {
        if !p.is_file() {
            bail!(
                "{}: the NumPy baseline script (--numpy-script) is not a file",
                p.display()
            );
        }
        return Ok(p.to_path_buf());
    }
    let exe = std::env::current_exe().ok();
    let mut candidates: Vec<PathBuf> = exe
        .iter()
        .flat_map(|e| e.ancestors().skip(1).take(4).map(|d| d.join(SCRIPT)))
        .collect();
    candidates.push(PathBuf::from(SCRIPT));
    match candidates.iter().find(|p| p.is_file()) {
        Some(p) => Ok(p.clone()),
        None => bail!(
            "the NumPy baseline script {SCRIPT} is not beside the executable nor in the current folder (looked in {}): give --numpy-script PATH",
            candidates
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn numpy_baseline(a: &BenchArgs, files: &BenchFiles, dir: &Path) -> Result<Baseline> {
    let script = numpy_script(a.numpy_script.as_deref())?;
    eprintln!(
        "NumPy/SciPy baseline on {} frames ...",
        files.submap_frames.iter().sum::<usize>()
    );
    let np_json = dir.join("numpy.json");
    let out = Command::new(&a.python)
        .arg(&script)
        .arg("--slam")
        .arg(&files.slam)
        .arg("--gt")
        .arg(&files.gt)
        .arg("--descriptors")
        .arg(&files.descriptors)
        .arg("--json")
        .arg(&np_json)
        .env_remove("OPENBLAS_CORETYPE")
        .output()
        .with_context(|| format!("cannot run {}", a.python.display()))?;
    if !out.status.success() {
        bail!(
            "the NumPy baseline failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    serde_json::from_str(&std::fs::read_to_string(&np_json).context("reading the baseline's JSON")?)
        .context("parsing the baseline's JSON")
}

/// The AUC of every rule in an `evaluate --json` file.
fn auc_of(path: &Path) -> Result<Vec<(String, f64)>> {
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?,
    )?;
    let results = v["results"].as_array().context("results")?;
    Ok(results
        .iter()
        .map(|r| {
            (
                r["rule"].as_str().unwrap_or("").to_string(),
                r["auc"].as_f64().unwrap_or(f64::NAN),
            )
        })
        .collect())
}

/// The screenings of one run summed (one per descriptor; `None` without any).
fn summed(list: &[ScreeningStats]) -> Option<ScreeningStats> {
    let first = list.first()?;
    let mut total = ScreeningStats {
        kernel: first.kernel.clone(),
        submap_pairs: 0,
        screened: 0,
        candidates: 0,
        max_candidates: 0,
        rescreened: 0,
        rescreened_f64: 0,
    };
    for s in list {
        total.submap_pairs += s.submap_pairs;
        total.screened += s.screened;
        total.candidates += s.candidates;
        total.max_candidates = total.max_candidates.max(s.max_candidates);
        total.rescreened += s.rescreened;
        total.rescreened_f64 += s.rescreened_f64;
    }
    Some(total)
}

fn print_table(rows: &[Row], ceilings: &[(Kernel, f64)], threads: usize, half: bool) {
    print_preamble(rows, ceilings, threads, half);
    println!(
        "| frames | dims | submaps | screening | kernel | S_vpr s | GFLOP/s | of ceiling | vs first | candidates | rescreened | other steps s | total s | user+sys s | peak MB | peak MB 1 thread | peak MB 2 threads | NumPy s | NumPy peak MB | speed-up | memory | max AUC diff |"
    );
    println!(
        "|---:|---:|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    let mut first: Option<(usize, f64, Option<&Baseline>)> = None;
    for r in rows {
        if first.is_none_or(|f| f.0 != r.frames) {
            first = Some((r.frames, r.svpr, r.baseline.as_ref()));
        }
        let (_, first_svpr, baseline) = first.expect("set above");
        println!("{}", table_row(r, first_svpr, baseline, ceilings));
    }
    print_steps(rows);
}

/// The ceilings of the kernels, and what the columns of the table mean.
fn print_preamble(rows: &[Row], ceilings: &[(Kernel, f64)], threads: usize, half: bool) {
    println!(
        "product ceilings on {threads} threads (2048 x 2048 x D in 256 x 256 tiles, loaded \
         beforehand, no reduction):"
    );
    for (k, c) in ceilings {
        println!("- {k}: {c:.1} GFLOP/s");
    }
    if let Some(d) = rows.first().map(|r| r.dim) {
        let c = submerge_core::distances::fixed_order::throughput(d, 1.0);
        println!(
            "- fixed-order f32 ({}; vpr-eval with positions, 96 x 128 tiles): {c:.1} GFLOP/s",
            submerge_core::distances::fixed_order::kernel_name()
        );
    }
    if let Some(b) = rows.iter().find_map(|r| r.baseline.as_ref()) {
        println!(
            "NumPy's X @ X.T (its BLAS, same threads): {:.1} GFLOP/s",
            b.gemm_gflops
        );
    }
    println!("descriptors: {}", if half { "float16" } else { "float32" });
    println!(
        "GFLOP/s: 2 D x (frame pairs of different submaps) / S_vpr s, against the ceiling of the kernel that ran; \
         vs first: S_vpr of the first screening of the size / this one; candidates: frame pairs per submap pair \
         kept by the screening / measured exactly (bf16's narrowed by f32 dot products first; the most of one pair); rescreened: submap pairs screened again (of them in f64)"
    );
    println!(
        "total s, user+sys s and peak MB on {threads} threads; the peaks on 1 and 2 threads from runs of their own"
    );
    println!();
}

/// One row of the table: `r` against the first screening of its size (`first_svpr`) and
/// the NumPy `baseline` of that size.
fn table_row(
    r: &Row,
    first_svpr: f64,
    baseline: Option<&Baseline>,
    ceilings: &[(Kernel, f64)],
) -> String {
    let (np_s, np_mb, speed, mem, diff) = match baseline {
        Some(b) => (
            format!("{:.1}", b.total_seconds),
            mb(b.peak_memory_bytes),
            format!("{:.1}x", b.total_seconds / r.run.wall),
            r.run.peak.map_or("n/a".to_string(), |p| {
                format!("1/{:.0}", b.peak_memory_bytes as f64 / p as f64)
            }),
            r.auc_diff.map_or(String::new(), |d| format!("{d:.1e}")),
        ),
        None => Default::default(),
    };
    let kernel = r.stats.as_ref().map_or("-", |s| s.kernel.as_str());
    let ceiling = ceilings
        .iter()
        .find(|(k, _)| k.name() == kernel)
        .map(|c| c.1);
    let of = ceiling.map_or("n/a".to_string(), |c| {
        format!("{:.0}%", 100.0 * r.gflops / c)
    });
    let (cands, again) = r.stats.as_ref().map_or(Default::default(), |s| {
        let per_pair = |n: usize| n as f64 / s.submap_pairs.max(1) as f64;
        let (kept, measured) = (per_pair(s.screened), per_pair(s.candidates));
        (
            format!("{kept:.2} / {measured:.2} ({})", s.max_candidates),
            format!("{} ({})", s.rescreened, s.rescreened_f64),
        )
    });
    format!(
        "| {} | {} | {} | {} | {kernel} | {:.2} | {:.1} | {of} | {:.2}x | {cands} | {again} | {:.2} | {:.2} | {} | {np_s} | {np_mb} | {speed} | {mem} | {diff} |",
        r.frames,
        r.dim,
        r.submaps,
        r.screening,
        r.svpr,
        r.gflops,
        first_svpr / r.svpr,
        r.rest,
        r.run.wall,
        cpu_and_peaks(r),
    )
}

/// Seconds of every step, one column per size.
fn print_steps(rows: &[Row]) {
    println!();
    print!("| step |");
    for r in rows {
        print!(" {} frames, {} |", r.frames, r.screening);
    }
    println!();
    println!("|---|{}", "---:|".repeat(rows.len()));
    let Some(first) = rows.first() else { return };
    for (k, step) in first.stages.iter().enumerate() {
        // The refinement step names its number of candidates: give it per size.
        let name = if step.stage.starts_with("exact distances") {
            "exact distances of the candidate pairs (within S_vpr)"
        } else {
            step.stage.as_str()
        };
        print!("| {name} |");
        for r in rows {
            match r.stages.get(k) {
                Some(x) if x.stage.starts_with("exact distances") => {
                    let count = x.stage.split_whitespace().nth(3).unwrap_or("?");
                    print!(" {:.3} ({count} pairs) |", x.seconds);
                }
                Some(x) => print!(" {:.3} |", x.seconds),
                None => print!(" |"),
            }
        }
        println!();
    }
}

/// The table of `--command vpr-eval` or `join`: seconds and peak memory.
fn print_command_table(rows: &[Row], measured: Measured, a: &BenchArgs, threads: usize) {
    match measured {
        Measured::VprEval => println!("submerge vpr-eval --slam (multi mode, exact thresholds)"),
        _ => println!(
            "submerge join --rule vpr --threshold {} (with the trade-off over thresholds)",
            a.join_threshold
        ),
    }
    println!(
        "descriptors: {}; total s, user+sys s and peak MB on {threads} threads; the peaks on 1 and 2 threads from runs of their own",
        if a.half { "float16" } else { "float32" }
    );
    println!();
    println!(
        "| frames | dims | submaps | screening | total s | user+sys s | peak MB | peak MB 1 thread | peak MB 2 threads |"
    );
    println!("|---:|---:|---:|---|---:|---:|---:|---:|---:|");
    for r in rows {
        println!(
            "| {} | {} | {} | {} | {:.2} | {} |",
            r.frames,
            r.dim,
            r.submaps,
            r.screening,
            r.run.wall,
            cpu_and_peaks(r)
        );
    }
}

/// The cells `user+sys s | peak MB | peak MB 1 thread | peak MB 2 threads` of a row.
fn cpu_and_peaks(r: &Row) -> String {
    format!(
        "{} | {} | {} | {}",
        r.run.cpu.map_or("n/a".to_string(), |c| format!("{c:.2}")),
        mb_or_na(r.run.peak),
        mb_or_na(r.peaks[0]),
        mb_or_na(r.peaks[1])
    )
}
