//! The ORB extractor's stages against OpenCV on the same pixels (skipped without
//! `python3 -c "import cv2"`: `pip install opencv-python-headless`; failed then under
//! `SUBMERGE_REQUIRE_ORACLES`): FAST corners and scores, the fixed-point Gaussian blur, the
//! bilinear resize, and at OpenCV ORB's own keypoints the orientation and the descriptor bits.

use std::path::Path;
use std::process::Command;

use ndarray::{Array2, Axis};
use submerge_describe::images::{GreyImage, read_grey};
use submerge_describe::orb::{brief, fast, filters, orientation};

use crate::util::{TestDir, shared_data};

const SCRIPT: &str = r#"
import sys, numpy as np, cv2
d = sys.argv[1]
img = np.load(d + "/img.npy")
fast = cv2.FastFeatureDetector_create(20, True, cv2.FAST_FEATURE_DETECTOR_TYPE_9_16)
kp = fast.detect(img)
np.save(d + "/fast.npy", np.array([[k.pt[0], k.pt[1], k.response] for k in kp], dtype=np.float64).reshape(-1, 3))
np.save(d + "/blur.npy", cv2.GaussianBlur(img, (7, 7), 2, sigmaY=2, borderType=cv2.BORDER_REFLECT_101))
h, w = img.shape
size = (int(round(w / 1.2)), int(round(h / 1.2)))
np.save(d + "/resize.npy", cv2.resize(img, size, interpolation=cv2.INTER_LINEAR))
orb = cv2.ORB_create(nfeatures=300, scaleFactor=1.2, nlevels=1, edgeThreshold=19, firstLevel=0,
                     WTA_K=2, scoreType=cv2.ORB_FAST_SCORE, patchSize=31, fastThreshold=20)
kp, desc = orb.detectAndCompute(img, None)
np.save(d + "/orb_kp.npy", np.array([[k.pt[0], k.pt[1], k.angle] for k in kp], dtype=np.float64).reshape(-1, 3))
np.save(d + "/orb_desc.npy", (desc if desc is not None else np.zeros((0, 32), np.uint8)))
# ORB blurs a sub-matrix, so OpenCV takes its floating-point separable path there.
k = cv2.getGaussianKernel(7, 2, cv2.CV_32F)
np.save(d + "/sep.npy", cv2.sepFilter2D(img, -1, k, k, borderType=cv2.BORDER_REFLECT_101))
"#;

fn opencv_available() -> bool {
    crate::util::python_imports("cv2, numpy", "pip install opencv-python-headless")
}

fn to_array(img: &GreyImage) -> Array2<u8> {
    Array2::from_shape_vec((img.height, img.width), img.pixels.clone()).unwrap()
}

fn from_array(a: &Array2<u8>) -> GreyImage {
    GreyImage {
        width: a.ncols(),
        height: a.nrows(),
        pixels: a.iter().copied().collect(),
    }
}

/// A textured test image of its own: random blocks, blurred a little, and a few lines.
fn textured(seed: u64) -> GreyImage {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (w, h) = (203, 151);
    let mut img = GreyImage::filled(w, h, 0);
    for y in 0..h {
        for x in 0..w {
            let block = ((x / 9) * 31 + (y / 7) * 17) % 97;
            img.pixels[y * w + x] = ((block * 53) % 256) as u8;
        }
    }
    for _ in 0..400 {
        let (x, y) = (rng.gen_range(0..w), rng.gen_range(0..h));
        img.pixels[y * w + x] = rng.gen_range(0..=255);
    }
    img
}

