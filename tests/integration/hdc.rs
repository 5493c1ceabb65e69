//! `submerge describe hdc`: local features from files (per image, or one archive) and ORB
//! features of images, aggregated by HDC; against a NumPy reimplementation (skipped
//! without NumPy, failed then under `SUBMERGE_REQUIRE_ORACLES`), the library, and on
//! Corridor against the published methods.

use std::path::{Path, PathBuf};

use ndarray::{Array1, Array2};
use ndarray_npy::NpzWriter;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use submerge_core::input::descriptors::read_descriptor_file;
use submerge_describe::hdc::{Basis, ImageFeatures, aggregate};

use crate::util::{Cli, TestDir, python_imports, run_err, run_ok, s, stderr};

/// Random local features of one image: `k` keypoints in a 640 x 480 image, `d`-D.
fn random_image(rng: &mut ChaCha8Rng, k: usize, d: usize) -> ImageFeatures {
    ImageFeatures {
        keypoints: (0..k)
            .map(|_| (rng.gen_range(0.0..640.0), rng.gen_range(0.0..480.0)))
            .collect(),
        descriptors: (0..k * d).map(|_| rng.gen_range(-1.0f64..1.0)).collect(),
        dim: d,
        size: (640.0, 480.0),
    }
}

fn keypoint_array(f: &ImageFeatures) -> Array2<f32> {
    Array2::from_shape_fn((f.len(), 2), |(i, j)| {
        let p = f.keypoints[i];
        (if j == 0 { p.0 } else { p.1 }) as f32
    })
}

fn descriptor_array(f: &ImageFeatures) -> Array2<f32> {
    Array2::from_shape_fn((f.len(), f.dim), |(i, j)| {
        f.descriptors[i * f.dim + j] as f32
    })
}

/// As the features are stored (float32), so the library sees what the command reads.
fn stored(f: &ImageFeatures) -> ImageFeatures {
    ImageFeatures {
        keypoints: f
            .keypoints
            .iter()
            .map(|p| (f64::from(p.0 as f32), f64::from(p.1 as f32)))
            .collect(),
        descriptors: f.descriptors.iter().map(|&v| f64::from(v as f32)).collect(),
        ..f.clone()
    }
}

/// Writes one `.npz` per image as a Python extractor would (`np.savez`).
fn write_image_file(path: &Path, f: &ImageFeatures) {
    let mut npz = NpzWriter::new(std::fs::File::create(path).unwrap());
    npz.add_array("keypoints", &keypoint_array(f)).unwrap();
    npz.add_array("descriptors", &descriptor_array(f)).unwrap();
    npz.add_array(
        "image_size",
        &Array1::from(vec![f.size.0 as i64, f.size.1 as i64]),
    )
    .unwrap();
    npz.finish().unwrap();
}

/// Five images of 16-D features in `dir/features/`, named by timestamps.
pub fn feature_folder(dir: &Path, seed: u64) -> (PathBuf, Vec<ImageFeatures>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let folder = dir.join("features");
    std::fs::create_dir_all(&folder).unwrap();
    let images: Vec<ImageFeatures> = [30, 55, 12, 40, 21]
        .iter()
        .map(|&k| random_image(&mut rng, k, 16))
        .collect();
    for (i, f) in images.iter().enumerate() {
        write_image_file(&folder.join(format!("{}.npz", 1000 + i)), f);
    }
    (folder, images)
}

fn read_rows(path: &Path) -> Vec<Vec<f64>> {
    let d = read_descriptor_file(path).unwrap();
    (0..d.matrix.rows())
        .map(|r| d.matrix.as_dense().unwrap().row_f64(r))
        .collect()
}

