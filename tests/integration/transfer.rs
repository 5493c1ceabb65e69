//! Operating points (C@100P and its kin) and threshold transfer against a literal
//! implementation on random groups of runs, and through `report`, `demo` and
//! `join --threshold-from`.

use submerge_core::descriptors::Metric;
use submerge_core::evaluate::{EvaluateOptions, evaluate_run};
use submerge_core::progress::NoProgress;
use submerge_core::rules::Rule;
use submerge_core::sweep::{Curve, transfer};

use crate::literal::{Point, literal_curve_from, literal_matrices, literal_state_at};
use crate::random_cases::random_case;
use crate::util::TestDir;

/// The literal operating point: the largest coverage among the points with precision at
/// least `target`, and the largest threshold among them (`None`: `-inf`, also when none).
fn literal_at_precision(points: &[Point], target: f64) -> (f64, Option<f64>) {
    let precise: Vec<&Point> = points.iter().filter(|p| p.precision >= target).collect();
    let coverage = precise.iter().map(|p| p.coverage).fold(0.0, f64::max);
    let threshold = precise
        .iter()
        .map(|p| p.threshold.unwrap_or(f64::NEG_INFINITY))
        .fold(f64::NEG_INFINITY, f64::max);
    (coverage, threshold.is_finite().then_some(threshold))
}

/// The coverage of `join` on `case` at every edge of activation at most `tau`.
fn join_coverage(case: &crate::literal::Case, rule: &Rule, metric: Metric, tau: f64) -> f64 {
    use submerge_core::join::{JoinAt, JoinOptions, Threshold, join_run};
    let rows: Vec<usize> = (0..case.times.len()).collect();
    let run = case
        .run()
        .with_descriptors("d", std::sync::Arc::new(case.matrix()), rows);
    let mut options = JoinOptions::new(*rule);
    options.metric = metric;
    let at = JoinAt::with(Threshold::AtMost(tau), 0);
    let report = join_run(run, &options, &at, &NoProgress).unwrap();
    let w = &report.context.submaps.weights;
    let (n, sq) = (w.iter().sum::<u64>(), w.iter().map(|x| x * x).sum::<u64>());
    let joined: u64 = report
        .joining
        .components
        .iter()
        .map(|c| (c.frames.len() as u64).pow(2))
        .sum();
    (joined - sq) as f64 / (n * n - sq) as f64
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + a.abs())
}

#[test]
fn operating_points_and_transfer_equal_literal_on_random_groups() {
    let rules = Rule::parse_list("time,vpr,comb1,comb2,comb:1,3,1.5").unwrap();
    let mut options = EvaluateOptions::default();
    options.rules = rules.clone();
    let (mut compared, mut minus_inf, mut nothing_joined) = (0, 0, 0);
    let (mut joins, mut always_joined) = (0, 0);
    for group in 0..40u64 {
        let size = 2 + (group % 3) as usize;
        let cases: Vec<_> = (0..size as u64)
            .map(|k| random_case(7000 + 10 * group + k, 6, 5, 3))
            .collect();
        let metric = if group % 2 == 0 {
            Metric::Cosine
        } else {
            Metric::Euclidean
        };
        options.metric = metric;
        let fast: Vec<_> = cases
            .iter()
            .map(|c| {
                let rows: Vec<usize> = (0..c.times.len()).collect();
                let run = c
                    .run()
                    .with_descriptors("d", std::sync::Arc::new(c.matrix()), rows);
                evaluate_run(&run, &options, &NoProgress).unwrap()
            })
            .collect();
        let matrices: Vec<_> = cases
            .iter()
            .map(|c| literal_matrices(c, metric, 10.0, 20.0))
            .collect();
        for (k, rule) in rules.iter().enumerate() {
            let curves: Vec<&Curve> = fast.iter().map(|e| &e.results[k].curve).collect();
            let literal: Vec<Vec<Point>> = matrices
                .iter()
                .map(|m| literal_curve_from(m, rule).0)
                .collect();
            for target in [1.0, 0.95, 0.9, 0.5] {
                let label = format!("group {group} rule {rule} target {target}");
                let chosen: Vec<Option<f64>> = literal
                    .iter()
                    .zip(&curves)
                    .map(|(points, curve)| {
                        let (c, t) = literal_at_precision(points, target);
                        let got = curve.coverage_at_precision(target);
                        assert!(close(got.coverage, c), "{label}: {got:?} vs {c}");
                        match t {
                            None => assert_eq!(got.threshold, f64::NEG_INFINITY, "{label}"),
                            Some(t) => assert!(close(got.threshold, t), "{label}"),
                        }
                        t
                    })
                    .collect();
                let transferred = transfer(&curves, target);
                for d in 0..size {
                    // the smallest of the others' choices; None (-inf) is below them all
                    let others = (0..size).filter(|&o| o != d).map(|o| chosen[o]);
                    let tau = others
                        .map(|t| t.unwrap_or(f64::NEG_INFINITY))
                        .fold(f64::INFINITY, f64::min);
                    let tau = tau.is_finite().then_some(tau);
                    let (c, p) = literal_state_at(&matrices[d], rule, tau);
                    let got = transferred[d];
                    let label = format!("{label} dataset {d}");
                    match tau {
                        None => {
                            assert_eq!(got.threshold, f64::NEG_INFINITY, "{label}");
                            minus_inf += 1;
                        }
                        Some(t) => assert!(close(got.threshold, t), "{label}"),
                    }
                    assert!(close(got.state.coverage, c), "{label}: {got:?} vs {c}");
                    match (got.state.precision, p) {
                        (None, None) => nothing_joined += 1,
                        (Some(a), Some(b)) => assert!(close(a, b), "{label}: {a} vs {b}"),
                        _ => panic!("{label}: {got:?} vs {p:?}"),
                    }
                    // `join` at that threshold joins exactly that state
                    if target == 1.0 {
                        let joined = join_coverage(&cases[d], rule, metric, got.threshold);
                        assert_eq!(joined, got.state.coverage, "{label}: join");
                        joins += 1;
                        if got.threshold == f64::NEG_INFINITY && joined > 0.0 {
                            always_joined += 1;
                        }
                    }
                    compared += 1;
                }
            }
        }
    }
    // the cases reach every branch: -inf thresholds and states that join nothing
    assert!(compared > 1000, "{compared}");
    assert!(
        minus_inf > 20 && nothing_joined > 20,
        "{minus_inf} {nothing_joined}"
    );
    // joins at -inf that keep always-present edges (a combined rule's time clause)
    assert!(joins > 300 && always_joined > 5, "{joins} {always_joined}");
}

