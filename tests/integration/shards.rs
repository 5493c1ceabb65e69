//! Shards and their merge (`--shard I/N --partial FILE`, `submerge merge`): the merged
//! document equals the unsharded one byte for byte for any number of shards, and partials
//! that do not make one whole run are refused in one line.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::util::{Cli, RunOnDisk, TestDir, run_ok_with_stderr, s};
use crate::vpr_eval::benchmark_cli::Bench;

/// Runs `cli` as `count` shards into `dir`, returning the partial files (in reverse order,
/// as a shell glob need not give them in order).
fn shards(cli: &Cli, count: usize, dir: &Path) -> Vec<PathBuf> {
    std::fs::create_dir_all(dir).unwrap();
    let mut parts: Vec<PathBuf> = (0..count)
        .map(|i| {
            let p = dir.join(format!("{i}.part"));
            cli.clone()
                .flag("--shard", format!("{i}/{count}"))
                .path("--partial", &p)
                .ok();
            p
        })
        .collect();
    parts.reverse();
    parts
}

/// `submerge merge PARTS...`.
fn merge_of<P: AsRef<Path>>(parts: &[P]) -> Cli {
    parts
        .iter()
        .fold(Cli::new("merge"), |c, p| c.arg(p.as_ref().display()))
}

/// `submerge merge PARTS... OUTPUTS...`; returns stdout (the table).
fn merge(parts: &[PathBuf], outputs: &[&str]) -> String {
    outputs.iter().fold(merge_of(parts), |c, a| c.arg(a)).ok()
}

/// `vpr-eval` of `b` with its positions as `.npy` files and a radius of 6.
fn bench_cli(b: &Bench) -> Cli {
    let (db, q) = (b.path("db_pos.npy"), b.path("q_pos.npy"));
    b.command(&[
        "--db-positions",
        s(&db),
        "--query-positions",
        s(&q),
        "--radius",
        "6",
    ])
}

/// The bytes of every file under `dir` (by relative path), or of the file `dir`.
fn contents(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    if dir.is_file() {
        return vec![(PathBuf::new(), std::fs::read(dir).unwrap())];
    }
    let mut all: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .flat_map(|e| {
            let p = e.unwrap().path();
            let name = PathBuf::from(p.file_name().unwrap());
            contents(&p)
                .into_iter()
                .map(move |(q, b)| (name.join(q), b))
        })
        .collect();
    all.sort();
    all
}

/// The submap labels of `n` frames: consecutive runs of a length drawn from `lengths`.
fn uneven_labels(rng: &mut ChaCha8Rng, n: usize, lengths: std::ops::Range<usize>) -> Vec<i64> {
    let (mut labels, mut id, mut left) = (Vec::with_capacity(n), 0i64, 0usize);
    for _ in 0..n {
        if left == 0 {
            id += 1;
            left = rng.gen_range(lengths.clone());
        }
        labels.push(id);
        left -= 1;
    }
    labels
}

/// A run of `n` frames in submaps of uneven length (some straddle the tiles and tasks of
/// the screening), at positions along a loop; descriptors: random, near-duplicates (many
/// frame pairs within the rounding bound: screened again), and with blank rows.
fn run(dir: &Path, n: usize) -> RunOnDisk {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let submaps = uneven_labels(&mut rng, n, 40..700);
    let times: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
    let x: Vec<f64> = (0..n).map(|i| 300.0 * (i as f64 * 0.003).sin()).collect();
    let dim = 24;
    let random: Vec<Vec<f64>> = (0..n)
        .map(|_| (0..dim).map(|_| rng.gen_range(-1.0..1.0)).collect())
        .collect();
    let base: Vec<f64> = (0..dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let near: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut r = base.clone();
            r[i % dim] += 1e-7 * (i % 13) as f64;
            r
        })
        .collect();
    let blank: Vec<Vec<f64>> = random
        .iter()
        .enumerate()
        .map(|(i, r)| {
            if i % 97 < 40 {
                vec![0.0; dim]
            } else {
                r.clone()
            }
        })
        .collect();
    RunOnDisk::new(dir, &times, &submaps, &x)
        .with_descriptors("random", &random)
        .with_descriptors("near", &near)
        .with_descriptors("blank", &blank)
}

