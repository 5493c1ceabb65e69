//! The benchmark form through the command line: every layout of the positions gives the
//! same document, the thread count changes no byte, R@N and the predictions equal faiss'
//! `IndexFlatL2` with scikit-learn's `radius_neighbors` (VPR-methods-evaluation's
//! evaluation step, `bench/vpr_benchmark_faiss.py`), and bad input gets one line.

use std::path::{Path, PathBuf};

use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use submerge_core::input::npy::{npy_bytes, npz_bytes};

use crate::util::{Cli, TestDir, output_on_threads, python_imports, s, write};

/// A benchmark on disk: `db.npy`, `queries.npy` (float32) and the positions as `.npy`.
pub(crate) struct Bench {
    dir: PathBuf,
    db_pos: Vec<[f64; 2]>,
    q_pos: Vec<[f64; 2]>,
}

impl Bench {
    /// Random unit descriptors of `dim` values; positions on integer metres of a 60 x 60
    /// m square (`integer`) or anywhere in it.
    pub(crate) fn new(
        dir: &Path,
        n_db: usize,
        n_q: usize,
        dim: usize,
        integer: bool,
        seed: u64,
    ) -> Bench {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut rows = |n: usize| -> Array2<f32> {
            let mut a = Array2::from_shape_fn((n, dim), |_| rng.gen_range(-1.0f32..1.0));
            for mut r in a.rows_mut() {
                let norm = r.iter().map(|x| x * x).sum::<f32>().sqrt();
                r.mapv_inplace(|x| x / norm);
            }
            a
        };
        let (db, q) = (rows(n_db), rows(n_q));
        ndarray_npy::write_npy(dir.join("db.npy"), &db).unwrap();
        ndarray_npy::write_npy(dir.join("queries.npy"), &q).unwrap();
        let mut point = |_| {
            let (x, y) = (rng.gen_range(0.0..60.0f64), rng.gen_range(0.0..60.0f64));
            if integer {
                [x.round(), y.round()]
            } else {
                [x, y]
            }
        };
        let db_pos: Vec<[f64; 2]> = (0..n_db).map(&mut point).collect();
        let q_pos: Vec<[f64; 2]> = (0..n_q).map(&mut point).collect();
        let b = Bench {
            dir: dir.to_path_buf(),
            db_pos,
            q_pos,
        };
        b.write_npy("db_pos.npy", &b.db_pos, false);
        b.write_npy("q_pos.npy", &b.q_pos, false);
        b
    }

    pub(crate) fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Positions as an `N x 2` `.npy` of float64, or of int64.
    fn write_npy(&self, name: &str, points: &[[f64; 2]], integer: bool) -> PathBuf {
        let data: Vec<u8> = points
            .iter()
            .flatten()
            .flat_map(|&v| {
                if integer {
                    (v as i64).to_le_bytes()
                } else {
                    v.to_le_bytes()
                }
            })
            .collect();
        let descr = if integer { "<i8" } else { "<f8" };
        let bytes = npy_bytes(descr, false, &format!("({}, 2)", points.len()), &data);
        std::fs::write(self.path(name), bytes).unwrap();
        self.path(name)
    }

    /// `vpr-eval --database m=db.npy --queries queries.npy` with the positions flags.
    pub(crate) fn command(&self, positions: &[&str]) -> Cli {
        let mut c = Cli::new("vpr-eval")
            .flag("--database", format!("m={}", s(&self.path("db.npy"))))
            .path("--queries", &self.path("queries.npy"));
        for a in positions {
            c = c.arg(a);
        }
        c
    }
}

/// Array `name` of the `.npz` archive at `path`: its shape and values.
fn npz_member(path: &Path, name: &str) -> (Vec<usize>, Vec<f64>) {
    let mut archive = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    let mut e = archive.by_name(&format!("{name}.npy")).unwrap();
    submerge_core::input::npy::read_array_f64(&mut e, name).unwrap()
}

/// `points` as text: `east,north` lines under a header, or `path/@east@north@...` lines.
fn text(points: &[[f64; 2]], image_paths: bool) -> String {
    let mut out = if image_paths {
        String::new()
    } else {
        "east,north\n".to_string()
    };
    for (i, p) in points.iter().enumerate() {
        if image_paths {
            out.push_str(&format!("images/@{:?}@{:?}@17@@{i:06}@.jpg\n", p[0], p[1]));
        } else {
            out.push_str(&format!("{:?},{:?}\n", p[0], p[1]));
        }
    }
    out
}