fn compare(img: &GreyImage, label: &str) {
    let dir = TestDir::new();
    ndarray_npy::write_npy(dir.path().join("img.npy"), &to_array(img)).unwrap();
    let script = dir.path().join("opencv.py");
    std::fs::write(&script, SCRIPT).unwrap();
    let out = Command::new("python3")
        .arg(&script)
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let load_f =
        |name: &str| -> Array2<f64> { ndarray_npy::read_npy(dir.path().join(name)).unwrap() };
    let load_u =
        |name: &str| -> Array2<u8> { ndarray_npy::read_npy(dir.path().join(name)).unwrap() };

    // FAST: the same corners with the same scores.
    let mut ours: Vec<(usize, usize, i32)> = fast::fast9(img, 20, true)
        .iter()
        .map(|c| (c.x, c.y, c.score))
        .collect();
    let mut theirs: Vec<(usize, usize, i32)> = load_f("fast.npy")
        .axis_iter(Axis(0))
        .map(|r| (r[0] as usize, r[1] as usize, r[2] as i32))
        .collect();
    ours.sort_unstable();
    theirs.sort_unstable();
    assert!(!ours.is_empty(), "{label}");
    assert_eq!(ours, theirs, "{label}: FAST");

    // The fixed-point blur, bit for bit.
    assert_eq!(
        to_array(&filters::gaussian_blur_7(img)),
        load_u("blur.npy"),
        "{label}: blur"
    );

    // Bilinear resize: bit for bit but for OpenCV's scalar tail of each row (the last
    // columns, at most one apart).
    let theirs = load_u("resize.npy");
    let ours = to_array(&filters::resize_linear(img, theirs.ncols(), theirs.nrows()));
    let mut tail = 0;
    for ((y, x), &v) in ours.indexed_iter() {
        let t = theirs[[y, x]];
        if v != t {
            assert!(
                x + 16 >= ours.ncols() && v.abs_diff(t) == 1,
                "{label}: resize at {x},{y}: {v} vs {t}"
            );
            tail += 1;
        }
    }
    eprintln!(
        "{label}: resize differs in {tail} tail pixels of {}",
        ours.len()
    );

    // At OpenCV ORB's keypoints: the orientation, and the descriptor on the image blurred as
    // OpenCV's ORB blurs it.
    let kps = load_f("orb_kp.npy");
    let descs = load_u("orb_desc.npy");
    let sep = from_array(&load_u("sep.npy"));
    let ours_blur = filters::gaussian_blur_7(img);
    let umax = orientation::umax();
    assert!(kps.nrows() > 20, "{label}: {} keypoints", kps.nrows());
    let mut bits_with_our_blur = 0;
    for (k, r) in kps.axis_iter(Axis(0)).enumerate() {
        let (x, y, angle) = (r[0] as f32, r[1] as f32, r[2] as f32);
        let a = orientation::ic_angle(img, x as usize, y as usize, &umax);
        assert!(
            (a - angle).abs() < 1e-3,
            "{label}: angle at {x},{y}: {a} vs {angle}"
        );
        let d = brief::describe(&sep, x, y, angle);
        let expected: Vec<u8> = descs.row(k).to_vec();
        assert_eq!(d.to_vec(), expected, "{label}: descriptor at {x},{y}");
        let mine: [u8; 32] = expected.clone().try_into().unwrap();
        bits_with_our_blur += brief::hamming(&brief::describe(&ours_blur, x, y, angle), &mine);
    }
    eprintln!(
        "{label}: {} keypoints; with the fixed-point blur (ORB-SLAM3's) {:.3} bits of 256 differ on average",
        kps.nrows(),
        f64::from(bits_with_our_blur) / kps.nrows() as f64
    );
}

#[test]
fn fast_blur_resize_orientation_and_descriptors_match_opencv() {
    if !opencv_available() {
        return;
    }
    compare(&textured(1), "generated");
    if let Some(p) = shared_data("vpr-corridor/query/0000010.jpg") {
        compare(&read_grey(Path::new(&p)).unwrap(), "corridor");
    }
}