#[test]
fn evaluate_shards_merge_into_the_whole_document() {
    let dir = TestDir::new();
    let r = run(dir.path(), 6000);
    for metric in ["cosine", "euclidean"] {
        let cli = r.command("evaluate").flag("--metric", metric);
        let (json, out) = (dir.path().join("whole.json"), dir.path().join("whole"));
        let table = cli.clone().path("--json", &json).path("--out", &out).ok();
        let (json, out) = (contents(&json), contents(&out));
        for count in [1, 2, 7] {
            let parts = shards(&cli, count, &dir.path().join(format!("{metric}{count}")));
            let (mj, mo) = (
                dir.path().join(format!("m{metric}{count}.json")),
                dir.path().join(format!("m{metric}{count}")),
            );
            let merged = merge(&parts, &["--json", s(&mj), "--out", s(&mo)]);
            assert_eq!(merged, table, "{metric}, {count} shards: the table");
            assert!(contents(&mj) == json, "{metric}, {count} shards: the JSON");
            assert!(contents(&mo) == out, "{metric}, {count} shards: the folder");
        }
    }
}

#[test]
fn vpr_eval_benchmark_shards_merge_into_the_whole_document() {
    let dir = TestDir::new();
    // 3001 database rows: shards that end inside the blocks of the pass
    let b = Bench::new(dir.path(), 3001, 150, 32, false, 11);
    let forms: [&[&str]; 4] = [
        &[],
        &["--mode", "single"],
        &["--thresholds", "25", "--at", "0.1"],
        &["--metric", "euclidean", "--recall-values", "1,3,50"],
    ];
    for (f, form) in forms.iter().enumerate() {
        let cli = form.iter().fold(bench_cli(&b), |c, a| c.arg(a));
        let (json, pred) = (b.path("whole.json"), b.path("whole.npz"));
        let table = cli
            .clone()
            .path("--json", &json)
            .path("--predictions", &pred)
            .ok();
        let (json, pred) = (contents(&json), contents(&pred));
        for count in [1, 2, 7] {
            let parts = shards(&cli, count, &b.path(&format!("p{f}-{count}")));
            let (mj, mp) = (b.path("merged.json"), b.path("merged.npz"));
            let merged = merge(&parts, &["--json", s(&mj), "--predictions", s(&mp)]);
            assert_eq!(merged, table, "{form:?}, {count} shards: the table");
            assert!(contents(&mj) == json, "{form:?}, {count} shards: the JSON");
            assert!(
                contents(&mp) == pred,
                "{form:?}, {count} shards: the predictions"
            );
        }
    }
}