#[test]
fn every_layout_of_the_positions_gives_the_same_document() {
    let dir = TestDir::new();
    let b = Bench::new(dir.path(), 300, 40, 24, true, 7);
    let json = b.path("out.json");
    let run = |flags: &[&str]| -> Vec<u8> {
        b.command(flags).path("--json", &json).ok();
        std::fs::read(&json).unwrap()
    };
    let (dbp, qp) = (b.path("db_pos.npy"), b.path("q_pos.npy"));
    let npy = run(&[
        "--db-positions",
        s(&dbp),
        "--query-positions",
        s(&qp),
        "--radius",
        "5",
    ]);
    let ints = (
        b.write_npy("db_int.npy", &b.db_pos, true),
        b.write_npy("q_int.npy", &b.q_pos, true),
    );
    let csv = (
        write(&b.dir, "db.csv", &text(&b.db_pos, false)),
        write(&b.dir, "q.csv", &text(&b.q_pos, false)),
    );
    let lists = (
        write(&b.dir, "database_images_paths.txt", &text(&b.db_pos, true)),
        write(&b.dir, "queries_images_paths.txt", &text(&b.q_pos, true)),
    );
    for (d, q) in [ints, csv, lists] {
        let other = run(&[
            "--db-positions",
            s(&d),
            "--query-positions",
            s(&q),
            "--radius",
            "5",
        ]);
        assert_eq!(other, npy, "{}", d.display());
    }
    // Patch-NetVLAD's archive: its posDistThr is the radius unless --radius says otherwise
    let member = |points: &[[f64; 2]]| {
        let data: Vec<u8> = points
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        npy_bytes("<f8", false, &format!("({}, 2)", points.len()), &data)
    };
    let thr = npy_bytes("<i8", false, "()", &5i64.to_le_bytes());
    let npz = b.path("gt.npz");
    let archive = npz_bytes(&[
        ("utmQ", member(&b.q_pos)),
        ("utmDb", member(&b.db_pos)),
        ("posDistThr", thr),
    ]);
    std::fs::write(&npz, archive.unwrap()).unwrap();
    assert_eq!(run(&["--positions", s(&npz)]), npy);
    // positions as columns (2 x N, as MATLAB keeps them) read as their transposes
    let columns = |points: &[[f64; 2]]| {
        let data: Vec<u8> = (0..2)
            .flat_map(|k| points.iter().map(move |p| p[k]))
            .flat_map(|v| v.to_le_bytes())
            .collect();
        npy_bytes("<f8", false, &format!("(2, {})", points.len()), &data)
    };
    let thr = npy_bytes("<i8", false, "()", &5i64.to_le_bytes());
    let transposed = npz_bytes(&[
        ("utmDb", columns(&b.db_pos)),
        ("utmQ", columns(&b.q_pos)),
        ("posDistThr", thr),
    ]);
    let npz_t = b.path("gt_columns.npz");
    std::fs::write(&npz_t, transposed.unwrap()).unwrap();
    assert_eq!(run(&["--positions", s(&npz_t)]), npy);
    let wider = run(&["--positions", s(&npz), "--radius", "8"]);
    let doc: serde_json::Value = serde_json::from_slice(&wider).unwrap();
    assert_eq!(doc["radius"], 8.0);
    let doc: serde_json::Value = serde_json::from_slice(&npy).unwrap();
    assert_eq!(doc["radius"], 5.0);
    assert_eq!(doc["queries"], 40);
    let text = String::from_utf8(npy.clone()).unwrap();
    let at = |key: &str| text.find(&format!("\"{key}\": ")).unwrap();
    assert!(
        at("1") < at("5") && at("5") < at("10") && at("10") < at("20"),
        "R@N in the order of N: {text}"
    );
    assert!(doc["recall_at_k"]["1"].is_number() && doc["curve"].as_array().unwrap().len() > 2);
}

