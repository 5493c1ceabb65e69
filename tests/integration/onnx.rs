//! `submerge describe onnx`: small models run by tract against onnxruntime on the same
//! pixels (skipped without `pip install onnxruntime numpy`, failed then under
//! `SUBMERGE_REQUIRE_ORACLES`): two built with the `onnx` package (`tiny_vpr.onnx`,
//! `heads.onnx`, by `tests/fixtures/make_onnx_models.py`) and two exported by PyTorch in
//! both of its styles (`gem_cnn_*`, `salad_*`, by `tests/fixtures/export_torch_models.py`),
//! which must also agree with each other; and the errors for wrong models.
//! Needs the `onnx` feature; without it, the command says how to build it.

use std::path::{Path, PathBuf};

fn model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[cfg(not(feature = "onnx"))]
#[test]
fn without_the_feature_the_command_says_how_to_build_it() {
    use crate::util::{run_err, s, stderr};
    let dir = crate::util::TestDir::new();
    let out = dir.path().join("d.npz");
    let e = stderr(&run_err(&[
        "describe",
        "onnx",
        "--model",
        s(&model("tiny_vpr.onnx")),
        "--images",
        s(dir.path()),
        "--out",
        s(&out),
    ]));
    assert!(e.contains("--features onnx"), "{e}");
    assert!(!out.exists());
}

#[cfg(feature = "onnx")]
mod with_tract {
    use std::path::Path;

    use ndarray::{Array2, Array3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use submerge_core::input::descriptors::read_descriptor_file;

    use super::model;
    use crate::util::{python_imports, run_ok, s};

    /// `n` RGB images of `w x h` (smooth gradients plus noise) named `0.png`, `1.png`, ...
    /// in `dir`, with their pixels as `H x W x 3` `.npy` files beside them.
    fn images(dir: &Path, n: usize, w: u32, h: u32) -> Vec<std::path::PathBuf> {
        let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
        std::fs::create_dir_all(dir.join("img")).unwrap();
        (0..n)
            .map(|i| {
                let phase: f64 = rng.gen_range(0.0..6.0);
                let img = image::RgbImage::from_fn(w, h, |x, y| {
                    let t = (x as f64 / 7.0 + phase).sin() * (y as f64 / 5.0).cos();
                    let base = 128.0 + 100.0 * t;
                    image::Rgb([
                        (base + rng.gen_range(-20.0..20.0)).clamp(0.0, 255.0) as u8,
                        (255.0 - base).clamp(0.0, 255.0) as u8,
                        rng.r#gen(),
                    ])
                });
                img.save(dir.join(format!("img/{i}.png"))).unwrap();
                let pixels = Array3::from_shape_fn((h as usize, w as usize, 3), |(y, x, c)| {
                    img.get_pixel(x as u32, y as u32).0[c]
                });
                let p = dir.join(format!("{i}.npy"));
                ndarray_npy::write_npy(&p, &pixels).unwrap();
                p
            })
            .collect()
    }

    fn rows(path: &Path) -> Vec<Vec<f64>> {
        let d = read_descriptor_file(path).unwrap();
        (0..d.matrix.rows())
            .map(|r| d.matrix.as_dense().unwrap().row_f64(r))
            .collect()
    }

    /// The arguments of `describe onnx --model m --images img --out out`, then `extra`.
    fn onnx_args<'a>(m: &'a Path, img: &'a Path, out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
        let mut args = vec![
            "describe",
            "onnx",
            "--model",
            s(m),
            "--images",
            s(img),
            "--out",
            s(out),
        ];
        args.extend_from_slice(extra);
        args
    }

    fn describe(dir: &Path, out: &Path, extra: &[&str]) -> String {
        let m = model("tiny_vpr.onnx");
        let img = dir.join("img");
        let args = onnx_args(&m, &img, out, &[&["-q"], extra].concat());
        run_ok(&args)
    }

