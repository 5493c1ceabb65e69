//! hloc's HDF5 feature files: the small files in `tests/data/hloc` (written by h5py as
//! hloc writes them), and with h5py installed, files written from a simulated run and from
//! local features, which must give the same numbers as the equivalent `.npy` / `.npz`.

use std::path::{Path, PathBuf};

use submerge_core::descriptors::Storage;
use submerge_core::input::descriptors::read_descriptor_file;
use submerge_core::input::hloc::LocalFeatureFile;
use submerge_core::timestamp::Nanos;

use crate::util::{Cli, TestDir, python_imports, run_python_script, simulated};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/hloc")
        .join(name)
}

/// The values `make_hloc_files.py fixtures` writes: row k of 8 values.
fn fixture_rows() -> Vec<Vec<f64>> {
    (0..6)
        .map(|k| {
            (0..8)
                .map(|j| ((8 * k + j) % 7) as f64 / 4.0 - 0.75)
                .collect()
        })
        .collect()
}

#[test]
fn global_features_are_rows_with_the_timestamps_of_their_names() {
    for (name, half) in [("global.h5", false), ("global-half.h5", true)] {
        let file = read_descriptor_file(&fixture(name)).unwrap();
        let m = file.matrix.as_dense().unwrap();
        assert_eq!((m.rows(), m.dim()), (6, 8), "{name}");
        assert_eq!(matches!(m.storage(), Storage::F16(_)), half, "{name}");
        let rows: Vec<Vec<f64>> = (0..6).map(|r| m.row_f64(r)).collect();
        assert_eq!(rows, fixture_rows(), "{name}");
        let times: Vec<Nanos> = (0..6)
            .map(|k| Nanos(1403715273262142976 + 50_000_000 * k))
            .collect();
        assert_eq!(file.timestamps, Some(times), "{name}");
    }
}