#[test]
fn the_thread_count_changes_no_byte_and_the_table_gives_percent() {
    let dir = TestDir::new();
    let b = Bench::new(dir.path(), 700, 150, 300, false, 3);
    let (json, npz) = (b.path("out.json"), b.path("pred.npz"));
    let (dbp, qp) = (b.path("db_pos.npy"), b.path("q_pos.npy"));
    let flags = ["--db-positions", s(&dbp), "--query-positions", s(&qp)];
    for mode in [["--mode", "single"], ["--thresholds", "9"]] {
        let c = b
            .command(&flags)
            .arg(mode[0])
            .arg(mode[1])
            .path("--json", &json);
        let docs = output_on_threads(&c.args(), &json, &["1", "3"]);
        assert_eq!(
            docs[0], docs[1],
            "{mode:?}: the JSON depends on the threads"
        );
    }
    let c = b
        .command(&flags)
        .path("--json", &json)
        .path("--predictions", &npz);
    let docs = output_on_threads(&c.args(), &json, &["1", "2", "3"]);
    assert!(
        docs.windows(2).all(|w| w[0] == w[1]),
        "the JSON depends on the threads"
    );
    let preds = output_on_threads(&c.args(), &npz, &["1", "3"]);
    assert_eq!(preds[0], preds[1], "the predictions depend on the threads");
    let table = c.ok();
    let doc: serde_json::Value = serde_json::from_slice(&docs[0]).unwrap();
    let r1 = doc["recall_at_n"]["1"].as_f64().unwrap();
    assert!(table.contains(&format!("{:.1}", 100.0 * r1)), "{table}");
    assert!(
        table.contains("R@20") && table.contains("of all 150 queries"),
        "{table}"
    );
    // the predictions: the arrays NumPy reads, in the shapes they have
    let archive = zip::ZipArchive::new(std::fs::File::open(&npz).unwrap()).unwrap();
    let mut names: Vec<String> = archive.file_names().map(str::to_string).collect();
    names.sort();
    assert_eq!(
        names,
        [
            "distances.npy",
            "first_positive_rank.npy",
            "positives.npy",
            "predictions.npy"
        ]
    );
    let (shape, predictions) = npz_member(&npz, "predictions");
    assert_eq!(shape, [150, 20]);
    assert!(predictions.iter().all(|&d| (0.0..700.0).contains(&d)));
    let (_, ranks) = npz_member(&npz, "first_positive_rank");
    let hits = ranks.iter().filter(|&&r| r == 1.0).count();
    assert_eq!(hits as f64 / 150.0, r1);
}

/// `python3` runs VPR-methods-evaluation's evaluation step (faiss + scikit-learn) when it
/// can; under `SUBMERGE_REQUIRE_ORACLES` (set by `.ci/run`) it must ([`python_imports`]).
fn faiss_available() -> bool {
    python_imports(
        "faiss, sklearn, numpy",
        "pip install faiss-cpu scikit-learn numpy",
    )
}

#[test]
fn recall_and_predictions_equal_faiss_and_scikit_learn() {
    if !faiss_available() {
        return;
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/vpr_benchmark_faiss.py");
    let dir = TestDir::new();
    // float positions, integer positions (many at exactly the radius), image path lists
    for (k, integer) in [false, true, true].into_iter().enumerate() {
        let b = Bench::new(dir.path(), 2500, 300, 64, integer, 20 + k as u64);
        let (dbp, qp) = match k {
            2 => (
                write(&b.dir, "database_images_paths.txt", &text(&b.db_pos, true)),
                write(&b.dir, "queries_images_paths.txt", &text(&b.q_pos, true)),
            ),
            1 => (
                b.write_npy("db_int.npy", &b.db_pos, true),
                b.write_npy("q_int.npy", &b.q_pos, true),
            ),
            _ => (b.path("db_pos.npy"), b.path("q_pos.npy")),
        };
        let faiss_json = b.path("faiss.json");
        let status = std::process::Command::new("python3")
            .arg(&script)
            .args([
                "--database",
                s(&b.path("db.npy")),
                "--queries",
                s(&b.path("queries.npy")),
            ])
            .args([
                "--db-positions",
                s(&dbp),
                "--query-positions",
                s(&qp),
                "--radius",
                "5",
            ])
            .args(["--json", s(&faiss_json)])
            .status()
            .unwrap();
        assert!(status.success(), "the faiss baseline failed");
        let faiss: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&faiss_json).unwrap()).unwrap();
        let (json, npz) = (b.path("out.json"), b.path("pred.npz"));
        for metric in ["euclidean", "cosine"] {
            b.command(&[
                "--db-positions",
                s(&dbp),
                "--query-positions",
                s(&qp),
                "--radius",
                "5",
            ])
            .flag("--metric", metric)
            .path("--json", &json)
            .path("--predictions", &npz)
            .ok();
            let ours: serde_json::Value =
                serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
            assert_eq!(
                ours["recall_at_n"], faiss["recall_at_n"],
                "{metric}, layout {k}"
            );
            assert_eq!(
                ours["queries_without_positive"],
                faiss["queries_without_positive"]
            );
            let (_, predictions) = npz_member(&npz, "predictions");
            let theirs: Vec<f64> = faiss["predictions"]
                .as_array()
                .unwrap()
                .iter()
                .flat_map(|row| row.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
                .collect();
            assert_eq!(
                predictions, theirs,
                "{metric}, layout {k}: the first 20 predictions of every query"
            );
            let (_, counts) = npz_member(&npz, "positives");
            let want: Vec<f64> = faiss["positives"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p.as_array().unwrap().len() as f64)
                .collect();
            assert_eq!(counts, want, "layout {k}: positives within 5 m");
        }
    }
}