    /// Runs `name` (input `h x w`) through submerge and onnxruntime on the same `n` images
    /// and returns the largest difference of the descriptors.
    fn against_onnxruntime(name: &str, w: u32, h: u32, dims: usize) -> Option<f64> {
        if !python_imports("numpy, onnxruntime", "pip install numpy onnxruntime") {
            return None;
        }
        let dir = crate::util::TestDir::new();
        let pixels = images(dir.path(), 7, w, h);
        let out = dir.path().join("d.npz");
        let m = model(name);
        let img = dir.path().join("img");
        // Batches of 3: the last one is padded.
        let printed = run_ok(&onnx_args(&m, &img, &out, &["--batch", "3", "-q"]));
        assert!(
            printed.contains(&format!("7 descriptors of {dims} dimensions")),
            "{printed}"
        );
        assert!(
            printed.contains(&format!("{h} x {w} input, batches of 3")),
            "{printed}"
        );
        let reference = dir.path().join("ort.npy");
        let mut args = vec![m.as_path(), reference.as_path()];
        args.extend(pixels.iter().map(std::path::PathBuf::as_path));
        crate::util::run_python_script("onnx_reference.py", &args);
        let theirs: Array2<f64> = ndarray_npy::read_npy(&reference).unwrap();
        let ours = rows(&out);
        assert_eq!(
            (ours.len(), ours[0].len()),
            (theirs.nrows(), theirs.ncols())
        );
        let mut worst = 0.0f64;
        for (r, row) in ours.iter().enumerate() {
            let norm: f64 = row.iter().map(|v| v * v).sum();
            assert!(
                (norm - 1.0).abs() < 1e-6,
                "row {r} is not unit length: {norm}"
            );
            for (c, &v) in row.iter().enumerate() {
                worst = worst.max((v - theirs[[r, c]]).abs());
            }
        }
        // Different images give different descriptors (the model is not constant).
        let cos: f64 = ours[0].iter().zip(&ours[1]).map(|(a, b)| a * b).sum();
        assert!(cos < 0.9999, "{cos}");
        eprintln!("{name}: tract against onnxruntime, largest difference {worst:e}");
        Some(worst)
    }

    #[test]
    fn tract_equals_onnxruntime_on_a_small_cnn() {
        if let Some(worst) = against_onnxruntime("tiny_vpr.onnx", 64, 48, 32) {
            assert!(worst < 1e-5, "largest difference from onnxruntime: {worst}");
        }
    }

    #[test]
    fn tract_equals_onnxruntime_on_gem_and_netvlad_pooling() {
        if let Some(worst) = against_onnxruntime("heads.onnx", 56, 40, 80) {
            assert!(worst < 1e-5, "largest difference from onnxruntime: {worst}");
        }
    }

    /// The largest difference between the descriptors of two export styles of one model
    /// (the same weights) on the same 5 images.
    fn between_export_styles(a: &str, b: &str, w: u32, h: u32) -> f64 {
        let dir = crate::util::TestDir::new();
        images(dir.path(), 5, w, h);
        let img = dir.path().join("img");
        let mut described = vec![];
        for name in [a, b] {
            let out = dir.path().join(format!("{name}.npz"));
            let m = model(name);
            run_ok(&onnx_args(&m, &img, &out, &["--batch", "2", "-q"]));
            described.push(rows(&out));
        }
        let pairs = described[0]
            .iter()
            .flatten()
            .zip(described[1].iter().flatten());
        pairs.map(|(p, q)| (p - q).abs()).fold(0.0, f64::max)
    }

    // `tests/fixtures/export_torch_models.py` wrote these with PyTorch 2.15: the dynamo
    // exporter's files (opset 20, weights in `.onnx.data`, `value_info` with the symbolic
    // batch on every intermediate tensor, which tract could not unify with the batch it
    // runs at) and the TorchScript exporter's (opset 17, one file, a ScatterND with the
    // constant index -1 in the SALAD head, which tract refused as out of bounds).

    /// Both export styles of `stem` (input `w x h`, `dims`-D descriptors) agree with each
    /// other and with onnxruntime within 1e-5.
    fn both_export_styles_agree(stem: &str, w: u32, h: u32, dims: usize) {
        let (torchscript, dynamo) = (
            format!("{stem}_torchscript.onnx"),
            format!("{stem}_dynamo.onnx"),
        );
        let worst = between_export_styles(&torchscript, &dynamo, w, h);
        assert!(worst < 1e-5, "the two exports of {stem} differ by {worst}");
        for name in [&torchscript, &dynamo] {
            if let Some(worst) = against_onnxruntime(name, w, h, dims) {
                assert!(
                    worst < 1e-5,
                    "{name}: largest difference from onnxruntime: {worst}"
                );
            }
        }
    }

    #[test]
    fn a_gem_cnn_in_both_export_styles_equals_onnxruntime_and_itself() {
        both_export_styles_agree("gem_cnn", 56, 40, 24);
    }

    #[test]
    fn a_salad_head_in_both_export_styles_equals_onnxruntime_and_itself() {
        both_export_styles_agree("salad", 48, 32, 32);
    }

