//! The command line: one clear line on bad input, no output file left behind, the same
//! bytes on every run and for any thread count.

use std::path::Path;

use crate::util::{Cli, RunOnDisk, run_ok};

/// A small valid run in a folder of its own: 3 submaps, 9 frames, TUM ground truth, 2-D
/// descriptors named `d`.
fn small_run() -> RunOnDisk {
    let gap = |k: usize| if k >= 3 { 2.0 } else { 0.0 } + if k >= 6 { 2.0 } else { 0.0 };
    let times: Vec<f64> = (0..9).map(|k| k as f64 * 0.5 + gap(k)).collect();
    let submaps: Vec<i64> = (0..9).map(|k| k / 3).collect();
    let x = [0.0, 1.0, 2.0, 30.0, 31.0, 32.0, 2.5, 3.0, 60.0];
    let rows: Vec<Vec<f64>> = (0..9).map(|k| vec![1.0, k as f64 * 0.1 + 0.05]).collect();
    RunOnDisk::temp(&times, &submaps, &x).with_descriptors("d", &rows)
}

/// `evaluate --slam SLAM --gt GT --descriptors SPEC`.
fn evaluate(slam: &Path, gt: &Path, spec: &str) -> Cli {
    Cli::run("evaluate", slam, gt).descriptors([spec])
}

/// Runs a failing evaluate and checks the one-line message and that --json was not written.
fn expect_error(dir: &Path, cli: Cli, needle: &str) {
    let json = dir.join("should-not-exist.json");
    cli.json(&json).fails_with(needle, &json);
}

#[test]
fn json_is_byte_identical_across_runs_and_threads() {
    let run = small_run();
    let mut outputs = Vec::new();
    for threads in ["1", "2", "2"] {
        let json = run.join(format!("r{}.json", outputs.len()));
        run.command("evaluate")
            .flag("--threads", threads)
            .json(&json)
            .ok();
        outputs.push(std::fs::read(&json).unwrap());
    }
    assert_eq!(outputs[0], outputs[1]);
    assert_eq!(outputs[1], outputs[2]);
    let v: serde_json::Value = serde_json::from_slice(&outputs[0]).unwrap();
    assert_eq!(v["frames"], 9);
    assert_eq!(v["submaps"], 3);
    assert_eq!(v["results"].as_array().unwrap().len(), 4);
}

#[test]
fn an_earlier_output_survives_a_failed_run() {
    let run = small_run();
    let json = run.join("out.json");
    std::fs::write(&json, "earlier result").unwrap();
    run.command_without_descriptors("evaluate")
        .method("d", &run.join("missing.npy"))
        .json(&json)
        .err();
    assert_eq!(std::fs::read_to_string(&json).unwrap(), "earlier result");
    run.command("evaluate").json(&json).ok();
    assert!(std::fs::read_to_string(&json).unwrap().starts_with('{'));
    let leftovers: Vec<_> = std::fs::read_dir(&run.dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "no temporary files left");
}