#[test]
fn bad_input_gets_one_line_and_writes_nothing() {
    let dir = TestDir::new();
    let b = Bench::new(dir.path(), 200, 30, 8, false, 1);
    let json = b.path("out.json");
    let (dbp, qp) = (b.path("db_pos.npy"), b.path("q_pos.npy"));
    let fails = |flags: &[&str], expected: &str| {
        let pred = b.path("pred.npz");
        b.command(flags)
            .path("--json", &json)
            .path("--predictions", &pred)
            .fails_with(expected, &json);
        assert!(!pred.exists(), "{flags:?} left the predictions");
    };
    // one position fewer than descriptor rows: both files and both counts named
    let short = b.write_npy("short.npy", &b.db_pos[..199], false);
    let e = format!(
        "{} holds 200 descriptor rows but {} gives 199 positions",
        s(&b.path("db.npy")),
        s(&short)
    );
    fails(
        &["--db-positions", s(&short), "--query-positions", s(&qp)],
        &e,
    );
    let mut nan = b.db_pos.clone();
    nan[3][1] = f64::NAN;
    let nan = b.write_npy("nan.npy", &nan, false);
    fails(
        &["--db-positions", s(&nan), "--query-positions", s(&qp)],
        "row 3: expected finite coordinates",
    );
    let inf = write(&b.dir, "inf.csv", "1,2\n3,inf\n");
    fails(
        &["--db-positions", s(&inf), "--query-positions", s(&qp)],
        "inf.csv:2:",
    );
    let list = write(&b.dir, "paths.txt", "a/@1@2@.jpg\nb/image_0001.jpg\n");
    fails(
        &["--db-positions", s(&list), "--query-positions", s(&qp)],
        "paths.txt:2: expected an image path named",
    );
    for r in ["0", "-3"] {
        fails(
            &[
                "--db-positions",
                s(&dbp),
                "--query-positions",
                s(&qp),
                "--radius",
                r,
            ],
            "--radius",
        );
    }
    let npz = b.path("bad.npz");
    std::fs::write(
        &npz,
        npz_bytes(&[("utmQ", npy_bytes("<f8", false, "(0, 2)", &[]))]).unwrap(),
    )
    .unwrap();
    fails(&["--positions", s(&npz)], "expected arrays utmDb and utmQ");
    fails(&["--positions", s(&dbp)], "expected a NumPy .npz archive");
    fails(
        &["--db-positions", s(&npz), "--query-positions", s(&qp)],
        "give an archive with utmDb and utmQ as --positions",
    );
    fails(
        &[
            "--db-positions",
            s(&b.path("missing.npy")),
            "--query-positions",
            s(&qp),
        ],
        "missing.npy: cannot read",
    );
    let gt = write(&b.dir, "gt.csv", "query,matching_references\n0,0\n");
    let pos = ["--db-positions", s(&dbp), "--query-positions", s(&qp)];
    for other in [
        ["--gt", s(&gt)],
        ["--gt-soft", s(&gt)],
        ["--slam", "no/such/run.txt"],
    ] {
        // named before any file is read: the missing trajectory is not what fails
        fails(
            &[&pos[..], &other[..]].concat(),
            "alone: give them without --gt, --gt-soft",
        );
    }
    fails(&["--db-positions", s(&dbp)], "--query-positions");
    // a failing output leaves none of the others behind (the JSON is written first)
    let nowhere = b.path("no/such/folder/p.npz");
    b.command(&pos)
        .path("--json", &json)
        .path("--predictions", &nowhere)
        .fails_with("p.npz: cannot write", &json);
    // the radius and the predictions belong to positions
    let sim = b.path("s3.npy");
    ndarray_npy::write_npy(&sim, &Array2::<f64>::eye(3)).unwrap();
    let gt3 = write(
        &b.dir,
        "gt3.csv",
        "query,matching_references\n0,0\n1,1\n2,2\n",
    );
    let matrices = Cli::new("vpr-eval")
        .flag("--similarity", format!("s={}", s(&sim)))
        .path("--gt", &gt3)
        .path("--json", &json);
    matrices
        .clone()
        .flag("--radius", 5)
        .fails_with("--radius", &json);
    matrices
        .path("--predictions", &b.path("p.npz"))
        .fails_with("--predictions", &json);
    // database and queries of different dimensions
    let wide = Array2::<f32>::ones((30, 9));
    ndarray_npy::write_npy(b.path("wide.npy"), &wide).unwrap();
    Cli::new("vpr-eval")
        .flag("--database", format!("m={}", s(&b.path("db.npy"))))
        .path("--queries", &b.path("wide.npy"))
        .path("--db-positions", &dbp)
        .path("--query-positions", &qp)
        .path("--json", &json)
        .fails_with("8 dimensions, the queries 9", &json);
    // an empty database: named, with its positions just as empty
    ndarray_npy::write_npy(b.path("empty.npy"), &Array2::<f32>::zeros((0, 8))).unwrap();
    let none = b.write_npy("none.npy", &[], false);
    Cli::new("vpr-eval")
        .flag("--database", format!("m={}", s(&b.path("empty.npy"))))
        .path("--queries", &b.path("queries.npy"))
        .path("--db-positions", &none)
        .path("--query-positions", &qp)
        .path("--json", &json)
        .fails_with("empty.npy: expected descriptor rows, found none", &json);
    // three coordinates for the database, two for the queries
    let three = write(
        &b.dir,
        "three.txt",
        &b.db_pos
            .iter()
            .map(|p| format!("{} {} 0\n", p[0], p[1]))
            .collect::<String>(),
    );
    fails(
        &["--db-positions", s(&three), "--query-positions", s(&qp)],
        "have 3 coordinates, the query positions",
    );
    // positions far from every query: no positive, a line that says what to check
    let far: Vec<[f64; 2]> = b.q_pos.iter().map(|p| [p[0] + 1e4, p[1]]).collect();
    let far = b.write_npy("far.npy", &far, false);
    fails(
        &["--db-positions", s(&dbp), "--query-positions", s(&far)],
        "no query has a database image within 25",
    );

    // latitude and longitude with a radius in metres: a warning, and the document is written
    let degrees: Vec<[f64; 2]> = b
        .db_pos
        .iter()
        .map(|p| [37.7 + p[0] * 1e-5, -122.4 + p[1] * 1e-5])
        .collect();
    let qdeg: Vec<[f64; 2]> = b
        .q_pos
        .iter()
        .map(|p| [37.7 + p[0] * 1e-5, -122.4 + p[1] * 1e-5])
        .collect();
    let (dd, qd) = (
        b.write_npy("deg_db.npy", &degrees, false),
        b.write_npy("deg_q.npy", &qdeg, false),
    );
    let c = b
        .command(&["--db-positions", s(&dd), "--query-positions", s(&qd)])
        .path("--json", &json);
    let out = crate::util::run_ok_with_stderr(&c.args());
    assert!(
        out.1
            .contains("30 of 30 queries have more than half of the database within 25"),
        "{}",
        out.1
    );
    assert!(json.exists());
}