#[test]
fn local_features_are_transposed_to_one_row_per_keypoint() {
    let file = LocalFeatureFile::open(&fixture("local.h5")).unwrap();
    assert_eq!(file.names().len(), 3);
    let counts: Vec<usize> = (0..3)
        .map(|i| file.image(i).unwrap().keypoints.len())
        .collect();
    assert_eq!(counts, vec![5, 0, 3]);
    let first = file.image(0).unwrap();
    assert_eq!((first.dim, first.image_size), (16, (640.0, 480.0)));
    assert_eq!(first.descriptors.len(), 5 * 16);
    assert_eq!(
        file.timestamps().unwrap()[2],
        Nanos(1403715273262142976 + 100_000_000)
    );
    // Each file names what it holds when given for the other.
    let e = LocalFeatureFile::open(&fixture("global.h5"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("these are global features"), "{e}");
    let e = read_descriptor_file(&fixture("local.h5"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("these are local features"), "{e}");
}

#[test]
fn truncated_and_foreign_files_get_one_line() {
    let dir = TestDir::new();
    let bytes = std::fs::read(fixture("global.h5")).unwrap();
    for (name, cut) in [("half.h5", bytes.len() / 2), ("tail.h5", bytes.len() - 100)] {
        let p = dir.path().join(name);
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let e = read_descriptor_file(&p).unwrap_err().to_string();
        assert!(e.starts_with(&p.display().to_string()), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let run = dir.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    let out = dir.path().join("out.json");
    let slam = crate::util::write(&run, "slam.txt", "0 0 0 0 0 0 0 1 0\n1 0 0 0 0 0 0 1 1\n");
    let gt = crate::util::write(&run, "gt.txt", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
    let npy = crate::util::write(&run, "not.h5", "\u{93}NUMPY");
    Cli::run("evaluate", &slam, &gt)
        .method("x", &fixture("local.h5"))
        .json(&out)
        .fails_with("these are local features", &out);
    Cli::run("evaluate", &slam, &gt)
        .method("x", &npy)
        .json(&out)
        .fails_with("not.h5", &out);
}

#[test]
fn hostile_files_get_one_line_not_a_crash() {
    let hostile = |name: &str| fixture(&format!("hostile/{name}"));
    let one_line = |e: String, expected: &str| {
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.contains(expected), "{expected:?} not in {e}");
    };
    for (name, expected) in [
        (
            "declared-huge.h5",
            "declares more data than a file of 578 bytes holds",
        ),
        ("cycle.h5", "its links form a cycle"),
        ("bfloat16.h5", "a 16-bit float that is not IEEE float16"),
    ] {
        let e = read_descriptor_file(&hostile(name))
            .unwrap_err()
            .to_string();
        one_line(e, expected);
    }
    // No keypoints, with keypoints of shape 0 x 0: an image without features.
    let empty = LocalFeatureFile::open(&hostile("keypoints-0x0.h5")).unwrap();
    let f = empty.image(0).unwrap();
    assert_eq!((f.keypoints.len(), f.dim), (0, 16));
    let flat = LocalFeatureFile::open(&hostile("descriptors-1d.h5")).unwrap();
    let e = flat.image(0).unwrap_err().to_string();
    one_line(e, "expected d x 0 descriptors as hloc stores them");
    let dir = TestDir::new();
    let out = dir.path().join("hdc.npz");
    Cli::new("describe hdc")
        .path("--local-features", &hostile("descriptors-1d.h5"))
        .path("--out", &out)
        .arg("-q")
        .fails_with("found shape [16]", &out);
}

/// `evaluate --json` on a simulated session with `desc` as `sim-strong`.
fn evaluate_json(session: &Path, desc: &Path) -> String {
    let json = session.join("out.json");
    Cli::session("evaluate", session)
        .method("sim-strong", desc)
        .json(&json)
        .ok();
    std::fs::read_to_string(json).unwrap()
}

#[test]
fn h5py_global_features_give_the_numbers_of_the_npy() {
    if !python_imports("h5py, numpy", "pip install h5py numpy") {
        return;
    }
    let dir = TestDir::new();
    simulated(dir.path(), 1, 4, 1.0, (20.0, 25.0));
    let session = dir.path().join("session-1");
    let npy = session.join("descriptors/sim-strong.npy");
    let h5 = dir.path().join("h5");
    run_python_script(
        "make_hloc_files.py",
        &[Path::new("global"), &session.join("slam.txt"), &npy, &h5],
    );
    let expected = evaluate_json(&session, &npy);
    for name in ["hloc.h5", "gzip.h5", "fletcher.h5", "f64.h5", "names.h5"] {
        assert_eq!(evaluate_json(&session, &h5.join(name)), expected, "{name}");
    }
    assert_eq!(
        evaluate_json(&session, &h5.join("half.h5")),
        evaluate_json(&session, &h5.join("half.npy")),
        "float16 (hloc's as_half)"
    );
    // HDF5 2.0 (h5py >= 3.16) writes chunked datasets with libver="latest" in a layout
    // that the reader refuses with a hint; older HDF5 writes one it reads.
    let latest = h5.join("latest-gzip.h5");
    let result = Cli::session("evaluate", &session)
        .method("sim-strong", &latest)
        .json(&dir.path().join("latest.json"))
        .command()
        .output()
        .unwrap();
    if !result.status.success() {
        let e = crate::util::stderr(&result);
        assert!(
            e.contains(r#"libver="v114""#) && e.lines().count() == 1,
            "{e}"
        );
    } else {
        let json = std::fs::read_to_string(dir.path().join("latest.json")).unwrap();
        assert_eq!(json, expected, "latest-gzip.h5");
    }
}

#[test]
fn h5py_local_features_give_the_hdc_of_the_npz() {
    if !python_imports("h5py, numpy", "pip install h5py numpy") {
        return;
    }
    let dir = TestDir::new();
    let (folder, _) = crate::hdc::feature_folder(dir.path(), 5);
    run_python_script(
        "make_hloc_files.py",
        &[Path::new("local"), &folder, dir.path()],
    );
    let describe = |features: &Path, out: &str| -> Vec<u8> {
        let path = dir.path().join(out);
        Cli::new("describe hdc")
            .path("--local-features", features)
            .flag("--dims", 256)
            .path("--out", &path)
            .arg("-q")
            .ok();
        std::fs::read(path).unwrap()
    };
    assert_eq!(
        describe(&dir.path().join("feats.h5"), "h5.npz"),
        describe(&folder, "npz.npz")
    );
    assert_eq!(
        describe(&dir.path().join("feats-half.h5"), "h5-half.npz"),
        describe(&dir.path().join("half"), "npz-half.npz"),
        "float16 (hloc's as_half)"
    );
}