    #[test]
    fn a_dynamo_export_without_its_data_file_names_the_missing_file() {
        let dir = crate::util::TestDir::new();
        images(dir.path(), 1, 56, 40);
        let alone = dir.path().join("gem_cnn_dynamo.onnx");
        std::fs::copy(model("gem_cnn_dynamo.onnx"), &alone).unwrap();
        let (img, out) = (dir.path().join("img"), dir.path().join("never.npz"));
        let args = onnx_args(&alone, &img, &out, &[]);
        crate::util::expect_one_line_error(
            &args,
            "keep it beside the model, under the name it was written with: Canonicalizing ONNX \
             external data path",
            &out,
        );
        // A data file that is there but too short is not called missing.
        std::fs::write(dir.path().join("gem_cnn_dynamo.onnx.data"), [0u8; 16]).unwrap();
        crate::util::expect_one_line_error(&args, "cannot read the ONNX model: ", &out);
        // The weights file given as the model.
        let data = model("gem_cnn_dynamo.onnx.data");
        let args = onnx_args(&data, &img, &out, &[]);
        crate::util::expect_one_line_error(&args, "give the model itself (MODEL.onnx)", &out);
    }

    #[test]
    fn batching_and_threads_do_not_change_the_descriptors() {
        let dir = crate::util::TestDir::new();
        images(dir.path(), 5, 64, 48);
        let (a, b) = (dir.path().join("a.npz"), dir.path().join("b.npz"));
        describe(dir.path(), &a, &["--batch", "1"]);
        describe(dir.path(), &b, &["--batch", "4"]);
        for (x, y) in rows(&a).iter().zip(&rows(&b)) {
            for (p, q) in x.iter().zip(y) {
                assert!((p - q).abs() < 1e-6, "{p} {q}");
            }
        }
        // The same batch size on one and two threads: the same bytes; names are timestamps.
        let (out, m, img) = (
            dir.path().join("t.npz"),
            model("tiny_vpr.onnx"),
            dir.path().join("img"),
        );
        let files = crate::util::output_on_threads(
            &onnx_args(&m, &img, &out, &["--batch", "2", "-q"]),
            &out,
            &["1", "2"],
        );
        assert_eq!(files[0], files[1]);
        let d = read_descriptor_file(&a).unwrap();
        assert_eq!(
            d.timestamps.unwrap(),
            [0, 1, 2, 3, 4].map(submerge_core::timestamp::Nanos::from_seconds)
        );
    }

    #[test]
    fn images_of_another_size_are_resized_to_the_model_s() {
        let dir = crate::util::TestDir::new();
        images(dir.path(), 3, 96, 72);
        let out = dir.path().join("d.npy");
        let printed = describe(dir.path(), &out, &[]);
        assert!(
            printed.contains("3 descriptors of 32 dimensions"),
            "{printed}"
        );
        assert_eq!(rows(&out).len(), 3);
        // Another normalisation gives other descriptors.
        let other = dir.path().join("o.npy");
        describe(
            dir.path(),
            &other,
            &["--mean", "0.5", "0.5", "0.5", "--std", "0.5", "0.5", "0.5"],
        );
        assert_ne!(rows(&out), rows(&other));
    }

    #[test]
    fn wrong_models_and_flags_get_one_clear_line() {
        let dir = crate::util::TestDir::new();
        images(dir.path(), 2, 64, 48);
        let img = dir.path().join("img");
        let out = dir.path().join("never.npz");
        // `describe onnx --model MODEL --images img/ --out never.npz EXTRA...` must fail
        // with one line containing `expected`, and write nothing.
        let fails = |m: &Path, extra: &[&str], expected: &str| {
            let args = onnx_args(m, &img, &out, extra);
            crate::util::expect_one_line_error(&args, expected, &out);
        };
        fails(
            &model("grey_input.onnx"),
            &[],
            "expected N x 3 x H x W (batch, RGB channels, height, width): it has 1 channels",
        );
        let tiny = model("tiny_vpr.onnx");
        fails(
            &tiny,
            &["--size", "32", "32"],
            "--size 32 32 differs from the model's fixed 48 x 64",
        );
        let junk = crate::util::write(dir.path(), "junk.onnx", "not a model");
        fails(&junk, &[], "cannot read the ONNX model");
        fails(&dir.path().join("missing.onnx"), &[], "missing.onnx");
        fails(
            &tiny,
            &["--std", "0", "1", "1"],
            "positive standard deviations",
        );
        let bad = crate::util::write(dir.path(), "img/2.png", "not an image");
        fails(&tiny, &[], s(&bad));
        // A JPEG cut short (a copy interrupted, say) is refused, not filled with grey.
        std::fs::remove_file(&bad).unwrap();
        let jpeg = std::fs::read(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/jpeg/progressive.jpg"),
        )
        .unwrap();
        let cut = dir.path().join("img/3.jpg");
        std::fs::write(&cut, &jpeg[..jpeg.len() * 2 / 3]).unwrap();
        fails(
            &tiny,
            &[],
            &format!(
                "{}: expected a JPEG image: the file ends before its image data does (truncated?)",
                s(&cut)
            ),
        );
    }
}