/// Writes `n` generated images (shifted views of one texture) as PNG files named by
/// timestamp into `dir`.
fn write_images(dir: &Path, n: usize, seed: u64) {
    std::fs::create_dir_all(dir).unwrap();
    let base = textured(seed);
    for k in 0..n {
        let (w, h) = (160u32, 120u32);
        let img = image::GrayImage::from_fn(w, h, |x, y| {
            image::Luma([base.at((x as usize + 3 * k) % base.width, y as usize)])
        });
        img.save(dir.join(format!("{}.png", 100 + k))).unwrap();
    }
}

#[test]
fn vocabulary_train_and_describe_orb_bow_write_what_they_promise() {
    use crate::util::{run_ok, s};
    let dir = TestDir::new();
    let images = dir.path().join("images");
    write_images(&images, 6, 3);
    let voc = dir.path().join("voc.txt");
    let out = run_ok(&[
        "vocabulary",
        "train",
        "--images",
        s(&images),
        "--k",
        "5",
        "--levels",
        "3",
        "--out",
        s(&voc),
        "-q",
    ]);
    assert!(out.contains("words (k = 5, L = 3)"), "{out}");
    let vocabulary = submerge_describe::bow::Vocabulary::read(&voc).unwrap();
    assert!(vocabulary.len() > 10 && vocabulary.len() <= 125);
    let npz = dir.path().join("desc.npz");
    run_ok(&[
        "describe",
        "orb-bow",
        "--images",
        s(&images),
        "--vocabulary",
        s(&voc),
        "--out",
        s(&npz),
        "-q",
    ]);
    let mut r = ndarray_npy::NpzReader::new(std::fs::File::open(&npz).unwrap()).unwrap();
    let indptr: ndarray::Array1<i64> = r.by_name("indptr").unwrap();
    let indices: ndarray::Array1<i64> = r.by_name("indices").unwrap();
    let data: ndarray::Array1<f64> = r.by_name("data").unwrap();
    let shape: ndarray::Array1<i64> = r.by_name("shape").unwrap();
    // Seconds from the file names, written as exact int64 nanoseconds (above 1e10).
    let times: ndarray::Array1<i64> = r.by_name("timestamps").unwrap();
    assert_eq!(shape.to_vec(), vec![6, vocabulary.len() as i64]);
    assert_eq!(indptr.len(), 7);
    assert_eq!(
        times.to_vec(),
        (100..106).map(|s| s * 1_000_000_000).collect::<Vec<i64>>()
    );
    // Every image's vector has unit L1 norm and ascending words.
    for i in 0..6 {
        let (a, b) = (indptr[i] as usize, indptr[i + 1] as usize);
        assert!(b > a);
        let norm: f64 = data.slice(ndarray::s![a..b]).iter().sum();
        assert!((norm - 1.0).abs() < 1e-12);
        assert!(
            indices
                .slice(ndarray::s![a..b])
                .windows(2)
                .into_iter()
                .all(|w| w[0] < w[1])
        );
    }
    // The same vectors as the library computes.
    let files = submerge_describe::images::list_images(&images).unwrap();
    let lib = submerge_describe::bow::describe::describe_images(
        &submerge_describe::images::ImageSource::Files(files),
        &vocabulary,
        &submerge_describe::orb::OrbParams::default(),
        &submerge_core::progress::NoProgress,
    )
    .unwrap();
    let first: Vec<(u32, f64)> = (indptr[0] as usize..indptr[1] as usize)
        .map(|k| (indices[k] as u32, data[k]))
        .collect();
    assert_eq!(first, lib[0]);
    // An image list gives the same file as the folder.
    let list = dir.path().join("list.txt");
    let names: Vec<String> = (0..6).map(|k| format!("images/{}.png", 100 + k)).collect();
    std::fs::write(&list, names.join("\n")).unwrap();
    let npz2 = dir.path().join("desc2.npz");
    run_ok(&[
        "describe",
        "orb-bow",
        "--image-list",
        s(&list),
        "--vocabulary",
        s(&voc),
        "--out",
        s(&npz2),
        "-q",
    ]);
    assert_eq!(std::fs::read(&npz).unwrap(), std::fs::read(&npz2).unwrap());
    // Bad input: one line, no output file.
    let none = dir.path().join("none.npz");
    let broken = images.join("999.png");
    std::fs::write(&broken, b"not a png").unwrap();
    for (args, expected) in [
        (
            vec![
                "describe",
                "orb-bow",
                "--images",
                s(&images),
                "--vocabulary",
                "/nonexistent/voc.txt",
                "--out",
                s(&none),
            ],
            "voc.txt",
        ),
        (
            vec![
                "describe",
                "orb-bow",
                "--images",
                s(&images),
                "--vocabulary",
                s(&voc),
                "--out",
                s(&none),
            ],
            "999.png",
        ),
        (
            vec![
                "describe",
                "orb-bow",
                "--images",
                s(&dir.path().join("empty")),
                "--vocabulary",
                s(&voc),
                "--out",
                s(&none),
            ],
            "empty",
        ),
        (
            vec![
                "vocabulary",
                "train",
                "--images",
                s(&images),
                "--k",
                "1",
                "--out",
                s(&none),
            ],
            "--k",
        ),
    ] {
        crate::util::expect_one_line_error(&args, expected, &none);
    }
    std::fs::remove_file(&broken).unwrap();
    // SciPy reads it (`oracle`: a skip without SciPy, a failure under
    // SUBMERGE_REQUIRE_ORACLES).
    if crate::util::python_imports("scipy.sparse", "pip install scipy") {
        let o = Command::new("python3")
            .args(["-c", "import sys, scipy.sparse as sp; m = sp.load_npz(sys.argv[1]); print(m.shape[0], m.nnz)", s(&npz)])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout);
        assert_eq!(text.trim(), format!("6 {}", indices.len()));
    }
}