#[test]
fn bad_inputs_get_one_clear_line() {
    let run = small_run();
    let d = run.dir.as_path();
    let (slam, gt, desc) = (&run.slam, &run.gt, &run.descriptors[0].1);
    let spec = format!("d={}", desc.display());

    // a missing trajectory
    let missing = d.join("nope.txt");
    expect_error(d, evaluate(&missing, gt, &spec), "nope.txt: cannot read");

    // a malformed line
    let bad = run.write("bad.txt", "0 0 0 0 0 0 0 1 0\n1 0 zero 0 0 0 0 1 1\n");
    expect_error(
        d,
        evaluate(&bad, gt, &spec),
        "bad.txt:2: column 3 (ty): expected a number, found \"zero\"",
    );

    // an empty file
    let empty = run.write("empty.txt", "");
    expect_error(d, evaluate(&empty, gt, &spec), "no data lines");

    // a single submap
    let one = run.write("one.txt", "0 0 0 0 0 0 0 1 4\n0.5 0 0 0 0 0 0 1 4\n");
    let one_desc = run.npy("one.npy", &[vec![1.0], vec![2.0]]);
    expect_error(
        d,
        Cli::run("evaluate", &one, gt).method("d", &one_desc),
        "at least two are needed",
    );

    // duplicate timestamps: the first row is kept, so this run has one submap left
    let dup = run.write("dup.txt", "0 0 0 0 0 0 0 1 0\n0 0 0 0 0 0 0 1 1\n");
    let dup_desc = run.npy("dup.npy", &[vec![1.0]]);
    expect_error(
        d,
        Cli::run("evaluate", &dup, gt).method("d", &dup_desc),
        "dup.txt: the run has 1 submap with ground truth",
    );

    // descriptor rows that do not match the frames
    let short = run.npy("short.npy", &vec![vec![1.0, 0.0]; 5]);
    expect_error(
        d,
        Cli::run("evaluate", slam, gt).method("d", &short),
        "short.npy: expected one descriptor row per trajectory frame (9 frames), found 5 rows",
    );

    // NaN descriptors
    let mut rows = vec![vec![1.0, 0.5]; 9];
    rows[4][1] = f64::NAN;
    let nan = run.npy("nan.npy", &rows);
    expect_error(
        d,
        Cli::run("evaluate", slam, gt).method("d", &nan),
        "nan.npy: row 4, column 1",
    );

    // an all-zero descriptor (a blank image) is no error: cosine distance 1 to every frame
    let mut rows = vec![vec![1.0, 0.5]; 9];
    rows[2] = vec![0.0, 0.0];
    let zero = run.npy("zero.npy", &rows);
    let with_zero = Cli::run("evaluate", slam, gt).method("d", &zero);
    with_zero.ok();
    // ... nor under the euclidean metric
    with_zero.flag("--metric", "euclidean").ok();

    // a file that is not NumPy, and a truncated one
    let text = run.write("text.npy", "just some text\n");
    expect_error(
        d,
        Cli::run("evaluate", slam, gt).method("d", &text),
        "expected a NumPy .npy array",
    );
    let full = std::fs::read(desc).unwrap();
    let cut = d.join("cut.npy");
    std::fs::write(&cut, &full[..full.len() - 8]).unwrap();
    expect_error(
        d,
        Cli::run("evaluate", slam, gt).method("d", &cut),
        "truncated",
    );

    // ground truth on another clock
    let far = run.write("far.txt", "1000 0 0 0 0 0 0 1\n1001 0 0 0 0 0 0 1\n");
    expect_error(
        d,
        evaluate(slam, &far, &spec),
        "covers none of the trajectory's 9 frames (trajectory 0 .. 8 s, ground truth 1000 .. 1001 s;",
    );

    // bad parameters and rules
    expect_error(
        d,
        run.command("evaluate").flag("--rules", "time,sometimes"),
        "unknown rule \"sometimes\"",
    );
    expect_error(
        d,
        run.command("evaluate").flag("--eps-dist", "-1"),
        "--eps-dist: expected a positive number",
    );
    expect_error(
        d,
        evaluate(slam, gt, "=x.npy").flag("--rules", "vpr"),
        "expected NAME=PATH",
    );

    // an output path that cannot be written
    let e = run
        .command("evaluate")
        .json(&d.join("no-such-folder/out.json"))
        .err_text();
    assert!(e.contains("out.json: cannot write"), "{e}");
}

