//! `submerge bench`: generate inputs of the sizes asked for, run `evaluate` on them in a
//! child process (so its peak memory is its own), run the NumPy/SciPy baseline on the same
//! files when asked, and print one table.

use std::path::Path;
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use serde::Deserialize;
use submerge::bench::{BenchSize, Timings, write_bench_inputs};
use submerge::distances::kernel::gemm_throughput;

use super::args::BenchArgs;
use super::progress::Bar;

/// What the baseline script prints as JSON.
#[derive(Debug, Deserialize)]
struct Baseline {
    total_seconds: f64,
    peak_memory_bytes: u64,
    gemm_gflops: f64,
    auc: std::collections::BTreeMap<String, f64>,
}

/// One row of the table.
struct Row {
    frames: usize,
    dim: usize,
    submaps: usize,
    svpr: f64,
    gflops: f64,
    rest: f64,
    stages: Vec<submerge::bench::StageTime>,
    total: f64,
    peak: Option<u64>,
    baseline: Option<Baseline>,
    auc_diff: Option<f64>,
}

fn mb(bytes: u64) -> String {
    format!("{:.0}", bytes as f64 / (1 << 20) as f64)
}

/// Runs `bench`.
pub fn run(a: &BenchArgs, threads: Option<usize>) -> Result<()> {
    let sizes: Vec<usize> = a
        .frames
        .split(',')
        .map(|s| {
            s.trim()
                .replace('_', "")
                .parse::<usize>()
                .ok()
                .filter(|&n| n >= 2)
                .with_context(|| format!("--frames {s:?}: expected frame counts of at least 2"))
        })
        .collect::<Result<_>>()?;
    if a.dim == 0 || a.submaps < 2 {
        bail!("--dim must be positive and --submaps at least 2");
    }
    if a.numpy && !a.numpy_script.is_file() {
        bail!(
            "{}: the NumPy baseline script is missing (run from the repository root, or give --numpy-script)",
            a.numpy_script.display()
        );
    }
    let exe = std::env::current_exe().context("cannot find the submerge executable")?;
    let (root, temporary) = match &a.dir {
        Some(d) => (d.clone(), false),
        None => (
            std::env::temp_dir().join(format!("submerge-bench-{}", std::process::id())),
            true,
        ),
    };
    let threads_now = rayon::current_num_threads();
    eprintln!(
        "measuring the f32 GEMM ceiling on {threads_now} threads ({} s) ...",
        a.ceiling_seconds
    );
    let ceiling = gemm_throughput(a.dim, a.ceiling_seconds);
    let mut rows = Vec::new();
    let result = (|| -> Result<()> {
        for &frames in &sizes {
            let dir = root.join(format!("n{frames}-d{}", a.dim));
            let size = BenchSize {
                frames,
                dim: a.dim,
                submaps: a.submaps.min(frames),
                half: a.half,
                seed: a.seed,
            };
            eprintln!(
                "generating {frames} frames x {} dimensions in {} ...",
                a.dim,
                dir.display()
            );
            let files = write_bench_inputs(&dir, &size, &Bar::new(a.quiet))?;
            let json = dir.join("submerge.json");
            let timings_path = dir.join("timings.json");
            let mut cmd = Command::new(&exe);
            if let Some(t) = threads {
                cmd.arg("--threads").arg(t.to_string());
            }
            cmd.arg("evaluate")
                .arg("--slam")
                .arg(&files.slam)
                .arg("--gt")
                .arg(&files.gt)
                .arg("--descriptors")
                .arg(format!("bench={}", files.descriptors.display()))
                .arg("--rules")
                .arg("time,vpr,comb1,comb2")
                .arg("--json")
                .arg(&json)
                .arg("--timings")
                .arg(&timings_path)
                .arg("--quiet");
            eprintln!("submerge evaluate on {frames} frames ...");
            let start = Instant::now();
            let out = cmd.output().context("cannot run submerge evaluate")?;
            let wall = start.elapsed().as_secs_f64();
            if !out.status.success() {
                bail!(
                    "submerge evaluate failed: {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                );
            }
            let timings: Timings = serde_json::from_str(
                &std::fs::read_to_string(&timings_path).context("reading the timings")?,
            )
            .context("parsing the timings")?;
            let svpr: f64 = timings
                .stages
                .iter()
                .filter(|s| s.stage.starts_with("S_vpr "))
                .map(|s| s.seconds)
                .sum();
            let ours = auc_of(&json)?;
            let baseline = if a.numpy && frames <= a.numpy_max_frames {
                eprintln!("NumPy/SciPy baseline on {frames} frames ...");
                let np_json = dir.join("numpy.json");
                let out = Command::new(&a.python)
                    .arg(&a.numpy_script)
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
                let b: Baseline = serde_json::from_str(
                    &std::fs::read_to_string(&np_json).context("reading the baseline's JSON")?,
                )
                .context("parsing the baseline's JSON")?;
                Some(b)
            } else {
                None
            };
            let auc_diff = baseline.as_ref().map(|b| {
                ours.iter()
                    .map(|(rule, v)| b.auc.get(rule).map_or(f64::INFINITY, |w| (v - w).abs()))
                    .fold(0.0, f64::max)
            });
            rows.push(Row {
                frames,
                dim: a.dim,
                submaps: files.submap_frames.len(),
                svpr,
                gflops: 2.0 * a.dim as f64 * files.cross_pairs() / svpr / 1e9,
                rest: timings.total_seconds - svpr,
                stages: timings.stages.clone(),
                total: wall,
                peak: timings.peak_memory_bytes,
                baseline,
                auc_diff,
            });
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
    print_table(&rows, ceiling, threads_now, a.half);
    Ok(())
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

fn print_table(rows: &[Row], ceiling: f64, threads: usize, half: bool) {
    println!(
        "f32 GEMM ceiling on {threads} threads (matrixmultiply, 2048 x 2048 x D in 256 x 256 tiles, \
         no reduction): {ceiling:.1} GFLOP/s"
    );
    if let Some(b) = rows.iter().find_map(|r| r.baseline.as_ref()) {
        println!(
            "NumPy's X @ X.T (its BLAS, same threads): {:.1} GFLOP/s",
            b.gemm_gflops
        );
    }
    println!("descriptors: {}", if half { "float16" } else { "float32" });
    println!();
    println!(
        "| frames | dims | submaps | S_vpr s | GFLOP/s | of ceiling | other steps s | total s | peak MB | NumPy s | NumPy peak MB | speed-up | memory | max AUC diff |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let peak = r.peak.map_or("n/a".to_string(), mb);
        let (np_s, np_mb, speed, mem, diff) = match &r.baseline {
            Some(b) => (
                format!("{:.1}", b.total_seconds),
                mb(b.peak_memory_bytes),
                format!("{:.1}x", b.total_seconds / r.total),
                r.peak.map_or("n/a".to_string(), |p| {
                    format!("1/{:.0}", b.peak_memory_bytes as f64 / p as f64)
                }),
                format!("{:.1e}", r.auc_diff.unwrap_or(f64::NAN)),
            ),
            None => Default::default(),
        };
        println!(
            "| {} | {} | {} | {:.2} | {:.1} | {:.0}% | {:.2} | {:.2} | {peak} | {np_s} | {np_mb} | {speed} | {mem} | {diff} |",
            r.frames,
            r.dim,
            r.submaps,
            r.svpr,
            r.gflops,
            100.0 * r.gflops / ceiling,
            r.rest,
            r.total,
        );
    }
    // Seconds of every step, one column per size.
    println!();
    print!("| step |");
    for r in rows {
        print!(" {} frames |", r.frames);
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