/// Reads the bag-of-words rows of an ORB-BOW `.npz`.
fn read_bow(path: &Path) -> Vec<Vec<(u32, f64)>> {
    let file = submerge_core::input::descriptors::read_descriptor_file(path).unwrap();
    file.matrix
        .as_bow()
        .expect("an ORB-BOW file")
        .vectors()
        .to_vec()
}

#[test]
fn evaluate_and_join_take_orb_bow_descriptors() {
    use crate::util::{Cli, run_ok, s};
    use submerge_core::descriptors::bow::l1_score;
    let dir = TestDir::new();
    let images = dir.path().join("images");
    // Twelve frames: two passes over six places (shifted views), in four submaps.
    write_images(&images, 6, 5);
    for k in 0..6 {
        std::fs::copy(
            images.join(format!("{}.png", 100 + k)),
            images.join(format!("{}.png", 106 + k)),
        )
        .unwrap();
    }
    let voc = dir.path().join("voc.txt");
    run_ok(&[
        "vocabulary",
        "train",
        "--images",
        s(&images),
        "--k",
        "6",
        "--levels",
        "3",
        "--out",
        s(&voc),
        "-q",
    ]);
    let npz = dir.path().join("bow.npz");
    run_ok(&[
        "describe",
        "orb-bow",
        "--images",
        s(&images),
        "--vocabulary",
        s(&voc),
        "--out",
        s(&npz),
        "-q",
    ]);
    let labels = [0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3];
    let (mut slam, mut gt) = (String::new(), String::new());
    for (k, label) in labels.iter().enumerate() {
        let t = 100 + k;
        let x = (k % 6) as f64 * 3.0;
        slam.push_str(&format!("{t} {x} 0 0 0 0 0 1 {label}\n"));
        gt.push_str(&format!("{t} {x} 0 0 0 0 0 1\n"));
    }
    let slam = dir.write("slam.txt", &slam);
    let gt = dir.write("gt.txt", &gt);
    let json = dir.path().join("e.json");
    Cli::run("evaluate", &slam, &gt)
        .method("orb", &npz)
        .flag("--rules", "vpr")
        .json(&json)
        .quiet()
        .ok();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let got: Vec<f64> = doc["results"][0]["curve"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|p| p["threshold"].as_f64())
        .collect();
    // The vpr rule's thresholds are S_vpr's entries: 1 - the best L1 score of each submap
    // pair, by brute force over all frame pairs.
    let bow = read_bow(&npz);
    let mut expected = Vec::new();
    for i in 0..4 {
        for j in i + 1..4 {
            let mut best = f64::INFINITY;
            for a in (0..12).filter(|&f| labels[f] == i) {
                for b in (0..12).filter(|&f| labels[f] == j) {
                    best = best.min(1.0 - l1_score(&bow[a], &bow[b]));
                }
            }
            expected.push(best);
        }
    }
    expected.sort_by(f64::total_cmp);
    expected.dedup();
    assert_eq!(got.len(), expected.len(), "{got:?} vs {expected:?}");
    for (g, e) in got.iter().zip(&expected) {
        assert!((g - e).abs() < 1e-12, "{got:?} vs {expected:?}");
    }
    // The second pass repeats the first: identical images score 1, distance 0 (to the
    // rounding of DBoW2's formula, which is not clamped).
    assert!(got[0].abs() < 1e-12, "{}", got[0]);
    // join takes them too.
    let out = dir.path().join("joined");
    Cli::run("join", &slam, &gt)
        .method("orb", &npz)
        .flag("--rule", "vpr")
        .flag("--threshold", "0.5")
        .out(&out)
        .quiet()
        .ok();
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("join.json")).unwrap()).unwrap();
    assert!(!j["edges"].as_array().unwrap().is_empty());
}