#[test]
fn local_feature_files_give_the_library_s_aggregation() {
    let dir = TestDir::new();
    let (folder, images) = feature_folder(dir.path(), 1);
    let (out, basis) = (dir.path().join("hdc.npz"), dir.path().join("basis.npz"));
    let printed = run_ok(&[
        "describe",
        "hdc",
        "--local-features",
        s(&folder),
        "--dims",
        "512",
        "--save-basis",
        s(&basis),
        "--out",
        s(&out),
        "-q",
    ]);
    assert!(
        printed.contains("5 HDC descriptors of 512 dimensions"),
        "{printed}"
    );
    let file = read_descriptor_file(&out).unwrap();
    assert_eq!(
        file.timestamps.as_deref(),
        Some(
            &[1000, 1001, 1002, 1003, 1004].map(submerge_core::timestamp::Nanos::from_seconds)[..]
        )
    );
    let b = Basis::read(&basis).unwrap();
    assert_eq!(b, {
        let mut seeded = Basis::new(16, {
            let mut p = submerge_describe::hdc::HdcParams::default();
            p.dims = 512;
            p
        })
        .unwrap();
        seeded.params.seed = 0;
        seeded
    });
    for (r, f) in images.iter().enumerate() {
        let expected = aggregate(&b, &stored(f));
        let got = file.matrix.as_dense().unwrap().row_f64(r);
        for (g, e) in got.iter().zip(&expected) {
            assert_eq!(*g, f64::from(*e as f32));
        }
    }
    // The same basis read back gives the same descriptors; .npy output is the matrix alone.
    let npy = dir.path().join("hdc.npy");
    run_ok(&[
        "describe",
        "hdc",
        "--local-features",
        s(&folder),
        "--basis",
        s(&basis),
        "--out",
        s(&npy),
        "-q",
    ]);
    assert_eq!(read_rows(&npy), read_rows(&out));
    assert!(read_descriptor_file(&npy).unwrap().timestamps.is_none());
}

#[test]
fn equals_a_numpy_reimplementation() {
    if !python_imports("numpy", "pip install numpy") {
        return;
    }
    let dir = TestDir::new();
    let (folder, _) = feature_folder(dir.path(), 2);
    let (out, basis) = (dir.path().join("hdc.npz"), dir.path().join("basis.npz"));
    run_ok(&[
        "describe",
        "hdc",
        "--local-features",
        s(&folder),
        "--dims",
        "1024",
        "--grid-x",
        "4",
        "--grid-y",
        "3",
        "--seed",
        "7",
        "--save-basis",
        s(&basis),
        "--out",
        s(&out),
        "-q",
    ]);
    let reference = dir.path().join("numpy.npy");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&folder)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let mut args = vec![basis.as_path(), reference.as_path()];
    args.extend(files.iter().map(PathBuf::as_path));
    crate::util::run_python_script("hdc_numpy.py", &args);
    let theirs: Array2<f64> = ndarray_npy::read_npy(&reference).unwrap();
    let ours = read_rows(&out);
    assert_eq!(theirs.nrows(), ours.len());
    for (r, row) in ours.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            // Ours is stored as float32.
            assert!(
                (v - theirs[[r, c]]).abs() < 1e-6,
                "row {r} dimension {c}: {v} against NumPy's {}",
                theirs[[r, c]]
            );
        }
    }
}

#[test]
fn one_archive_for_all_images_equals_one_file_per_image() {
    let dir = TestDir::new();
    let (folder, images) = feature_folder(dir.path(), 3);
    let archive = dir.path().join("all.npz");
    {
        let mut npz = NpzWriter::new(std::fs::File::create(&archive).unwrap());
        let kp = ndarray::concatenate(
            ndarray::Axis(0),
            &images
                .iter()
                .map(keypoint_array)
                .collect::<Vec<_>>()
                .iter()
                .map(|a| a.view())
                .collect::<Vec<_>>(),
        )
        .unwrap();
        let desc = ndarray::concatenate(
            ndarray::Axis(0),
            &images
                .iter()
                .map(descriptor_array)
                .collect::<Vec<_>>()
                .iter()
                .map(|a| a.view())
                .collect::<Vec<_>>(),
        )
        .unwrap();
        npz.add_array("keypoints", &kp).unwrap();
        npz.add_array("descriptors", &desc).unwrap();
        npz.add_array(
            "counts",
            &Array1::from(images.iter().map(|f| f.len() as i64).collect::<Vec<_>>()),
        )
        .unwrap();
        npz.add_array("image_size", &Array1::from(vec![640i32, 480]))
            .unwrap();
        npz.add_array("timestamps", &Array1::from(vec![5.0, 6.0, 7.0, 8.0, 9.0]))
            .unwrap();
        npz.finish().unwrap();
    }
    let (a, b) = (dir.path().join("a.npz"), dir.path().join("b.npz"));
    for (input, out) in [(&folder, &a), (&archive, &b)] {
        run_ok(&[
            "describe",
            "hdc",
            "--local-features",
            s(input),
            "--dims",
            "256",
            "--out",
            s(out),
            "-q",
        ]);
    }
    assert_eq!(read_rows(&a), read_rows(&b));
    assert_eq!(
        read_descriptor_file(&b).unwrap().timestamps.unwrap(),
        [5, 6, 7, 8, 9].map(submerge_core::timestamp::Nanos::from_seconds)
    );
    // One image's file on its own is one descriptor, the same as in the folder.
    let one = dir.path().join("one.npz");
    let first = folder.join("1000.npz");
    run_ok(&[
        "describe",
        "hdc",
        "--local-features",
        s(&first),
        "--dims",
        "256",
        "--out",
        s(&one),
        "-q",
    ]);
    assert_eq!(read_rows(&one)[0], read_rows(&a)[0]);
}