#[test]
fn partial_ground_truth_warns_with_counts_and_tracked_fraction() {
    let run = small_run();
    // ground truth for the first six frames only
    let mut gt = String::new();
    for k in 0..6 {
        let t = k as f64 * 0.5 + if k >= 3 { 2.0 } else { 0.0 };
        gt.push_str(&format!("{t} {k} 0 0 0 0 0 1\n"));
    }
    let gt = run.write("part.txt", &gt);
    let images: String = (0..36).map(|k| format!("{}\n", k as f64 * 0.25)).collect();
    let images = run.write("times.txt", &images);
    let json = run.join("o.json");
    let (stdout, e) = Cli::run("evaluate", &run.slam, &gt)
        .method("d", &run.descriptors[0].1)
        .path("--frame-times", &images)
        .json(&json)
        .ok_with_stderr();
    assert!(
        e.contains("warning: 3 of 9 frames have no ground truth"),
        "{e}"
    );
    assert!(stdout.contains("tracked: 25.0% of the images"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["frames"], 6);
    assert_eq!(v["frames_total"], 9);
    assert_eq!(v["frames_without_gt"], 3);
    assert_eq!(v["submaps"], 2);
    assert_eq!(v["tracked_fraction"], 0.25);
}

#[test]
fn time_rule_alone_needs_no_descriptors() {
    let run = small_run();
    let json = run.join("t.json");
    run.command_without_descriptors("evaluate").json(&json).ok();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let results = v["results"].as_array().unwrap();
    assert_eq!(results.len(), 1);
    assert_eq!(results[0]["rule"], "time");
    let e = run
        .command_without_descriptors("evaluate")
        .flag("--rules", "vpr")
        .err_text();
    assert!(e.contains("need descriptors"), "{e}");
}

#[test]
fn more_bad_inputs_get_one_clear_line() {
    use submerge_core::input::npy::npy_bytes;
    let run = small_run();
    let d = run.dir.as_path();
    let (slam, gt, desc) = (&run.slam, &run.gt, &run.descriptors[0].1);
    let evaluate = |gt: &Path, p: &Path| Cli::run("evaluate", slam, gt).method("d", p);

    // infinite descriptor values
    let mut rows = vec![vec![1.0, 0.5]; 9];
    rows[7][0] = f64::INFINITY;
    let inf = run.npy("inf.npy", &rows);
    expect_error(
        d,
        evaluate(gt, &inf),
        "inf.npy: row 7, column 0: expected finite",
    );

    // an unsupported dtype
    let ints = d.join("ints.npy");
    std::fs::write(&ints, npy_bytes("<i8", false, "(9, 2)", &[0u8; 144])).unwrap();
    expect_error(
        d,
        evaluate(gt, &ints),
        "ints.npy: expected float16, float32 or float64 descriptors, found dtype <i8",
    );

    // a truncated .npz, and an .npz whose descriptors array is cut short
    let times: Vec<u8> = (0..9)
        .flat_map(|k| {
            let t =
                k as f64 * 0.5 + if k >= 3 { 2.0 } else { 0.0 } + if k >= 6 { 2.0 } else { 0.0 };
            t.to_le_bytes()
        })
        .collect();
    let full_desc = std::fs::read(desc).unwrap();
    let npz = |name: &str, descriptors: &[u8]| {
        use std::io::Write;
        let p = d.join(name);
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&p).unwrap());
        let opts = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Stored);
        zip.start_file("descriptors.npy", opts).unwrap();
        zip.write_all(descriptors).unwrap();
        zip.start_file("timestamps.npy", opts).unwrap();
        zip.write_all(&npy_bytes("<f8", false, "(9,)", &times))
            .unwrap();
        zip.finish().unwrap();
        p
    };
    let good = npz("good.npz", &full_desc);
    evaluate(gt, &good).ok();
    let bytes = std::fs::read(&good).unwrap();
    let cut = d.join("cut.npz");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    expect_error(
        d,
        evaluate(gt, &cut),
        "cut.npz: expected a NumPy .npz archive, found a broken zip file",
    );
    let short = npz("short.npz", &full_desc[..full_desc.len() - 16]);
    expect_error(d, evaluate(gt, &short), "short.npz[descriptors]: truncated");

    // a ground-truth line that is too short
    let bad_gt = run.write("short_gt.txt", "0 0 0 0 0 0 0 1\n0.5 0 0 0\n");
    expect_error(d, evaluate(&bad_gt, desc), "short_gt.txt:2:");

    // a missing descriptor file
    expect_error(
        d,
        evaluate(gt, &d.join("absent.npy")),
        "absent.npy: cannot read",
    );
}