#[test]
fn orb_bow_on_corridor_against_the_published_methods() {
    use crate::util::{run_ok, s};
    let Some((query, refs, gt)) = crate::util::corridor() else {
        return;
    };
    let dir = TestDir::new();
    let voc = dir.path().join("voc.txt");
    run_ok(&[
        "vocabulary",
        "train",
        "--images",
        s(&refs),
        "--out",
        s(&voc),
        "-q",
    ]);
    let (q, r) = (dir.path().join("q.npz"), dir.path().join("r.npz"));
    for (images, out) in [(&query, &q), (&refs, &r)] {
        run_ok(&[
            "describe",
            "orb-bow",
            "--images",
            s(images),
            "--vocabulary",
            s(&voc),
            "--out",
            s(out),
            "-q",
        ]);
    }
    let (auc, _) = crate::util::vpr_eval_auc_r1("orb-bow", &r, &q, &gt, &dir.path().join("v.json"));
    // The similarity is the L1 score of every pair: the same AUC from the brute-force matrix.
    let (qb, rb) = (read_bow(&q), read_bow(&r));
    let s_qr = ndarray::Array2::from_shape_fn((qb.len(), rb.len()), |(i, j)| {
        submerge_core::descriptors::bow::l1_score(&qb[i], &rb[j])
    });
    let path = dir.path().join("s.npy");
    ndarray_npy::write_npy(&path, &s_qr).unwrap();
    let json2 = dir.path().join("s.json");
    let sim = format!("orb-bow={}", s(&path));
    run_ok(&[
        "vpr-eval",
        "--similarity",
        &sim,
        "--gt",
        s(&gt),
        "--json",
        s(&json2),
    ]);
    let doc2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json2).unwrap()).unwrap();
    let auc2 = doc2["auc"]
        .as_f64()
        .or_else(|| doc2["methods"][0]["auc"].as_f64())
        .unwrap();
    assert_eq!(auc, auc2);
    // Regression value for the defaults (k 10, L 6, seed 1, 1000 features), reported in the
    // README beside the ten published methods. It depends on the JPEG decoder: zune-jpeg, or
    // libjpeg-turbo (as OpenCV and PIL decode).
    let want = if submerge_describe::images::JPEG_DECODER == "libjpeg-turbo" {
        0.2668
    } else {
        0.2840
    };
    assert!((auc - want).abs() < 5e-5, "ORB-BOW AUC on Corridor: {auc}");
}
