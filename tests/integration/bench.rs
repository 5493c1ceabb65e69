//! `submerge bench`, its generated inputs, `evaluate --timings`, memory-mapped descriptors,
//! and the NumPy/SciPy baseline as an independent implementation of the whole pipeline.

use std::path::Path;
use std::process::Command;

use submerge_cli::timings::Timings;
use submerge_core::bench::{BenchSize, write_bench_inputs};
use submerge_core::descriptors::Storage;
use submerge_core::evaluate::{EvaluateOptions, evaluate_files};
use submerge_core::input::descriptors::read_descriptor_file;
use submerge_core::input::npy::npy_bytes;
use submerge_core::progress::NoProgress;
use submerge_core::run::RunFiles;

use crate::util::{Cli, TestDir, run_err, run_ok, s, stderr};

fn size(frames: usize, dim: usize, submaps: usize, half: bool) -> BenchSize {
    BenchSize {
        frames,
        dim,
        submaps,
        half,
        seed: 3,
    }
}

fn files_of(b: &submerge_core::bench::BenchFiles) -> RunFiles {
    let mut files = RunFiles::new(&b.slam, Some(b.gt.clone()));
    files.descriptors = vec![("bench".into(), b.descriptors.clone())];
    files
}

#[test]
fn generated_inputs_read_back_with_the_sizes_asked_for() {
    let dir = TestDir::new();
    let b = write_bench_inputs(dir.path(), &size(3000, 24, 40, false), &NoProgress).unwrap();
    assert_eq!(b.submap_frames.len(), 40);
    assert_eq!(b.submap_frames.iter().sum::<usize>(), 3000);
    let n = 3000.0f64;
    let within: f64 = b.submap_frames.iter().map(|&w| (w * w) as f64).sum();
    assert_eq!(b.cross_pairs(), (n * n - within) / 2.0);
    let file = read_descriptor_file(&b.descriptors).unwrap();
    assert!(file.matrix.is_mapped());
    assert_eq!((file.matrix.rows(), file.matrix.dim()), (3000, 24));
    let e = evaluate_files(&files_of(&b), &EvaluateOptions::default(), &NoProgress).unwrap();
    assert_eq!(e.evaluation.submaps.len(), 40);
    assert_eq!(e.run.frames_without_gt, 0);
    // Not trivial: revisits join submaps (A_gt has off-diagonal entries), excursions and
    // the distance driven while lost keep several ground-truth classes apart.
    let classes: std::collections::BTreeSet<usize> =
        e.evaluation.gt_class.iter().copied().collect();
    assert!(classes.len() > 1 && classes.len() < 40, "{classes:?}");
    for r in &e.evaluation.results {
        assert!(r.auc > 0.0 && r.auc < 1.0, "{} {}", r.rule, r.auc);
    }
    // The same seed gives the same bytes.
    let again = TestDir::new();
    let c = write_bench_inputs(again.path(), &size(3000, 24, 40, false), &NoProgress).unwrap();
    for (x, y) in [
        (&b.slam, &c.slam),
        (&b.gt, &c.gt),
        (&b.descriptors, &c.descriptors),
    ] {
        assert_eq!(std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
    }
}

#[test]
fn half_precision_files_are_mapped_and_give_the_results_of_their_values_in_single() {
    let dir = TestDir::new();
    let b = write_bench_inputs(dir.path(), &size(1500, 40, 20, true), &NoProgress).unwrap();
    let file = read_descriptor_file(&b.descriptors).unwrap();
    assert!(file.matrix.is_mapped());
    assert!(matches!(
        file.matrix.as_dense().unwrap().storage(),
        Storage::F16(_)
    ));
    // The same values as float32, in a second file.
    let values: Vec<u8> = (0..file.matrix.rows())
        .flat_map(|r| file.matrix.as_dense().unwrap().row_f64(r))
        .flat_map(|x| (x as f32).to_le_bytes())
        .collect();
    let f32_path = dir.path().join("single.npy");
    std::fs::write(&f32_path, npy_bytes("<f4", false, "(1500, 40)", &values)).unwrap();
    let half = evaluate_files(&files_of(&b), &EvaluateOptions::default(), &NoProgress).unwrap();
    let mut single_files = files_of(&b);
    single_files.descriptors = vec![("bench".into(), f32_path)];
    let single = evaluate_files(&single_files, &EvaluateOptions::default(), &NoProgress).unwrap();
    for (x, y) in half.evaluation.s_vpr.iter().zip(&single.evaluation.s_vpr) {
        assert_eq!(x.1.distances, y.1.distances);
        assert_eq!(x.1.pairs, y.1.pairs);
    }
}

#[test]
fn files_that_cannot_be_used_in_place_are_read_into_memory() {
    let dir = TestDir::new();
    // Fortran order and big-endian data cannot be mapped; both still read correctly.
    let data: Vec<u8> = [1.0f32, 4.0, 2.0, 5.0, 3.0, 6.0]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let p = dir.path().join("f.npy");
    std::fs::write(&p, npy_bytes("<f4", true, "(2, 3)", &data)).unwrap();
    let m = read_descriptor_file(&p).unwrap().matrix;
    assert!(!m.is_mapped());
    assert_eq!(m.as_dense().unwrap().row_f64(1), vec![4.0, 5.0, 6.0]);
    let data: Vec<u8> = [1.0f64, 2.0].iter().flat_map(|v| v.to_be_bytes()).collect();
    let p = dir.path().join("b.npy");
    std::fs::write(&p, npy_bytes(">f8", false, "(1, 2)", &data)).unwrap();
    let m = read_descriptor_file(&p).unwrap().matrix;
    assert!(!m.is_mapped());
    assert_eq!(m.as_dense().unwrap().row_f64(0), vec![1.0, 2.0]);
    // A mapped file with bytes missing or left over is an error, as when it is read.
    let short = npy_bytes("<f4", false, "(2, 3)", &data[..12]);
    let p = dir.path().join("short.npy");
    std::fs::write(&p, short).unwrap();
    let e = read_descriptor_file(&p).unwrap_err().to_string();
    assert!(e.contains("truncated"), "{e}");
    let long = npy_bytes("<f4", false, "(1, 1)", &[0u8; 8]);
    let p = dir.path().join("long.npy");
    std::fs::write(&p, long).unwrap();
    let e = read_descriptor_file(&p).unwrap_err().to_string();
    assert!(e.contains("more data than its header"), "{e}");
}

#[test]
fn evaluate_writes_the_time_of_every_step_and_the_peak_memory() {
    let dir = TestDir::new();
    let b = write_bench_inputs(dir.path(), &size(800, 16, 10, false), &NoProgress).unwrap();
    let timings = dir.path().join("t.json");
    let evaluate = |more: &[&str]| {
        Cli::run("evaluate", &b.slam, &b.gt)
            .method("net", &b.descriptors)
            .arg("--quiet")
            .args_from(more)
            .ok();
    };
    evaluate(&["--timings", s(&timings)]);
    let t: Timings = serde_json::from_str(&std::fs::read_to_string(&timings).unwrap()).unwrap();
    let names: Vec<&str> = t.stages.iter().map(|x| x.stage.as_str()).collect();
    for want in [
        "read trajectory",
        "read ground truth",
        "read descriptors",
        "ground-truth adjacency",
        "S_vpr net",
        "rules and sweep",
        "write outputs",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    let steps: f64 = t.stages.iter().map(|x| x.seconds).sum();
    assert!(t.total_seconds > 0.0 && t.threads >= 1);
    assert!(
        steps <= 2.0 * t.total_seconds + 1e-3,
        "{steps} vs {}",
        t.total_seconds
    );
    if cfg!(target_os = "linux") {
        assert!(t.peak_memory_bytes.unwrap() > 1 << 20);
    }
    // The kernel that ran, and what it screened; every screening gives the same bytes.
    // (`auto` measures int16 against f32 in each process: where the two are close, the
    // child may decide otherwise than this process.)
    use submerge_core::distances::{Kernel, Screening};
    use submerge_core::kernels::integer::Isa;
    let auto = Screening::Auto.kernel();
    let int16 = Kernel::Int16(Isa::detected());
    let allowed: Vec<&str> = match auto {
        Kernel::Bf16Amx => vec![auto.name()],
        _ => vec![Kernel::F32.name(), int16.name()],
    };
    let ran = t.screening.as_deref().unwrap_or_default();
    assert!(allowed.contains(&ran), "{ran} not in {allowed:?}");
    assert_eq!(t.screenings.len(), 1);
    assert!(t.screenings[0].submap_pairs == 45 && t.screenings[0].candidates >= 45);
    let json = |screening: &str| {
        let path = dir.path().join(format!("{screening}.json"));
        evaluate(&["--screening", screening, "--json", s(&path)]);
        std::fs::read(path).unwrap()
    };
    let f64 = json("f64");
    for screening in ["auto", "bf16", "int8", "int16", "f32"] {
        assert!(json(screening) == f64, "--screening {screening}");
    }
}

#[test]
fn bench_prints_a_row_per_size_and_screening_against_the_ceiling() {
    let out = run_ok(&[
        "bench",
        "--frames",
        "600,900",
        "--dim",
        "8",
        "--submaps",
        "6",
        "--screening",
        "f32,bf16",
        "--ceiling-seconds",
        "0.01",
        "--quiet",
    ]);
    assert!(
        out.contains("product ceilings") && out.contains("- f32: "),
        "{out}"
    );
    let bf16 = if submerge_core::kernels::amx::available() {
        "bf16-amx"
    } else {
        "bf16-emulated"
    };
    assert!(out.contains(&format!("- {bf16}: ")), "{out}");
    let rows: Vec<&str> = out.lines().filter(|l| l.starts_with("| ")).collect();
    assert!(
        rows[0].starts_with("| frames | dims | submaps | screening | kernel |"),
        "{out}"
    );
    assert!(rows[1].starts_with("| 600 | 8 | 6 | f32 | f32 |"), "{out}");
    assert!(
        rows[2].starts_with(&format!("| 600 | 8 | 6 | bf16 | {bf16} |")),
        "{out}"
    );
    assert!(rows[3].starts_with("| 900 | 8 | 6 | f32 | f32 |"), "{out}");
    // the first screening of a size is the baseline of the speed-up column
    assert_eq!(rows[1].split('|').nth(9).unwrap().trim(), "1.00x", "{out}");
    // the peak memory on 1 and on 2 threads, each from a run of its own
    assert!(
        rows[0].contains("| user+sys s | peak MB | peak MB 1 thread | peak MB 2 threads |"),
        "{out}"
    );
    if cfg!(target_os = "linux") {
        for row in &rows[1..5] {
            for column in [15, 16, 17] {
                assert!(megabytes(row, column) > 1.0, "{row}");
            }
        }
    }
    // and the seconds of every step, one column per size and screening
    assert!(
        rows[5].starts_with("| step | 600 frames, f32 | 600 frames, bf16 | 900 frames, f32 |"),
        "{out}"
    );
    assert!(
        rows.iter().any(|r| r.starts_with("| S_vpr bench |")),
        "{out}"
    );
    assert!(
        rows.iter().any(|r| r.starts_with("| read trajectory |")),
        "{out}"
    );
}

fn megabytes(row: &str, k: usize) -> f64 {
    let cell = row.split('|').nth(k).unwrap_or("").trim();
    cell.parse()
        .unwrap_or_else(|_| panic!("column {k} of {row}"))
}

#[test]
fn bench_measures_the_peak_memory_of_vpr_eval_and_join() {
    for (command, extra) in [("vpr-eval", None), ("join", Some("0.05"))] {
        let mut args = vec![
            "bench",
            "--command",
            command,
            "--frames",
            "700",
            "--dim",
            "8",
            "--submaps",
            "6",
            "--quiet",
        ];
        if let Some(t) = extra {
            args.extend(["--join-threshold", t]);
        }
        let out = run_ok(&args);
        assert!(out.contains(&format!("submerge {command}")), "{out}");
        let rows: Vec<&str> = out.lines().filter(|l| l.starts_with("| ")).collect();
        assert_eq!(
            rows[0],
            "| frames | dims | submaps | screening | total s | user+sys s | peak MB | peak MB 1 thread | peak MB 2 threads |",
            "{out}"
        );
        assert!(rows[1].starts_with("| 700 | 8 | 6 | auto |"), "{out}");
        if cfg!(target_os = "linux") {
            for column in [7, 8, 9] {
                assert!(megabytes(rows[1], column) > 1.0, "{out}");
            }
        }
    }
    let e = run_err(&["bench", "--command", "report", "--frames", "700"]);
    assert!(
        stderr(&e).contains("expected evaluate, vpr-eval or join"),
        "{}",
        stderr(&e)
    );
}

/// Whether `python3` can import NumPy and SciPy (the baseline's tests skip otherwise, and
/// fail under `SUBMERGE_REQUIRE_ORACLES`).
fn numpy_available() -> bool {
    crate::util::python_imports("numpy, scipy", "pip install numpy scipy")
}

#[test]
fn the_numpy_baseline_gives_the_same_auc_as_evaluate() {
    if !numpy_available() {
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/numpy_baseline.py");
    for (seed, frames, submaps) in [(3u64, 1200usize, 15usize), (4, 2000, 30)] {
        let dir = TestDir::new();
        let mut sz = size(frames, 32, submaps, false);
        sz.seed = seed;
        let b = write_bench_inputs(dir.path(), &sz, &NoProgress).unwrap();
        let json = dir.path().join("np.json");
        let out = Command::new("python3")
            .arg(&script)
            .args(["--slam", s(&b.slam), "--gt", s(&b.gt)])
            .args([
                "--descriptors",
                s(&b.descriptors),
                "--json",
                s(&json),
                "--float64",
            ])
            .env_remove("OPENBLAS_CORETYPE")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let np: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let e = evaluate_files(&files_of(&b), &EvaluateOptions::default(), &NoProgress).unwrap();
        assert_eq!(np["submaps"], submaps);
        for r in &e.evaluation.results {
            let theirs = np["auc"][r.rule.to_string()].as_f64().unwrap();
            // In double precision the baseline's distances are ours to rounding; its sums of
            // weights are floating point, ours exact integers.
            assert!(
                (r.auc - theirs).abs() < 1e-9,
                "{}: {} vs {theirs}",
                r.rule,
                r.auc
            );
        }
    }
}

#[test]
fn a_missing_numpy_script_is_named_before_any_work() {
    let dir = TestDir::new();
    let script = dir.join("nowhere/numpy_baseline.py");
    let out = Cli::new("bench")
        .flag("--frames", 500)
        .flag("--dim", 8)
        .arg("--numpy")
        .path("--numpy-script", &script)
        .path("--dir", &dir.join("inputs"))
        .err();
    let e = stderr(&out);
    assert!(
        e.contains(
            "nowhere/numpy_baseline.py: the NumPy baseline script (--numpy-script) is not a file"
        ),
        "{e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(
        !dir.join("inputs").exists(),
        "inputs were generated before the check"
    );
}