#[test]
fn a_blank_image_s_zero_row_is_read_back_by_evaluate_and_vpr_eval_with_a_warning() {
    // Ten images 10 s apart on a loop: the last revisits the first; image 5 has a single
    // feature, so its descriptor is all zeros.
    let dir = TestDir::new();
    let d = dir.path();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let folder = d.join("features");
    std::fs::create_dir_all(&folder).unwrap();
    let (mut slam_text, mut gt_text) = (String::new(), String::new());
    for i in 0..10 {
        let f = random_image(&mut rng, if i == 5 { 1 } else { 25 }, 8);
        let t = 1000 + 10 * i;
        write_image_file(&folder.join(format!("{t}.npz")), &f);
        let angle = std::f64::consts::TAU * f64::from(i) / 9.0;
        let (x, y) = (40.0 * angle.cos(), 40.0 * angle.sin());
        slam_text.push_str(&format!("{t} {x} {y} 0 0 0 0 1 {}\n", i / 5));
        gt_text.push_str(&format!("{t} {x} {y} 0 0 0 0 1\n"));
    }
    let (slam, gt) = (d.join("slam.txt"), d.join("gt.txt"));
    std::fs::write(&slam, slam_text).unwrap();
    std::fs::write(&gt, gt_text).unwrap();
    let out = d.join("hdc.npz");
    let printed = run_ok(&[
        "describe",
        "hdc",
        "--local-features",
        s(&folder),
        "--dims",
        "256",
        "--out",
        s(&out),
        "-q",
    ]);
    assert!(
        printed.contains("(1 image with fewer than two distinct features is all zeros)"),
        "{printed}"
    );
    let file = read_descriptor_file(&out).unwrap();
    assert_eq!(file.matrix.zero_rows(), 1);
    let warning = "1 descriptor row is all zeros (blank images?): their cosine similarity to every frame is 0";
    let json = d.join("e.json");
    let said = Cli::run("evaluate", &slam, &gt)
        .method("hdc", &out)
        .json(&json)
        .quiet()
        .ok_with_stderr()
        .1;
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(
        e["results"].as_array().is_some_and(|r| !r.is_empty()),
        "{e}"
    );
    assert_eq!(said.matches(warning).count(), 1, "{said}");
    let said = Cli::run("vpr-eval", &slam, &gt)
        .method("hdc", &out)
        .json(&json)
        .ok_with_stderr()
        .1;
    assert!(
        said.contains(&format!("warning: {}: {warning}", out.display())),
        "{said}"
    );
    assert_eq!(said.matches("all zeros").count(), 1, "{said}");
}

#[test]
fn the_output_is_byte_identical_on_one_and_two_threads() {
    let dir = TestDir::new();
    let (folder, _) = feature_folder(dir.path(), 4);
    let out = dir.path().join("t.npz");
    let outputs = crate::util::output_on_threads(
        &[
            "describe",
            "hdc",
            "--local-features",
            s(&folder),
            "--dims",
            "384",
            "--out",
            s(&out),
            "-q",
        ],
        &out,
        &["1", "2"],
    );
    assert_eq!(outputs[0], outputs[1]);
}

/// Runs `describe hdc` on `input`, expecting one error line that contains `expected`, and
/// no output file.
fn fails_with(dir: &Path, input: &Path, extra: &[&str], expected: &str) {
    let out = dir.join("never.npz");
    let mut args = vec![
        "describe",
        "hdc",
        "--local-features",
        s(input),
        "--dims",
        "64",
        "--out",
        s(&out),
    ];
    args.extend_from_slice(extra);
    crate::util::expect_one_line_error(&args, expected, &out);
}