#[test]
fn outputs_are_byte_identical_for_any_thread_count_on_many_tiles() {
    use submerge_core::bench::{BenchSize, write_bench_inputs};
    use submerge_core::progress::NoProgress;
    // 3000 frames (twelve tiles, several tasks per thread) in 60 submaps, with the JSON, the
    // CSV curves and the per-run folder compared byte for byte.
    let dir = crate::util::TestDir::new();
    let size = BenchSize {
        frames: 3000,
        dim: 48,
        submaps: 60,
        half: false,
        seed: 9,
    };
    let b = write_bench_inputs(dir.path(), &size, &NoProgress).unwrap();
    let mut runs = Vec::new();
    for threads in ["1", "2", "3"] {
        let out = dir.join(format!("out{threads}"));
        Cli::run("evaluate", &b.slam, &b.gt)
            .method("net", &b.descriptors)
            .flag("--threads", threads)
            .out(&out)
            .arg("--quiet")
            .ok();
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (
                    e.file_name().to_string_lossy().into_owned(),
                    std::fs::read(e.path()).unwrap(),
                )
            })
            .collect();
        files.sort();
        assert!(
            files.iter().any(|(n, _)| n.ends_with(".csv")),
            "{:?}",
            files.len()
        );
        runs.push(files);
    }
    assert_eq!(runs[0], runs[1]);
    assert_eq!(runs[1], runs[2]);
}

/// The library names parameters by their field (`` `gt_format` ``); the command line shows
/// them as flags, and checks ranges through the library's `validate`.
#[test]
fn library_parameters_are_shown_as_flags() {
    use submerge_core::error::Error;
    use submerge_core::evaluate::{EvaluateOptions, evaluate_files};
    use submerge_core::progress::NoProgress;
    use submerge_core::run::RunFiles;
    let run = small_run();
    let json = run.join("should-not-exist.json");
    let odd = run.write("odd.txt", "1 2 3 4 5\n");
    // In the library: the field in backticks, no flag.
    let files = RunFiles::new(&run.slam, Some(odd.clone()));
    let e = evaluate_files(&files, &EvaluateOptions::default(), &NoProgress).unwrap_err();
    assert!(e.to_string().contains("give `gt_format` tum|euroc"), "{e}");
    assert!(!e.to_string().contains("--"), "{e}");
    // On the command line: the flag.
    let mut odd_run = run.clone();
    odd_run.gt = odd;
    let evaluate = |r: &RunOnDisk| r.command("evaluate").json(&json);
    evaluate(&odd_run).fails_with("give --gt-format tum|euroc", &json);
    // A range check is the library's, with the field it names.
    let mut options = EvaluateOptions::default();
    options.adjacency.eps_rot_deg = 0.0;
    let e = options.validate().unwrap_err();
    assert!(
        matches!(
            e,
            Error::Parameter {
                field: "eps_rot",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(
        e.to_string(),
        "`eps_rot`: expected a positive number, found 0"
    );
    evaluate(&run)
        .flag("--eps-rot", 0)
        .fails_with("--eps-rot: expected a positive number, found 0", &json);
    evaluate(&run).flag("--t-max-diff", -1).fails_with(
        "--t-max-diff: expected a non-negative number of seconds",
        &json,
    );
    // A flag value that does not parse is one line and status 1 too.
    evaluate(&run)
        .flag("--rules", "time,sometimes")
        .fails_with("unknown rule \"sometimes\"", &json);
    let out = evaluate(&run).ok();
    assert!(out.contains("AUC"), "{out}");
}

#[test]
fn version_names_the_jpeg_decoder_and_the_onnx_support() {
    let long = run_ok(&["--version"]);
    let decoder = submerge_describe::images::JPEG_DECODER;
    let onnx = if cfg!(feature = "onnx") {
        "tract"
    } else {
        "not built (feature onnx)"
    };
    let want = format!(
        "submerge {}\nJPEG decoder: {decoder}\nONNX models: {onnx}\n",
        env!("CARGO_PKG_VERSION")
    );
    assert_eq!(long, want);
    assert_eq!(
        decoder,
        if cfg!(feature = "libjpeg-turbo") {
            "libjpeg-turbo"
        } else {
            "zune-jpeg"
        }
    );
    let short = run_ok(&["-V"]);
    assert_eq!(short, format!("submerge {}\n", env!("CARGO_PKG_VERSION")));
}