/// The stages of a `--timings` file.
fn stages(timings: &Path) -> Vec<String> {
    let t: serde_json::Value = serde_json::from_slice(&std::fs::read(timings).unwrap()).unwrap();
    t["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["stage"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_benchmark_merge_keeps_every_warning_and_reads_no_descriptors() {
    let dir = TestDir::new();
    let b = Bench::new(dir.path(), 400, 30, 16, false, 4);
    // all-zero rows in both files, and a query without any positive
    for (file, zero) in [("db.npy", [3usize, 250]), ("queries.npy", [2, 17])] {
        let mut a: ndarray::Array2<f32> = ndarray_npy::read_npy(b.path(file)).unwrap();
        zero.iter().for_each(|&r| a.row_mut(r).fill(0.0));
        ndarray_npy::write_npy(b.path(file), &a).unwrap();
    }
    let mut far: ndarray::Array2<f64> = ndarray_npy::read_npy(b.path("q_pos.npy")).unwrap();
    far.row_mut(5).fill(1000.0);
    ndarray_npy::write_npy(b.path("q_pos.npy"), &far).unwrap();
    for form in [&[][..], &["--mode", "single"], &["--thresholds", "9"]] {
        let cli = form.iter().fold(bench_cli(&b), |c, a| c.arg(a));
        let json = b.path("whole.json");
        let (_, err) = run_ok_with_stderr(&cli.clone().path("--json", &json).args());
        let warned = |err: &str| -> Vec<String> {
            let lines = err.lines().filter(|l| l.starts_with("warning: "));
            lines.map(str::to_string).collect()
        };
        let whole = (std::fs::read(&json).unwrap(), warned(&err));
        for w in [
            "db.npy: 2 descriptor rows are all zeros",
            "queries.npy: 2 descriptor rows",
            "1 of 30 queries have no database image within 6",
        ] {
            assert!(whole.1.iter().any(|l| l.contains(w)), "{form:?}: {w}");
        }
        let parts = shards(&cli, 3, &b.path(&format!("w{}", form.len())));
        let (mj, t) = (b.path("merged.json"), b.path("timings.json"));
        let merging = merge_of(&parts).path("--json", &mj).path("--timings", &t);
        let (_, err) = run_ok_with_stderr(&merging.args());
        assert!(
            (std::fs::read(&mj).unwrap(), warned(&err)) == whole,
            "{form:?}"
        );
        // the first shard's partial carries the positives and their similarities: the merge
        // reads no descriptors, unless linear thresholds bin the false values in a second pass
        let read = stages(&t).iter().any(|x| x == "read descriptors");
        assert_eq!(
            read,
            form.contains(&"--thresholds"),
            "{form:?}: {:?}",
            stages(&t)
        );
    }
}

#[test]
fn a_benchmark_shard_checks_the_database_rows_it_reads() {
    let dir = TestDir::new();
    let b = Bench::new(dir.path(), 500, 40, 16, false, 6);
    let read = |f: &str| -> ndarray::Array2<f64> { ndarray_npy::read_npy(b.path(f)).unwrap() };
    let (mut db_pos, mut q_pos) = (read("db_pos.npy"), read("q_pos.npy"));
    // row 300 far from every query (a positive of none), row 450 where query 0 is
    db_pos.row_mut(300).fill(1000.0);
    q_pos.row_mut(0).assign(&db_pos.row(450));
    ndarray_npy::write_npy(b.path("db_pos.npy"), &db_pos).unwrap();
    ndarray_npy::write_npy(b.path("q_pos.npy"), &q_pos).unwrap();
    let mut db: ndarray::Array2<f32> = ndarray_npy::read_npy(b.path("db.npy")).unwrap();
    db[[300, 2]] = f32::NAN;
    ndarray_npy::write_npy(b.path("db.npy"), &db).unwrap();
    let cli = bench_cli(&b);
    let part = b.path("x.part");
    let shard = |i: usize| {
        cli.clone()
            .flag("--shard", format!("{i}/3"))
            .path("--partial", &part)
    };
    let at_300 = "db.npy: row 300, column 2: expected finite descriptor values";
    cli.clone()
        .path("--json", &b.path("o.json"))
        .fails_with(at_300, &b.path("o.json"));
    // shard 0 reads rows 0..166 and the positives: not row 300; shard 1 reads it
    shard(0).ok();
    std::fs::remove_file(&part).unwrap();
    shard(1).fails_with(at_300, &part);
    // a positive's row is read by every shard
    db[[450, 5]] = f32::INFINITY;
    ndarray_npy::write_npy(b.path("db.npy"), &db).unwrap();
    shard(0).fails_with("db.npy: row 450, column 5: expected finite", &part);
}

#[test]
fn partials_that_are_not_one_whole_run_are_refused_in_one_line() {
    let dir = TestDir::new();
    let b = Bench::new(dir.path(), 500, 40, 16, false, 3);
    let cli = bench_cli(&b);
    let parts = shards(&cli, 3, &b.path("good"));
    let out = b.path("out.json");
    let refuse = |parts: &[&Path], expected: &str| {
        merge_of(parts)
            .path("--json", &out)
            .fails_with(expected, &out);
    };
    let [p2, p1, p0] = [&parts[0], &parts[1], &parts[2]].map(PathBuf::as_path);
    refuse(&[p0, p1, p1, p2], "shard 1/3 is given twice");
    refuse(&[p0, p2], "1 of 3 shards are missing: 1");
    // another option
    let other = b.path("other.part");
    cli.clone()
        .flag("--mode", "single")
        .flag("--shard", "1/3")
        .path("--partial", &other)
        .ok();
    refuse(&[p0, &other, p2], "are partials of different runs: ");
    refuse(
        &[p0, &other, p2],
        "options.mode: \"Multi\" against \"Single\"",
    );
    // another split
    let half = b.path("half.part");
    cli.clone()
        .flag("--shard", "1/2")
        .path("--partial", &half)
        .ok();
    refuse(&[p0, &half, p2], "is shard 0/3 but");
    // not a partial, a truncated one
    refuse(
        &[p0, &b.path("db.npy"), p2],
        "expected a partial result written by `--shard I/N --partial FILE`",
    );
    let bytes = std::fs::read(p1).unwrap();
    let cut = b.path("cut.part");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    refuse(&[p0, &cut, p2], "cut.part: a truncated or damaged partial");
    refuse(
        &[p0, &b.path("missing.part"), p2],
        "missing.part: cannot read",
    );
    // another input: a query file changed after shard 0 read it
    let queries = b.path("queries.npy");
    let original = std::fs::read(&queries).unwrap();
    let mut changed = original.clone();
    let last = changed.len() - 1;
    changed[last] ^= 1;
    std::fs::write(&queries, &changed).unwrap();
    let later = b.path("later.part");
    cli.clone()
        .flag("--shard", "1/3")
        .path("--partial", &later)
        .ok();
    refuse(&[p0, &later, p2], "queries.npy differs (");
    // and every partial of the old file, merged against the new one
    refuse(
        &[p0, p1, p2],
        "an input changed since the shards read it (shard ",
    );
    std::fs::write(&queries, &original).unwrap();
    merge_of(&[p0, p1, p2]).path("--json", &out).ok();
    assert!(out.exists());
}

#[test]
fn shard_flags_are_checked() {
    let dir = TestDir::new();
    let b = Bench::new(dir.path(), 50, 10, 8, false, 2);
    let part = b.path("x.part");
    let cli = bench_cli(&b);
    cli.clone()
        .flag("--shard", "3/3")
        .path("--partial", &part)
        .fails_with("expected I/N with 0 <= I < N", &part);
    // a similarity matrix given as a file is the whole input: it is not split
    let gt = crate::util::write(dir.path(), "gt.csv", "query,matching_references\n0,1\n");
    let sim = crate::util::write_npy_f64(dir.path(), "sim.npy", &[vec![0.5, 0.2], vec![0.1, 0.9]]);
    Cli::new("vpr-eval")
        .flag("--similarity", format!("m={}", s(&sim)))
        .path("--gt", &gt)
        .flag("--shard", "0/2")
        .path("--partial", &part)
        .fails_with(
            "similarity matrices given as files and two sequences run in one process",
            &part,
        );
}

#[test]
fn vpr_eval_matrix_shards_merge_into_the_whole_document() {
    let dir = TestDir::new();
    let b = Bench::new(dir.path(), 301, 40, 16, false, 8);
    let mut db: ndarray::Array2<f32> = ndarray_npy::read_npy(b.path("db.npy")).unwrap();
    db.row_mut(7).fill(0.0);
    ndarray_npy::write_npy(b.path("db.npy"), &db).unwrap();
    // a second method: the same rows in another order
    let other = db.select(ndarray::Axis(0), &(0..301).rev().collect::<Vec<_>>());
    ndarray_npy::write_npy(b.path("db2.npy"), &other).unwrap();
    let lines = |extra: usize| -> String {
        let rows = (0..40).map(|q| {
            let refs: Vec<String> = (0..1 + extra)
                .map(|k| ((7 * q + k) % 301).to_string())
                .collect();
            format!("{q},{}", refs.join(" "))
        });
        format!(
            "query,matching_references\n{}\n",
            rows.collect::<Vec<_>>().join("\n")
        )
    };
    let gt = crate::util::write(dir.path(), "gt.csv", &lines(1));
    let soft = crate::util::write(dir.path(), "soft.csv", &lines(3));
    let base = b
        .command(&[])
        .flag("--database", format!("n={}", s(&b.path("db2.npy"))))
        .path("--queries", &b.path("queries.npy"));
    let (gt, soft) = (s(&gt), ["--gt", s(&gt), "--gt-soft", s(&soft)]);
    // the ground truth as a boolean .npy matrix of database x queries
    let mut by_db = ndarray::Array2::from_elem((301, 40), false);
    (0..40).for_each(|q| by_db[[(3 * q + 1) % 301, q]] = true);
    let npy = b.path("gt_db_by_query.npy");
    ndarray_npy::write_npy(&npy, &by_db).unwrap();
    let layout = ["--gt", s(&npy), "--layout", "db-by-query"];
    let forms: [&[&str]; 4] = [
        &["--gt", gt],
        &["--gt", gt, "--mode", "single", "--thresholds", "9"],
        &soft,
        &layout,
    ];
    for (f, form) in forms.iter().enumerate() {
        let cli = form.iter().fold(base.clone(), |c, a| c.arg(a));
        let json = b.path("whole.json");
        let (table, err) = run_ok_with_stderr(&cli.clone().path("--json", &json).args());
        assert!(
            err.contains("db.npy: 1 descriptor row is all zeros"),
            "{err}"
        );
        let whole = (table, std::fs::read(&json).unwrap(), err);
        // 400 shards of 301 rows: some hold none
        let counts: &[usize] = if f == 0 { &[1, 2, 7, 400] } else { &[1, 2, 7] };
        for &count in counts {
            let parts = shards(&cli, count, &b.path(&format!("m{f}-{count}")));
            let mj = b.path("merged.json");
            let merging = merge_of(&parts).path("--json", &mj);
            let (table, err) = run_ok_with_stderr(&merging.args());
            let merged = (table, std::fs::read(&mj).unwrap(), err);
            assert!(merged == whole, "{form:?}, {count} shards");
        }
    }
}

#[test]
fn report_shards_merge_into_the_whole_folder() {
    let dir = TestDir::new();
    crate::util::simulated(dir.path(), 3, 4, 1.0, (10.0, 12.0));
    let config = dir.path().join("experiments.toml");
    let cli = Cli::new("report").path("--config", &config);
    let whole = dir.path().join("whole");
    cli.clone().path("--out", &whole).ok();
    let whole = contents(&whole);
    assert!(whole.iter().any(|(p, _)| p.ends_with("report.html")));
    for count in [1, 2, 7] {
        let parts = shards(&cli, count, &dir.path().join(format!("r{count}")));
        let out = dir.path().join(format!("m{count}"));
        merge(&parts, &["--out", s(&out)]);
        assert!(contents(&out) == whole, "{count} shards: the report folder");
    }
    // a report's partials make no JSON document
    let parts = shards(&cli, 2, &dir.path().join("again"));
    let json = dir.path().join("x.json");
    merge_of(&parts)
        .path("--json", &json)
        .fails_with("--out DIR: where the report goes", &json);
}

#[test]
fn a_report_request_refuses_an_experiments_file_changed_since() {
    use submerge_core::partials::run_shard;
    use submerge_core::progress::NoProgress;
    use submerge_core::shards::Shard;
    let dir = TestDir::new();
    crate::util::simulated(dir.path(), 2, 4, 1.0, (10.0, 12.0));
    let config = dir.path().join("experiments.toml");
    let request = submerge_report::build::report_request(&config, "t").unwrap();
    // unchanged: the shard runs
    run_shard(request.clone(), Shard::new(0, 2).unwrap(), &NoProgress).unwrap();
    // a dataset dropped after the request was made (as between a notebook and its workers)
    let text = std::fs::read_to_string(&config).unwrap();
    let second = text
        .find("[[dataset]]")
        .and_then(|a| text[a + 1..].find("[[dataset]]").map(|b| a + 1 + b));
    std::fs::write(&config, &text[..second.unwrap()]).unwrap();
    let e = run_shard(request, Shard::new(1, 2).unwrap(), &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("experiments.toml: has changed since the report's request was made"),
        "{e}"
    );
}

#[test]
fn vpr_eval_sequence_shards_merge_into_the_whole_document() {
    let dir = TestDir::new();
    let r = run(dir.path(), 3000);
    let forms: [&[&str]; 3] = [
        &[],
        &["--mode", "single"],
        &["--thresholds", "30", "--at", "0.5"],
    ];
    for (f, form) in forms.iter().enumerate() {
        let cli = form.iter().fold(r.command("vpr-eval"), |c, a| c.arg(a));
        let cli = cli.flag("--exclude-window", "20").flag("--eps-rot", "180");
        let json = dir.path().join("whole.json");
        let table = cli.clone().path("--json", &json).ok();
        let json = contents(&json);
        for count in [1, 2, 7] {
            let parts = shards(&cli, count, &dir.path().join(format!("s{f}-{count}")));
            let mj = dir.path().join("merged.json");
            assert_eq!(
                merge(&parts, &["--json", s(&mj)]),
                table,
                "{form:?}, {count}"
            );
            assert!(contents(&mj) == json, "{form:?}, {count} shards: the JSON");
        }
    }
}

#[test]
fn a_partial_of_another_build_is_named_as_such() {
    let dir = TestDir::new();
    let b = Bench::new(dir.path(), 40, 5, 8, false, 4);
    let parts = shards(&bench_cli(&b), 1, &b.path("p"));
    let bytes = std::fs::read(&parts[0]).unwrap();
    let text = String::from_utf8_lossy(&bytes[..40]).into_owned();
    let first = text.lines().next().unwrap().to_string();
    let old = b.path("old.part");
    let mut renamed = b"submerge partial 0.0.9 format 1".to_vec();
    renamed.extend_from_slice(&bytes[first.len()..]);
    std::fs::write(&old, renamed).unwrap();
    let out = b.path("out.json");
    merge_of(&[&old]).path("--json", &out).fails_with(
        "old.part: a partial of submerge 0.0.9 format 1, not of this submerge",
        &out,
    );
}

/// `S_vpr` from merged shards equals the unsharded one in every distance and frame pair
/// (which the documents do not show), on frames with exact duplicates and blank rows, for
/// both metrics, every screening and several splits.
#[test]
fn merged_s_vpr_has_the_same_distances_and_frame_pairs() {
    use submerge_core::descriptors::{DescriptorMatrix, Metric};
    use submerge_core::distances::{Screening, vpr_distances_part, vpr_distances_with};
    use submerge_core::progress::NoProgress;
    use submerge_core::shards::Shard;
    use submerge_core::submaps::Submaps;
    use submerge_core::timestamp::Nanos;
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let n = 5000;
    let labels = uneven_labels(&mut rng, n, 30..600);
    let times: Vec<Nanos> = (0..n as i64).map(Nanos::from_seconds).collect();
    let submaps = Submaps::new(&times, &labels);
    let few: Vec<Vec<f64>> = (0..7)
        .map(|_| (0..20).map(|_| rng.gen_range(-1.0..1.0)).collect())
        .collect();
    // rows drawn from 7 vectors (exact ties everywhere), every 50th blank
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| match i % 50 {
            0 => vec![0.0; 20],
            _ => few[rng.gen_range(0..7)].clone(),
        })
        .collect();
    let matrix = DescriptorMatrix::from_rows_f64(&rows).unwrap();
    let order: Vec<usize> = (0..n).collect();
    for metric in [Metric::Cosine, Metric::Euclidean] {
        for screening in [
            Screening::F32,
            Screening::F64,
            Screening::Bf16,
            Screening::Int8,
            Screening::Int16,
        ] {
            let whole =
                vpr_distances_with(&matrix, &order, &submaps, metric, screening, &NoProgress)
                    .unwrap();
            for count in [2, 3, 11] {
                let merged = (0..count)
                    .map(|i| {
                        let shard = Shard::new(i, count).unwrap();
                        vpr_distances_part(
                            &matrix,
                            &order,
                            &submaps,
                            metric,
                            screening,
                            shard,
                            &NoProgress,
                        )
                        .unwrap()
                    })
                    .reduce(|a, b| a.merge(b))
                    .unwrap()
                    .into_distances()
                    .unwrap();
                assert_eq!(
                    merged.distances, whole.distances,
                    "{metric:?} {screening:?} {count}"
                );
                assert_eq!(
                    merged.pairs, whole.pairs,
                    "{metric:?} {screening:?} {count}"
                );
            }
        }
    }
}