#[test]
fn bad_local_features_get_one_clear_line() {
    let dir = TestDir::new();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let good = random_image(&mut rng, 10, 8);
    let case = |name: &str, f: &dyn Fn(&mut NpzWriter<std::fs::File>)| -> PathBuf {
        let p = dir.path().join(name);
        let mut npz = NpzWriter::new(std::fs::File::create(&p).unwrap());
        f(&mut npz);
        npz.finish().unwrap();
        p
    };
    let size = Array1::from(vec![640.0f64, 480.0]);
    // Fewer descriptors than keypoints.
    let p = case("short.npz", &|n| {
        n.add_array("keypoints", &keypoint_array(&good)).unwrap();
        n.add_array(
            "descriptors",
            &descriptor_array(&good)
                .slice(ndarray::s![..7, ..])
                .to_owned(),
        )
        .unwrap();
        n.add_array("image_size", &size).unwrap();
    });
    fails_with(
        dir.path(),
        &p,
        &[],
        "expected one descriptor per keypoint, found 10 keypoints and 7 descriptors",
    );
    // image_size given as (height, width): a keypoint lies outside.
    let p = case("swapped.npz", &|n| {
        n.add_array("keypoints", &keypoint_array(&good)).unwrap();
        n.add_array("descriptors", &descriptor_array(&good))
            .unwrap();
        n.add_array("image_size", &Array1::from(vec![480.0f64, 640.0]))
            .unwrap();
    });
    let big = good.keypoints.iter().any(|p| p.0 > 481.0);
    assert!(big);
    fails_with(dir.path(), &p, &[], "image_size is (width, height)");
    // A missing array.
    let p = case("nosize.npz", &|n| {
        n.add_array("keypoints", &keypoint_array(&good)).unwrap();
        n.add_array("descriptors", &descriptor_array(&good))
            .unwrap();
    });
    fails_with(dir.path(), &p, &[], "image_size is missing");
    // NaN in a descriptor.
    let p = case("nan.npz", &|n| {
        let mut d = descriptor_array(&good);
        d[[3, 2]] = f32::NAN;
        n.add_array("keypoints", &keypoint_array(&good)).unwrap();
        n.add_array("descriptors", &d).unwrap();
        n.add_array("image_size", &size).unwrap();
    });
    fails_with(dir.path(), &p, &[], "expected a finite value, found NaN");
    // Counts that do not add up.
    let p = case("counts.npz", &|n| {
        n.add_array("keypoints", &keypoint_array(&good)).unwrap();
        n.add_array("descriptors", &descriptor_array(&good))
            .unwrap();
        n.add_array("image_size", &size).unwrap();
        n.add_array("counts", &Array1::from(vec![4i64, 5])).unwrap();
    });
    fails_with(
        dir.path(),
        &p,
        &[],
        "the counts add up to 9, but there are 10 keypoints",
    );
    // Images of different descriptor dimensions in one folder.
    let mixed = dir.path().join("mixed");
    std::fs::create_dir_all(&mixed).unwrap();
    write_image_file(&mixed.join("a.npz"), &good);
    write_image_file(&mixed.join("b.npz"), &random_image(&mut rng, 10, 6));
    fails_with(
        dir.path(),
        &mixed,
        &[],
        "expected local descriptors of 8 dimensions (as the basis), found 6",
    );
    // A folder without features, HDF5, a truncated file, a basis for other descriptors.
    let empty = dir.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    fails_with(dir.path(), &empty, &[], "found none");
    let h5 = dir.write("f.h5", "");
    fails_with(
        dir.path(),
        &h5,
        &[],
        "expected an HDF5 file (hloc's local features: one group per image with keypoints, descriptors and image_size), found an empty file",
    );
    let whole = std::fs::read(mixed.join("a.npz")).unwrap();
    let cut = dir.path().join("cut.npz");
    std::fs::write(&cut, &whole[..whole.len() / 2]).unwrap();
    fails_with(dir.path(), &cut, &[], "cut.npz");
    let basis = dir.path().join("basis6.npz");
    std::fs::write(
        &basis,
        Basis::new(6, Default::default())
            .unwrap()
            .npz_bytes()
            .unwrap(),
    )
    .unwrap();
    let out = dir.path().join("never.npz");
    let e = stderr(&run_err(&[
        "describe",
        "hdc",
        "--local-features",
        s(&mixed.join("a.npz")),
        "--basis",
        s(&basis),
        "--out",
        s(&out),
    ]));
    assert!(
        e.contains("the projection is for local descriptors of 6 dimensions, the features have 8"),
        "{e}"
    );
    assert!(!out.exists());
    // Neither features nor images.
    let e = stderr(&run_err(&["describe", "hdc", "--out", s(&out)]));
    assert!(
        e.contains("give the local features as --local-features PATH"),
        "{e}"
    );
    let e = stderr(&run_err(&[
        "describe",
        "hdc",
        "--images",
        "/no/such/folder",
        "--out",
        s(&out),
    ]));
    assert!(e.contains("/no/such/folder"), "{e}");
    // More local dimensions than holistic ones.
    write_image_file(&mixed.join("b.npz"), &random_image(&mut rng, 10, 8));
    let e = stderr(&run_err(&[
        "describe",
        "hdc",
        "--local-features",
        s(&mixed),
        "--dims",
        "4",
        "--out",
        s(&out),
    ]));
    assert!(e.contains("--dims"), "{e}");
}

