//! The command line of `vpr-eval`: layouts, distances, JSON and the plot; descriptor
//! files; a sequence against itself; the chosen threshold's point.

use ndarray::Array2;

use crate::util::{Cli, TestDir, run_err, run_ok, s, stderr, write};

#[test]
fn command_line_layouts_distances_json_and_plot() {
    let dir = TestDir::new();
    let d = dir.path();
    // 4 queries x 3 references, VPR-Bench layout
    let s_qd = Array2::from_shape_vec(
        (4, 3),
        vec![0.9, 0.2, 0.1, 0.3, 0.8, 0.4, 0.2, 0.7, 0.75, 0.6, 0.5, 0.4],
    )
    .unwrap();
    ndarray_npy::write_npy(d.join("s.npy"), &s_qd).unwrap();
    ndarray_npy::write_npy(d.join("st.npy"), &s_qd.t().to_owned()).unwrap();
    ndarray_npy::write_npy(d.join("dist.npy"), &s_qd.mapv(|v| 1.0 - v)).unwrap();
    let gt = write(
        d,
        "gt.csv",
        "query,matching_references\n0,0\n1,1 2\n2,2\n3,\n",
    );
    let run = |extra: &[&str]| -> serde_json::Value {
        let json = d.join("out.json");
        let mut args = vec!["vpr-eval", "--gt", s(&gt), "--json", s(&json)];
        args.extend(extra);
        run_ok(&args);
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
    };
    let a = run(&["--similarity", &format!("m={}", s(&d.join("s.npy")))]);
    let b = run(&[
        "--similarity",
        &format!("m={}", s(&d.join("st.npy"))),
        "--layout",
        "db-by-query",
    ]);
    let c = run(&[
        "--similarity",
        &format!("m={}", s(&d.join("dist.npy"))),
        "--distance",
    ]);
    assert_eq!(a["auc"], b["auc"]);
    assert_eq!(a["recall_at_k"], b["recall_at_k"]);
    assert!((a["auc"].as_f64().unwrap() - c["auc"].as_f64().unwrap()).abs() < 1e-12);
    assert_eq!(a["recall_at_k"]["1"], 1.0);
    for key in ["auc", "r_at_100p", "recall_at_k", "curve"] {
        assert!(!a[key].is_null(), "{key}");
    }
    assert_eq!(a["curve"][0]["threshold"], 0.9);
    assert_eq!(a["curve"][0]["precision"], 1.0);
    // two methods: the first at the top level, all under "methods"; a plot of both
    let png = d.join("pr.png");
    let two = run(&[
        "--similarity",
        &format!("a={}", s(&d.join("s.npy"))),
        &format!("b={}", s(&d.join("dist.npy"))),
        "--thresholds",
        "100",
        "--mode",
        "single",
        "--plot",
        s(&png),
    ]);
    assert_eq!(two["methods"].as_array().unwrap().len(), 2);
    assert_eq!(two["methods"][0]["name"], "a");
    assert_eq!(two["curve"].as_array().unwrap().len(), 100);
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    // errors: a ground truth of the wrong size, bad indices, a bad plot name
    let bad = write(d, "bad.csv", "query,matching_references\n0,7\n");
    let out = run_err(&[
        "vpr-eval",
        "--similarity",
        &format!("m={}", s(&d.join("s.npy"))),
        "--gt",
        s(&bad),
    ]);
    assert!(
        stderr(&out).contains("bad.csv:2: reference 7 is out of range"),
        "{}",
        stderr(&out)
    );
    let out = run_err(&[
        "vpr-eval",
        "--similarity",
        &format!("m={}", s(&d.join("s.npy"))),
        "--gt",
        s(&gt),
        "--plot",
        s(&d.join("x.gif")),
    ]);
    assert!(
        stderr(&out).contains("expected a .png, .svg or .pdf"),
        "{}",
        stderr(&out)
    );
    let gt_npy = d.join("gt.npy");
    ndarray_npy::write_npy(&gt_npy, &Array2::from_elem((2, 2), true)).unwrap();
    let out = run_err(&[
        "vpr-eval",
        "--similarity",
        &format!("m={}", s(&d.join("s.npy"))),
        "--gt",
        s(&gt_npy),
    ]);
    assert!(
        stderr(&out).contains("expected a 4 x 3 ground truth"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn descriptors_give_cosine_similarities() {
    let dir = TestDir::new();
    let d = dir.path();
    let db = Array2::from_shape_vec((3, 2), vec![1.0f32, 0.0, 0.0, 1.0, 1.0, 1.0]).unwrap();
    let q = Array2::from_shape_vec((2, 2), vec![2.0f32, 0.1, 0.1, 3.0]).unwrap();
    ndarray_npy::write_npy(d.join("db.npy"), &db).unwrap();
    ndarray_npy::write_npy(d.join("q.npy"), &q).unwrap();
    // the same similarities as a matrix file (query x db)
    let unit = |v: [f64; 2]| {
        let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
        [v[0] / n, v[1] / n]
    };
    let dbv = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]].map(unit);
    let qv =
        [[2.0, 0.1], [0.1, 3.0]].map(|v| unit([f64::from(v[0] as f32), f64::from(v[1] as f32)]));
    let sim = Array2::from_shape_fn((2, 3), |(i, j)| qv[i][0] * dbv[j][0] + qv[i][1] * dbv[j][1]);
    ndarray_npy::write_npy(d.join("sim.npy"), &sim).unwrap();
    let gt = write(d, "gt.csv", "query,matching_references\n0,0\n1,2\n");
    let json = d.join("o.json");
    run_ok(&[
        "vpr-eval",
        "--database",
        &format!("m={}", s(&d.join("db.npy"))),
        "--queries",
        s(&d.join("q.npy")),
        "--gt",
        s(&gt),
        "--json",
        s(&json),
    ]);
    let a: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    run_ok(&[
        "vpr-eval",
        "--similarity",
        &format!("m={}", s(&d.join("sim.npy"))),
        "--gt",
        s(&gt),
        "--json",
        s(&json),
    ]);
    let b: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!((a["auc"].as_f64().unwrap() - b["auc"].as_f64().unwrap()).abs() < 1e-12);
    assert_eq!(a["recall_at_k"], b["recall_at_k"]);
    // query 1 ([0.1, 3]) is closest to db 1 ([0, 1]), not to its match db 2
    assert_eq!(a["recall_at_k"]["1"], 0.5);
}

#[test]
fn one_sequence_against_itself_through_the_command_line() {
    let dir = TestDir::new();
    crate::util::simulated(dir.path(), 1, 2, 1.0, (70.0, 70.0));
    let sd = dir.path().join("session-1");
    let json = dir.path().join("seq.json");
    let png = dir.path().join("seq.svg");
    let strong = format!("strong={}", s(&sd.join("descriptors/sim-strong.npy")));
    let weak = format!("weak={}", s(&sd.join("descriptors/sim-weak.npy")));
    let stdout = Cli::session("vpr-eval", &sd)
        .descriptors([&strong, &weak])
        .flag("--exclude-window", 30)
        .json(&json)
        .path("--plot", &png)
        .ok();
    assert!(
        stdout.contains("strong") && stdout.contains("weak"),
        "{stdout}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let (a, b) = (
        v["methods"][0]["auc"].as_f64().unwrap(),
        v["methods"][1]["auc"].as_f64().unwrap(),
    );
    assert!(a > b, "the strong method beats the weak one: {a} vs {b}");
    assert!(v["r_at_100p"].as_f64().unwrap() <= 1.0);
    assert!(std::fs::read_to_string(&png).unwrap().contains("<svg"));
    // a window longer than the run leaves no decision
    let e = Cli::session("vpr-eval", &sd)
        .descriptors([&strong])
        .flag("--exclude-window", 100000)
        .err_text();
    assert!(e.contains("recall is undefined"), "{e}");
}

#[test]
fn precision_and_recall_at_a_threshold_are_printed_too() {
    // Queries x references, GT query i -> reference i; at S >= 0.3 three decisions, two
    // true: precision 2/3, recall 1.
    let dir = TestDir::new();
    let sim = dir.npy("s.npy", &[vec![0.9, 0.2], vec![0.4, 0.6]]);
    let gt = write(
        dir.path(),
        "gt.csv",
        "query,matching_references\n0,0\n1,1\n",
    );
    let json = dir.path().join("pr.json");
    let spec = format!("m={}", s(&sim));
    let printed = run_ok(&[
        "vpr-eval",
        "--similarity",
        &spec,
        "--gt",
        s(&gt),
        "--at",
        "0.3",
        "--json",
        s(&json),
    ]);
    let header = printed.lines().next().unwrap();
    assert!(
        header.contains("P@0.3") && header.contains("R@0.3"),
        "{printed}"
    );
    let row = printed.lines().nth(1).unwrap();
    assert!(row.ends_with("    0.6667     1.0000"), "{printed}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(doc["at_threshold"]["precision"].as_f64(), Some(2.0 / 3.0));
    assert_eq!(doc["at_threshold"]["recall"].as_f64(), Some(1.0));
}