/// The JSON curve of a result as (threshold, coverage, precision), `-inf` for `null`.
fn json_curve(result: &serde_json::Value) -> Vec<(f64, f64, f64)> {
    result["curve"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["threshold"].as_f64().unwrap_or(f64::NEG_INFINITY),
                p["coverage"].as_f64().unwrap(),
                p["precision"].as_f64().unwrap(),
            )
        })
        .collect()
}

fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A report of `sessions` simulated sessions: its temporary folder, the data, the report's
/// folder and what it printed.
fn simulated_report(
    sessions: usize,
    seed: u64,
) -> (TestDir, std::path::PathBuf, std::path::PathBuf, String) {
    use crate::util::{run_ok, s, simulated};
    let dir = TestDir::new();
    let data = dir.path().join("data");
    simulated(&data, sessions, seed, 2.0, (15.0, 20.0));
    let out = dir.path().join("report");
    let config = data.join("experiments.toml");
    let stdout = run_ok(&["report", "--config", s(&config), "--out", s(&out)]);
    (dir, data, out, stdout)
}

/// `report` of three simulated sessions: the C@100P and transfer tables equal what the
/// definitions give on the curves of `results/<dataset>.json`, in every file of the report.
#[test]
fn report_tables_follow_the_curves_of_its_results() {
    let (_dir, _, out, stdout) = simulated_report(3, 11);
    assert!(stdout.contains("C@100P") && stdout.contains("Threshold transfer"));
    let summary = read_json(&out.join("summary.json"));
    let names = ["session-1", "session-2", "session-3"];
    let results: Vec<serde_json::Value> = names
        .iter()
        .map(|n| read_json(&out.join(format!("results/{n}.json"))))
        .collect();
    assert_eq!(summary["target_precision"], 1.0);
    let transfer = summary["transfer"].as_array().unwrap();
    assert_eq!(transfer.len(), 10);
    for (k, row) in transfer.iter().enumerate() {
        let curves: Vec<Vec<(f64, f64, f64)>> = results
            .iter()
            .map(|r| json_curve(&r["results"][k]))
            .collect();
        assert_eq!(row["rule"], results[0]["results"][k]["rule"]);
        // the largest threshold with precision 1 of each, as the JSON gives it
        let best: Vec<f64> = curves
            .iter()
            .map(|c| {
                c.iter()
                    .filter(|p| p.2 >= 1.0)
                    .map(|p| p.0)
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect();
        for (d, name) in names.iter().enumerate() {
            let r = &results[d]["results"][k];
            let c100 = curves[d]
                .iter()
                .filter(|p| p.2 >= 1.0)
                .map(|p| p.1)
                .fold(0.0, f64::max);
            assert_eq!(r["coverage_at_precision"]["1"], c100);
            let tau = (0..3)
                .filter(|&o| o != d)
                .map(|o| best[o])
                .fold(f64::INFINITY, f64::min);
            let at = curves[d].iter().rev().find(|p| p.0 <= tau);
            let cell = &row["datasets"][name];
            assert_eq!(cell["threshold"].as_f64(), tau.is_finite().then_some(tau));
            match at {
                Some(p) if p.1 > 0.0 => {
                    assert_eq!(cell["coverage"], p.1);
                    assert_eq!(cell["precision"], p.2);
                }
                _ => {
                    assert_eq!(cell["coverage"], 0.0);
                    assert!(cell["precision"].is_null(), "{cell}");
                }
            }
        }
        let all = best.iter().copied().fold(f64::INFINITY, f64::min);
        assert_eq!(
            row["threshold_from_all"].as_f64(),
            all.is_finite().then_some(all)
        );
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("C@100P: the largest coverage at precision 1"));
    assert!(md.contains("| rule | descriptor | session-1 | session-2 | session-3 | mean coverage | worst precision |"));
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(
        csv.lines().next().unwrap(),
        "measure,rule,descriptor,session-1,session-2,session-3,mean,worst"
    );
    for measure in [
        "auc",
        "c_at_100p",
        "transfer_coverage",
        "transfer_precision",
    ] {
        let rows = csv
            .lines()
            .filter(|l| l.starts_with(&format!("{measure},")))
            .count();
        assert_eq!(rows, 10, "{measure}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<h2>Coverage at precision 1 (C@100P)</h2>"));
    assert!(html.contains("<h2>Threshold transfer</h2>") && html.contains("mean coverage"));
    // every curves figure marks the transferred points it has
    let svg = std::fs::read_to_string(out.join("figures/curves_session-1.svg")).unwrap();
    assert!(svg.contains("vpr at transferred threshold"), "legend");
    assert!(html.contains("transferred from the other datasets for a target precision of 1"));
}

/// `target_precision` in experiments.toml: taken, and refused outside (0, 1].
#[test]
fn target_precision_is_read_and_checked() {
    use crate::util::{expect_one_line_error, run_ok, s, simulated};
    let dir = TestDir::new();
    let data = dir.path().join("data");
    simulated(&data, 2, 12, 2.0, (15.0, 20.0));
    let text = std::fs::read_to_string(data.join("experiments.toml")).unwrap();
    let config = data.join("p90.toml");
    std::fs::write(&config, format!("target_precision = 0.9\n{text}")).unwrap();
    let out = dir.path().join("r");
    run_ok(&["report", "--config", s(&config), "--out", s(&out)]);
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["transfer"][0]["target_precision"], 0.9);
    for bad in ["0", "1.5", "-0.1", "nan"] {
        let config = data.join("bad.toml");
        std::fs::write(&config, format!("target_precision = {bad}\n{text}")).unwrap();
        let out = dir.path().join("bad");
        expect_one_line_error(
            &["report", "--config", s(&config), "--out", s(&out)],
            "target_precision: expected a number in (0, 1]",
            &out,
        );
    }
}

/// `join --threshold-from`: the held-out dataset's threshold or the one of all, just above
/// the summary's, and one clear line for each mistake.
#[test]
fn join_takes_its_threshold_from_a_summary() {
    use crate::util::{Cli, s};
    let (dir, data, report, _) = simulated_report(2, 13);
    let config = data.join("experiments.toml");
    let summary_path = report.join("summary.json");
    let summary = read_json(&summary_path);
    let row = summary["transfer"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["rule"] == "vpr" && r["descriptor"] == "sim-strong")
        .unwrap()
        .clone();
    let session = data.join("session-1");
    let descriptors = session.join("descriptors/sim-strong.npy");
    let slam = session.join("slam.txt");
    let join = |rule: &str, extra: &[&str], out: &std::path::Path| {
        let (stdout, _) = Cli::session("join", &session)
            .method("sim-strong", &descriptors)
            .flag("--rule", rule)
            .flag("--tradeoff-points", 6)
            .out(out)
            .args_from(extra)
            .ok_with_stderr();
        (read_json(&out.join("join.json")), stdout)
    };
    // the coverage of the join's components, with the submaps' weights of the report
    let results = read_json(&report.join("results/session-1.json"));
    let coverage = |doc: &serde_json::Value| -> f64 {
        let ids = results["submap_ids"].as_array().unwrap();
        let w = |id: &serde_json::Value| {
            let k = ids.iter().position(|x| x == id).unwrap();
            results["submap_frames"][k].as_f64().unwrap()
        };
        let n: f64 = ids.iter().map(w).sum();
        let sq: f64 = ids.iter().map(|id| w(id) * w(id)).sum();
        let joined: f64 = doc["components"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                c["submaps"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(w)
                    .sum::<f64>()
                    .powi(2)
            })
            .sum();
        (joined - sq) / (n * n - sq)
    };
    let cell = &row["datasets"]["session-1"];
    let (held, out) = join(
        "vpr",
        &[
            "--threshold-from",
            s(&summary_path),
            "--held-out",
            "session-1",
        ],
        &dir.path().join("j1"),
    );
    let tau = cell["threshold"].as_f64().unwrap();
    assert_eq!(held["threshold"].as_f64().unwrap(), tau.next_up());
    assert_eq!(coverage(&held), cell["coverage"].as_f64().unwrap());
    let origin = held["threshold_from"]["origin"].as_str().unwrap();
    assert!(
        origin.contains("transferred to session-1 from the other datasets"),
        "{origin}"
    );
    assert!(out.contains("tau* = "), "{out}");
    let (all, _) = join(
        "vpr",
        &["--threshold-from", s(&summary_path)],
        &dir.path().join("j2"),
    );
    let tau = row["threshold_from_all"].as_f64().unwrap();
    assert_eq!(all["threshold"].as_f64().unwrap(), tau.next_up());
    let origin = all["threshold_from"]["origin"].as_str().unwrap();
    assert!(origin.contains("chosen by all 2 datasets"), "{origin}");
    // tau* = -inf: only the always-present edges (vpr has none), the trade-off swept
    let mut none = summary.clone();
    for r in none["transfer"].as_array_mut().unwrap() {
        r["threshold_from_all"] = serde_json::Value::Null;
    }
    let none_path = dir.path().join("none.json");
    std::fs::write(&none_path, none.to_string()).unwrap();
    let (alone, out) = join(
        "vpr",
        &["--threshold-from", s(&none_path)],
        &dir.path().join("j3"),
    );
    assert_eq!(coverage(&alone), 0.0, "{out}");
    assert!(
        out.contains("tau* = -inf, chosen by all 2 datasets"),
        "{out}"
    );
    assert!(out.contains("only the edges the rule always has"), "{out}");
    assert!(alone["threshold"].as_f64().unwrap().is_finite());
    assert!(alone["threshold_from"]["tau_star"].is_null());
    // comb1 at -inf keeps its time clause's edges: the curve's always-present point
    let (comb, _) = join(
        "comb1",
        &["--threshold-from", s(&none_path)],
        &dir.path().join("j4"),
    );
    let comb_curve = results["results"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["rule"] == "comb1" && r["descriptor"] == "sim-strong")
        .map(json_curve)
        .unwrap();
    let always = comb_curve
        .first()
        .filter(|p| p.0 == f64::NEG_INFINITY)
        .map_or(0.0, |p| p.1);
    // (the random groups above check this with always-present edges; here it may be 0)
    assert_eq!(coverage(&comb), always);
    // time, held out: the next nanosecond above tau*, the table's coverage
    let time_row = summary["transfer"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["rule"] == "time")
        .unwrap();
    let cell = &time_row["datasets"]["session-1"];
    let (time, _) = join(
        "time",
        &[
            "--threshold-from",
            s(&summary_path),
            "--held-out",
            "session-1",
        ],
        &dir.path().join("j5"),
    );
    assert_eq!(
        coverage(&time),
        cell["coverage"].as_f64().unwrap(),
        "{cell}"
    );
    if let Some(tau) = cell["threshold"].as_f64() {
        assert!((time["threshold"].as_f64().unwrap() - tau - 1e-9).abs() < 1e-12);
    }
    // mistakes
    let base = |out: &std::path::Path| {
        Cli::new("join")
            .slam(&slam)
            .method("sim-strong", &descriptors)
            .out(out)
    };
    let out = dir.path().join("bad");
    let cases: [(&[&str], &str); 7] = [
        // a threshold so large that the trade-off's axis would overflow
        (
            &["--rule", "vpr", "--threshold", "-1e308"],
            "of magnitude below 1e300), found -1e308",
        ),
        (
            &[
                "--rule",
                "vpr",
                "--threshold",
                "0.1",
                "--held-out",
                "session-1",
            ],
            "--held-out names a dataset of --threshold-from",
        ),
        (
            &["--rule", "vpr", "--threshold-from", "missing.json"],
            "missing.json",
        ),
        (
            &["--rule", "vpr", "--threshold-from", s(&config)],
            "expected a report's summary.json",
        ),
        (
            &[
                "--rule",
                "vpr",
                "--threshold-from",
                s(&summary_path),
                "--held-out",
                "session-9",
            ],
            "dataset \"session-9\" is not in the transfer of vpr",
        ),
        (
            &["--rule", "comb:1,2,3", "--threshold-from", s(&summary_path)],
            "no transfer of comb:1,2,3 / sim-strong",
        ),
        (
            &[
                "--rule",
                "vpr",
                "--threshold",
                "0.1",
                "--threshold-from",
                s(&summary_path),
            ],
            "--threshold-from",
        ),
    ];
    for (extra, expected) in cases {
        let cli = base(&out).args_from(extra);
        if expected == "--threshold-from" {
            // clap's own refusal of the pair
            let e = cli.err_text();
            assert!(e.contains("cannot be used with"), "{e}");
            continue;
        }
        cli.fails_with(expected, &out);
    }
    // a summary of euclidean distances, joined with cosine ones
    let mut euclidean = summary.clone();
    euclidean["parameters"]["metric"] = "euclidean".into();
    let euclidean_path = dir.path().join("euclidean.json");
    std::fs::write(&euclidean_path, euclidean.to_string()).unwrap();
    base(&out)
        .flag("--rule", "vpr")
        .path("--threshold-from", &euclidean_path)
        .fails_with("its thresholds are euclidean distances", &out);
    // a rule without its descriptors is said before the (missing) summary is read
    let bare = dir.path().join("bare");
    Cli::new("join")
        .slam(&slam)
        .flag("--rule", "vpr")
        .flag("--threshold-from", "missing.json")
        .out(&bare)
        .fails_with("needs descriptors", &bare);
    // a summary with no transfer (one dataset), and one from before transfers
    let one = dir.path().join("one.json");
    std::fs::write(&one, "{\"datasets\": [\"a\"], \"transfer\": []}").unwrap();
    base(&out)
        .flag("--rule", "vpr")
        .path("--threshold-from", &one)
        .fails_with("transfer needs two or more", &out);
    let old = dir.path().join("old.json");
    std::fs::write(&old, "{\"datasets\": [\"a\", \"b\"], \"table\": []}").unwrap();
    base(&out)
        .flag("--rule", "vpr")
        .path("--threshold-from", &old)
        .fails_with("has no \"transfer\"", &out);
}

/// `evaluate --json` has the operating points of every curve, keyed "1", "0.95", "0.9" in
/// that order, and the table a C@100P block.
#[test]
fn evaluate_gives_the_operating_points() {
    use crate::util::{Cli, simulated};
    let dir = TestDir::new();
    simulated(dir.path(), 1, 14, 2.0, (15.0, 20.0));
    let session = dir.join("session-1");
    let json = dir.join("r.json");
    let stdout = Cli::session("evaluate", &session)
        .method("w", &session.join("descriptors/sim-weak.npy"))
        .json(&json)
        .ok();
    assert!(
        stdout.contains("\nC@100P (the largest coverage at precision 1)\nrule"),
        "{stdout}"
    );
    let text = std::fs::read_to_string(&json).unwrap();
    let (a, b, c) = (
        text.find("\"1\":").unwrap(),
        text.find("\"0.95\":").unwrap(),
        text.find("\"0.9\":").unwrap(),
    );
    assert!(a < b && b < c, "keys in order of precision");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for r in v["results"].as_array().unwrap() {
        let curve = json_curve(r);
        for key in ["1", "0.95", "0.9"] {
            let p: f64 = key.parse().unwrap();
            let best = curve.iter().rev().find(|x| x.2 >= p);
            let c = r["coverage_at_precision"][key].as_f64().unwrap();
            let t = r["threshold_at_precision"][key].as_f64();
            assert_eq!(c, best.map_or(0.0, |x| x.1), "{key}");
            assert_eq!(
                t,
                best.and_then(|x| x.0.is_finite().then_some(x.0)),
                "{key}"
            );
        }
        // precision falls no lower than its level, so coverage rises as it is relaxed
        let cov = |k: &str| r["coverage_at_precision"][k].as_f64().unwrap();
        assert!(cov("1") <= cov("0.95") && cov("0.95") <= cov("0.9"));
    }
}