/// A textured image of random blocks, and the same scene shifted a few pixels.
fn textured(seed: u64, shift: u32) -> image::GrayImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let blocks: Vec<u8> = (0..40 * 30).map(|_| rng.r#gen()).collect();
    image::GrayImage::from_fn(320, 240, |x, y| {
        let (bx, by) = (((x + shift) / 8).min(39) as usize, (y / 8) as usize);
        image::Luma([blocks[by * 40 + bx]])
    })
}

#[test]
fn orb_features_of_images_place_a_shifted_view_nearest_its_scene() {
    let dir = TestDir::new();
    let images = dir.path().join("img");
    std::fs::create_dir_all(&images).unwrap();
    textured(1, 0).save(images.join("0.png")).unwrap();
    textured(2, 0).save(images.join("1.png")).unwrap();
    textured(1, 3).save(images.join("2.png")).unwrap();
    let out = dir.path().join("orb-hdc.npz");
    let printed = run_ok(&[
        "describe",
        "hdc",
        "--images",
        s(&images),
        "--out",
        s(&out),
        "-q",
    ]);
    assert!(printed.contains("from ORB features"), "{printed}");
    let rows = read_rows(&out);
    assert_eq!((rows.len(), rows[0].len()), (3, 4096));
    let cos = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let (same, other) = (cos(&rows[2], &rows[0]), cos(&rows[2], &rows[1]));
    assert!(
        same > other + 0.2,
        "shifted view: {same} against another scene: {other}"
    );
}

#[test]
fn orb_hdc_on_corridor_against_the_published_methods() {
    let Some((query, refs, gt)) = crate::util::corridor() else {
        return;
    };
    let dir = TestDir::new();
    let (q, r) = (dir.path().join("q.npz"), dir.path().join("r.npz"));
    for (images, out) in [(&query, &q), (&refs, &r)] {
        run_ok(&[
            "describe",
            "hdc",
            "--images",
            s(images),
            "--out",
            s(out),
            "-q",
        ]);
    }
    let (auc, r1) =
        crate::util::vpr_eval_auc_r1("orb-hdc", &r, &q, &gt, &dir.path().join("v.json"));
    eprintln!("ORB-HDC on Corridor: AUC {auc}, R@1 {r1}");
    // Regression values for the defaults (4096 dims, 5 x 7 attractors, seed 1, 1000 ORB
    // features), reported in the README beside ORB-BOW and the ten published methods. They
    // depend on the JPEG decoder: zune-jpeg, or libjpeg-turbo (as OpenCV and PIL decode).
    let (want_auc, want_r1) = if submerge_describe::images::JPEG_DECODER == "libjpeg-turbo" {
        (0.39741, 0.6216)
    } else {
        (0.39725, 0.6396)
    };
    assert!(
        (auc - want_auc).abs() < 5e-5,
        "ORB-HDC AUC on Corridor: {auc}"
    );
    assert!((r1 - want_r1).abs() < 5e-5, "ORB-HDC R@1 on Corridor: {r1}");
}