#[test]
fn corridor_with_positions_equals_its_ground_truth_matrix() {
    // Corridor's ground truth (query i matches references i-2..i+2) is positions along the
    // corridor with a radius of 2 frames, as Nordland's 10 frames are: the benchmark form
    // on ORB-HDC descriptors of the real images gives the dense matrix form's numbers.
    let Some((query, refs, gt)) = crate::util::corridor() else {
        return;
    };
    let dir = TestDir::new();
    let d = dir.path();
    let (q, r) = (d.join("q.npz"), d.join("r.npz"));
    for (images, out) in [(&query, &q), (&refs, &r)] {
        Cli::new("describe hdc")
            .path("--images", images)
            .path("--out", out)
            .arg("-q")
            .ok();
    }
    let frames: String = (0..111).map(|i| format!("{i}\n")).collect();
    let positions = write(d, "frames.txt", &frames);
    let (dense, bench) = (d.join("dense.json"), d.join("bench.json"));
    let database = format!("hdc={}", s(&r));
    let base = Cli::new("vpr-eval")
        .flag("--database", &database)
        .path("--queries", &q);
    base.clone().path("--gt", &gt).path("--json", &dense).ok();
    base.path("--db-positions", &positions)
        .path("--query-positions", &positions)
        .flag("--radius", 2)
        .path("--json", &bench)
        .ok();
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
    };
    let (a, b) = (read(&dense), read(&bench));
    for key in ["auc", "r_at_100p", "recall_at_k"] {
        assert_eq!(a[key], b[key], "{key}");
    }
    // every Corridor query has a match, so R@N over all queries is the tutorial's Recall@K
    assert_eq!(b["queries_without_positive"], 0);
    for k in ["1", "5", "10"] {
        assert_eq!(b["recall_at_n"][k], a["recall_at_k"][k], "R@{k}");
    }
}
