//! The fast pipeline against the literal implementation on many random small runs, with
//! exact ties between distances, overlapping submaps, time gaps exactly on the rules'
//! boundaries (in integer nanoseconds, on clocks of any offset) and always-on edges of the
//! combined rules.

use nalgebra::{UnitQuaternion, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use submerge_core::descriptors::Metric;
use submerge_core::distances::vpr_distances;
use submerge_core::evaluate::{EvaluateOptions, evaluate_run};
use submerge_core::geometry::Pose;
use submerge_core::ground_truth::{AdjacencyParams, gt_adjacency};
use submerge_core::progress::NoProgress;
use submerge_core::rules::Rule;
use submerge_core::submaps::Submaps;
use submerge_core::timestamp::Nanos;

use crate::literal::{
    Case, assert_equals_literal, literal_curve, literal_matrices, literal_slam_merging,
};
use crate::util::TestDir;

/// A random run of `m` submaps with up to `max_frames` frames each.
pub fn random_case(seed: u64, max_submaps: usize, max_frames: usize, dim: usize) -> Case {
    let mut rng = StdRng::seed_from_u64(seed);
    let m = rng.gen_range(2..=max_submaps);
    // Gaps in ms between one submap's last frame and the next one's first; 2 s, 5 s and
    // 20 s are the boundaries of comb1 and comb2 (0 is 1 ns: distinct timestamps).
    let gaps = [
        0, 300, 500, 1000, 1500, 2000, 3000, 5000, 19_500, 20_000, 30_000,
    ];
    let pool: Vec<Vec<f64>> = (0..5)
        .map(|_| (0..dim).map(|_| rng.gen_range(1..4) as f64).collect())
        .collect();
    let tied = rng.gen_bool(0.5);
    let mut labels_pool: Vec<i64> = Vec::new();
    while labels_pool.len() < m {
        let l = rng.gen_range(-1000..1000);
        if !labels_pool.contains(&l) {
            labels_pool.push(l);
        }
    }
    let mut times = Vec::new();
    let mut labels = Vec::new();
    let offsets = [0, 1000, 1_000_000, 1_300_000_000];
    let mut t = Nanos::from_seconds(offsets[rng.gen_range(0..4)])
        + Nanos::from_millis(rng.gen_range(0..100_000));
    let step = Nanos::from_millis(500);
    for &label in &labels_pool {
        let k = rng.gen_range(1..=max_frames);
        for _ in 0..k {
            times.push(t);
            labels.push(label);
            t = t + step;
        }
        let gap = Nanos::from_millis(gaps[rng.gen_range(0..gaps.len())]);
        t = t - step + gap.max(Nanos(1));
    }
    let n = times.len();
    // Sometimes interleave: swap the labels of a few frames (overlapping intervals).
    if rng.gen_bool(0.3) {
        for _ in 0..rng.gen_range(1..4) {
            let (a, b) = (rng.gen_range(0..n), rng.gen_range(0..n));
            labels.swap(a, b);
        }
    }
    let descriptors: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            if tied {
                pool[rng.gen_range(0..pool.len())].clone()
            } else {
                (0..dim).map(|_| rng.gen_range(-1.0..1.0)).collect()
            }
        })
        .collect();
    let yaws = [0.0f64, 10.0, 15.0, 25.0, 90.0, 180.0];
    let mut poses = Vec::new();
    let mut pos = Vector3::new(0.0, 0.0, 0.0);
    for _ in 0..n {
        if rng.gen_bool(0.2) {
            pos = Vector3::new(rng.gen_range(0.0..40.0), rng.gen_range(0.0..40.0), 0.0);
        } else {
            pos += Vector3::new(rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0), 0.0);
        }
        let yaw = yaws[rng.gen_range(0..yaws.len())] + rng.gen_range(-2.0..2.0);
        poses.push(Pose {
            translation: pos,
            rotation: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw.to_radians()),
        });
    }
    Case {
        times,
        labels,
        poses,
        descriptors,
    }
}

fn rules() -> Vec<Rule> {
    Rule::parse_list("time,vpr,comb1,comb2,comb:1,3,1.5,comb:0.3,5,3").unwrap()
}

#[test]
fn fast_pipeline_equals_literal_on_random_runs() {
    let mut compared = 0;
    for seed in 0..120u64 {
        let case = random_case(seed, 7, 6, 3);
        let metric = if seed % 2 == 0 {
            Metric::Cosine
        } else {
            Metric::Euclidean
        };
        let matrix = case.matrix();
        let rows: Vec<usize> = (0..case.times.len()).collect();
        let run = case
            .run()
            .with_descriptors("d", std::sync::Arc::new(matrix.clone()), rows);
        let options = {
            let mut o = EvaluateOptions::default();
            o.rules = rules();
            o.metric = metric;
            o
        };
        let eval = evaluate_run(&run, &options, &NoProgress).unwrap();
        for (rule, result) in options.rules.iter().zip(&eval.results) {
            let literal = literal_curve(&case, rule, metric, 10.0, 20.0);
            let label = format!("seed {seed} rule {rule}");
            assert_equals_literal(&result.curve.points, result.auc, &literal, &label);
            compared += 1;
        }
    }
    assert_eq!(compared, 120 * 6);
}

#[test]
fn slam_merging_equals_literal_on_random_partitions() {
    use submerge_core::input::slam_merges::SlamMerges;
    for seed in 0..60u64 {
        let case = random_case(seed, 7, 6, 3);
        let mut rng = StdRng::seed_from_u64(seed ^ 0x5eed);
        let mut ids = case.labels.clone();
        ids.sort_unstable();
        ids.dedup();
        // each submap listed (or not) with a map among a few ids, some of them submaps'
        let mut pairs: Vec<(i64, i64)> = Vec::new();
        for &id in &ids {
            if rng.gen_bool(0.7) {
                let map = ids[rng.gen_range(0..ids.len())] + rng.gen_range(0..2) * 1000;
                pairs.push((id, map));
            }
        }
        let merges = SlamMerges::from_pairs("m", &pairs).unwrap();
        let mut run = case.run();
        run.slam_merges = Some(merges.clone());
        let mut options = EvaluateOptions::default();
        options.rules = vec![Rule::Time];
        let got = evaluate_run(&run, &options, &NoProgress)
            .unwrap()
            .slam_merging
            .unwrap();
        let matrices = literal_matrices(&case, Metric::Cosine, 10.0, 20.0);
        let (c, p) = literal_slam_merging(&matrices, |id| merges.map(id));
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12;
        assert!(
            close(got.coverage, c) && close(got.precision, p),
            "seed {seed}: {got:?} vs {c} {p}"
        );
        let mut maps: Vec<i64> = ids.iter().map(|&id| merges.map(id)).collect();
        maps.sort_unstable();
        maps.dedup();
        assert_eq!(got.maps, maps.len(), "seed {seed}");
    }
}

#[test]
fn blocked_distances_and_kd_tree_equal_dense_across_tiles() {
    // More frames than one tile, so submaps straddle tile boundaries.
    for seed in [1u64, 2] {
        let case = random_case(seed + 1000, 12, 90, 8);
        assert!(case.times.len() > 300, "{} frames", case.times.len());
        let submaps = Submaps::new(&case.times, &case.labels);
        let matrix = case.matrix();
        let rows: Vec<usize> = (0..case.times.len()).collect();
        for metric in [Metric::Cosine, Metric::Euclidean] {
            let fast = vpr_distances(&matrix, &rows, &submaps, metric, &NoProgress).unwrap();
            let lit = literal_matrices(&case, metric, 10.0, 20.0);
            let (labels, s_vpr, a_gt) = (lit.labels, lit.s_vpr, lit.a_gt);
            let lit_index = |id: i64| labels.iter().position(|&l| l == id).unwrap();
            let gt = gt_adjacency(&case.poses, &submaps, &AdjacencyParams::default());
            for i in 0..submaps.len() {
                for j in 0..submaps.len() {
                    let (li, lj) = (lit_index(submaps.ids[i]), lit_index(submaps.ids[j]));
                    if i != j {
                        let d = fast.distances[[i, j]];
                        assert!((d - s_vpr[li][lj]).abs() < 1e-12, "{metric} {i} {j}");
                        let (a, b): (usize, usize) = fast.pairs[[i, j]].expect("a pair").into();
                        assert_eq!(submaps.of_frame[a], i);
                        assert_eq!(submaps.of_frame[b], j);
                        let direct = metric.distance(&case.descriptors[a], &case.descriptors[b]);
                        assert_eq!(direct, d);
                    }
                    assert_eq!(gt[[i, j]], a_gt[li][lj], "A_gt {i} {j}");
                }
            }
        }
    }
}

/// The screenings a run reported.
#[derive(Default)]
struct Screenings(std::sync::Mutex<Vec<submerge_core::distances::ScreeningStats>>);

impl submerge_core::progress::Progress for Screenings {
    fn screened(&self, stats: &submerge_core::distances::ScreeningStats) {
        self.0.lock().unwrap().push(stats.clone());
    }
}

/// Frames in clusters of near-duplicates: 512-D centres, each frame one of them plus
/// uniform noise of `noise`, and every 9th frame an exact copy of the one before (ties).
fn near_duplicates(seed: u64, n: usize, noise: f64) -> Vec<Vec<f64>> {
    let mut rng = StdRng::seed_from_u64(seed);
    let centres: Vec<Vec<f64>> = (0..6)
        .map(|_| (0..512).map(|_| rng.gen_range(-1.0..1.0)).collect())
        .collect();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for k in 0..n {
        if k % 9 == 8 {
            rows.push(rows[k - 1].clone());
            continue;
        }
        let c = &centres[rng.gen_range(0..centres.len())];
        rows.push(c.iter().map(|x| x + rng.gen_range(-noise..noise)).collect());
    }
    rows
}

/// `S_vpr` by every screening, checked against the direct formula over all pairs (the
/// earliest pair on ties); returns what each screening reported.
fn every_screening_is_the_minimum(
    rows: &[Vec<f64>],
    submaps: &Submaps,
    metric: Metric,
) -> Vec<submerge_core::distances::ScreeningStats> {
    use submerge_core::descriptors::{DescriptorMatrix, Storage};
    use submerge_core::distances::{Screening, vpr_distances_with};
    // Stored in f32, as descriptor files are (bf16's candidates are then narrowed by f32
    // dot products of the stored rows before they are measured).
    let stored: Vec<f32> = rows.iter().flatten().map(|&x| x as f32).collect();
    let rows: Vec<Vec<f64>> = rows
        .iter()
        .map(|r| r.iter().map(|&x| f64::from(x as f32)).collect())
        .collect();
    let rows = &rows[..];
    let dim = rows[0].len();
    let matrix = DescriptorMatrix::new(rows.len(), dim, Storage::F32(stored.into())).unwrap();
    let order: Vec<usize> = (0..rows.len()).collect();
    let screenings = [
        Screening::Auto,
        Screening::Bf16,
        Screening::F32,
        Screening::F64,
        Screening::Int8,
        Screening::Int16,
    ];
    let seen = Screenings::default();
    let runs: Vec<_> = screenings
        .iter()
        .map(|&s| vpr_distances_with(&matrix, &order, submaps, metric, s, &seen).unwrap())
        .collect();
    for (s, run) in screenings.iter().zip(&runs) {
        assert_eq!(run.distances, runs[3].distances, "{metric} {s}");
        assert_eq!(run.pairs, runs[3].pairs, "{metric} {s}");
    }
    for (i, j, d, fa, fb) in brute_force_minima(rows, &order, submaps, metric) {
        assert_eq!(runs[3].distances[[i, j]], d, "{metric} {i} {j}");
        assert_eq!(
            runs[3].pairs[[i, j]],
            Some((fa, fb).into()),
            "{metric} {i} {j}"
        );
    }
    seen.0.into_inner().unwrap()
}

#[test]
fn every_screening_gives_the_same_bits_on_near_duplicates() {
    // Differences of 1e-5, far inside the windows of bf16 and f32: many candidates, and
    // crowded pairs screened again down to f64.
    let n = 700;
    let rows = near_duplicates(77, n, 1e-5);
    let times: Vec<Nanos> = (0..n).map(|k| Nanos::from_seconds(k as i64)).collect();
    let labels: Vec<i64> = (0..n).map(|k| (k / 37) as i64).collect();
    let submaps = Submaps::new(&times, &labels);
    for metric in [Metric::Cosine, Metric::Euclidean] {
        let stats = every_screening_is_the_minimum(&rows, &submaps, metric);
        let bf16 = &stats[1];
        assert!(bf16.kernel.starts_with("bf16"), "{bf16:?}");
        assert!(
            bf16.rescreened > 0 && bf16.rescreened_f64 > 0,
            "{metric} {bf16:?}"
        );
        assert_eq!(stats[3].rescreened, 0, "f64 windows never overflow");
    }
}

#[test]
fn extreme_magnitudes_give_the_minimum_under_every_screening() {
    // Values near the bottom of f32's normal range (bf16 and AMX flush what falls below
    // it), and Euclidean values whose f32 products would overflow (screened in f64).
    let n = 300;
    let times: Vec<Nanos> = (0..n).map(|k| Nanos::from_seconds(k as i64)).collect();
    let labels: Vec<i64> = (0..n).map(|k| (k / 40) as i64).collect();
    let submaps = Submaps::new(&times, &labels);
    for magnitude in [1e-37, 1e-20, 1e18, 1e20] {
        let rows: Vec<Vec<f64>> = near_duplicates(3, n, 0.05)
            .into_iter()
            .map(|r| r.into_iter().map(|x| x * magnitude).collect())
            .collect();
        for metric in [Metric::Cosine, Metric::Euclidean] {
            let stats = every_screening_is_the_minimum(&rows, &submaps, metric);
            let f64_fallback = metric == Metric::Euclidean && magnitude > 1.0;
            let bf16 = &stats[1];
            if magnitude == 1e18 && metric == Metric::Cosine {
                // bf16's candidates narrowed by f32 dot products of the stored rows, or,
                // where most of its pairs crowd, all screened again in f32 at once
                let again = 2 * bf16.rescreened > bf16.submap_pairs;
                assert!(again || bf16.candidates < bf16.screened, "{stats:?}");
            }
            assert_eq!(
                stats[1].kernel == "f64",
                f64_fallback,
                "{magnitude} {metric} {stats:?}"
            );
        }
    }
    // All-zero rows (cosine distance 1 to every frame) among f32-stored rows.
    let mut rows = near_duplicates(4, n, 0.05);
    for r in rows.iter_mut().step_by(7) {
        r.iter_mut().for_each(|x| *x = 0.0);
    }
    every_screening_is_the_minimum(&rows, &submaps, Metric::Cosine);
    // Squared norms below a double's normal range have lost their precision: refused.
    let tiny: Vec<Vec<f64>> = (0..n).map(|k| vec![1e-160 * (k + 1) as f64; 8]).collect();
    let matrix = submerge_core::descriptors::DescriptorMatrix::from_rows_f64(&tiny).unwrap();
    let order: Vec<usize> = (0..n).collect();
    let e = submerge_core::distances::vpr_distances(
        &matrix,
        &order,
        &submaps,
        Metric::Cosine,
        &NoProgress,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("descriptor row 0: its squared norm underflows"),
        "{e}"
    );
}

#[test]
fn f32_dot_products_that_overflow_do_not_narrow() {
    // Cosine rows of norm ~1e21 whose first value has opposite signs in the two submaps:
    // every cross pair's f32 dot product of the stored rows is inf - inf = NaN, so bf16's
    // candidates cannot be narrowed by them (the exact minimum must still be found).
    let mut rng = StdRng::seed_from_u64(8);
    let base: Vec<f64> = (0..32).map(|_| rng.gen_range(0.5..1.0) * 1e20).collect();
    let rows: Vec<Vec<f64>> = (0..16)
        .map(|k| {
            let mut r: Vec<f64> = base
                .iter()
                .map(|x| x * rng.gen_range(0.999..1.001))
                .collect();
            r[0] = if k < 8 { 3e19 } else { -3e19 };
            r
        })
        .collect();
    let times: Vec<Nanos> = (0..16).map(|k| Nanos::from_seconds(k as i64)).collect();
    let labels: Vec<i64> = (0..16).map(|k| i64::from(k >= 8)).collect();
    let submaps = Submaps::new(&times, &labels);
    let stats = every_screening_is_the_minimum(&rows, &submaps, Metric::Cosine);
    assert!(stats[1].screened > 1, "{stats:?}");
}

#[test]
fn integer_screenings_are_exact_for_any_dimension() {
    // Dimensions that are no multiple of an integer step (4 values of 8 bits, 2 of 16) nor
    // of a block of steps (256), near-duplicates and a value far above the others in
    // each row (which sets an 8-bit row's scale): every screening gives the minimum.
    let mut narrowed = false;
    for (seed, dim) in [
        (1u64, 1usize),
        (2, 3),
        (3, 5),
        (4, 257),
        (5, 1027),
        (6, 2051),
    ] {
        let n = 120;
        let mut rows = near_duplicates(seed, n, 1e-3);
        for row in &mut rows {
            row.resize(dim, 0.25);
            row[seed as usize % dim] = 40.0;
        }
        let times: Vec<Nanos> = (0..n).map(|k| Nanos::from_seconds(k as i64)).collect();
        let labels: Vec<i64> = (0..n).map(|k| (k / 17) as i64).collect();
        let submaps = Submaps::new(&times, &labels);
        for metric in [Metric::Cosine, Metric::Euclidean] {
            let stats = every_screening_is_the_minimum(&rows, &submaps, metric);
            assert!(stats[4].kernel.starts_with("int8"), "{:?}", stats[4]);
            assert!(stats[5].kernel.starts_with("int16"), "{:?}", stats[5]);
            // Candidates of coarse screenings narrowed by f32 dot products somewhere.
            narrowed |= [1, 4, 5]
                .iter()
                .any(|&k| stats[k].candidates < stats[k].screened);
        }
    }
    assert!(narrowed, "no coarse screening had its candidates narrowed");
}

#[test]
fn crowded_bf16_pairs_are_settled_in_single_precision() {
    // Noise of 3e-2 (distances of about 1e-3): within bf16's window (many candidates) but
    // mostly outside f32's, so the crowded pairs are settled by their f32 screening.
    let n = 600;
    let rows = near_duplicates(5, n, 0.03);
    let times: Vec<Nanos> = (0..n).map(|k| Nanos::from_seconds(k as i64)).collect();
    let labels: Vec<i64> = (0..n).map(|k| (k / 50) as i64).collect();
    let submaps = Submaps::new(&times, &labels);
    let stats = every_screening_is_the_minimum(&rows, &submaps, Metric::Cosine);
    let (bf16, f32) = (&stats[1], &stats[2]);
    assert!(bf16.rescreened > 0, "{bf16:?}");
    assert!(bf16.rescreened_f64 < bf16.rescreened, "{bf16:?}");
    assert!(bf16.screened >= f32.screened, "{bf16:?} {f32:?}");
}

/// The smallest direct distance between the frames of every submap pair, all pairs tried.
fn brute_force_minima(
    rows: &[Vec<f64>],
    row_of: &[usize],
    submaps: &Submaps,
    metric: Metric,
) -> Vec<(usize, usize, f64, usize, usize)> {
    let mut out = Vec::new();
    for i in 0..submaps.len() {
        for j in i + 1..submaps.len() {
            let mut best = (f64::INFINITY, 0, 0);
            for &fa in submaps.frames_of(i) {
                for &fb in submaps.frames_of(j) {
                    let d = metric.distance(&rows[row_of[fa]], &rows[row_of[fb]]);
                    if d < best.0 || (d == best.0 && (fa, fb) < (best.1, best.2)) {
                        best = (d, fa, fb);
                    }
                }
            }
            out.push((i, j, best.0, best.1, best.2));
        }
    }
    out
}

#[test]
fn many_bands_of_tiles_and_mapped_files_equal_brute_force() {
    use submerge_core::input::descriptors::{read_descriptor_file, rows_for_frames};
    use submerge_core::input::npy::npy_bytes;
    // 2600 frames of 5-D descriptors: eleven tiles, so the row tiles form two bands; the
    // submaps interleave in time, so the grouped order is a permutation of the frames.
    let mut rng = StdRng::seed_from_u64(2600);
    let n = 2600;
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            (0..5)
                .map(|_| rng.gen_range(-2i32..=2) as f64 * 0.5 + 0.125)
                .collect()
        })
        .collect();
    let times: Vec<Nanos> = (0..n).map(|k| Nanos::from_millis(k as i64 * 500)).collect();
    let labels: Vec<i64> = (0..n).map(|k| ((k / 50) % 37) as i64).collect();
    let submaps = Submaps::new(&times, &labels);
    let dir = TestDir::new();
    let path = dir.path().join("d.npy");
    let data: Vec<u8> = rows
        .iter()
        .flatten()
        .flat_map(|&x| (x as f32).to_le_bytes())
        .collect();
    std::fs::write(&path, npy_bytes("<f4", false, &format!("({n}, 5)"), &data)).unwrap();
    let file = read_descriptor_file(&path).unwrap();
    assert!(
        file.matrix.is_mapped(),
        "a little-endian C-order .npy is memory-mapped"
    );
    let row_of = rows_for_frames(&file, &times).unwrap();
    for metric in [Metric::Cosine, Metric::Euclidean] {
        let fast = vpr_distances(&file.matrix, &row_of, &submaps, metric, &NoProgress).unwrap();
        let slow = brute_force_minima(&rows, &row_of, &submaps, metric);
        for (i, j, d, fa, fb) in slow {
            assert_eq!(fast.distances[[i, j]], d, "{metric} {i} {j}");
            assert_eq!(
                fast.pairs[[i, j]],
                Some((fa, fb).into()),
                "{metric} {i} {j}"
            );
        }
    }
}

#[test]
fn all_zero_rows_equal_literal_under_every_screening() {
    use submerge_core::distances::{Screening, vpr_distances_with};
    // Runs across tiles with a blank submap and scattered blank frames: a blank frame is at
    // cosine distance 1 from every frame (the literal rule), the same bits either way.
    let large = (2000u64..).filter(|&seed| random_case(seed, 12, 60, 6).times.len() > 256);
    for seed in large.take(4) {
        let mut case = random_case(seed, 12, 60, 6);
        let mut rng = StdRng::seed_from_u64(seed);
        let blank = case.labels[case.labels.len() / 2];
        for (k, d) in case.descriptors.iter_mut().enumerate() {
            if case.labels[k] == blank || rng.gen_bool(0.1) {
                d.iter_mut().for_each(|x| *x = 0.0);
            }
        }
        let n = case.times.len();
        let submaps = Submaps::new(&case.times, &case.labels);
        let matrix = case.matrix();
        let rows: Vec<usize> = (0..n).collect();
        let lit = literal_matrices(&case, Metric::Cosine, 10.0, 20.0);
        let (labels, s_vpr) = (lit.labels, lit.s_vpr);
        let lit_index = |id: i64| labels.iter().position(|&l| l == id).unwrap();
        let run = |screening| {
            vpr_distances_with(
                &matrix,
                &rows,
                &submaps,
                Metric::Cosine,
                screening,
                &NoProgress,
            )
            .unwrap()
        };
        let (single, double) = (run(Screening::F32), run(Screening::F64));
        assert_eq!(single.distances, double.distances, "seed {seed}");
        assert_eq!(single.pairs, double.pairs, "seed {seed}");
        for screening in [Screening::Bf16, Screening::Int8, Screening::Int16] {
            let coarse = run(screening);
            assert_eq!(
                coarse.distances, double.distances,
                "{screening} seed {seed}"
            );
            assert_eq!(coarse.pairs, double.pairs, "{screening} seed {seed}");
        }
        let slow = brute_force_minima(&case.descriptors, &rows, &submaps, Metric::Cosine);
        for (i, j, d, fa, fb) in slow {
            let (li, lj) = (lit_index(submaps.ids[i]), lit_index(submaps.ids[j]));
            let fast = single.distances[[i, j]];
            assert!((fast - s_vpr[li][lj]).abs() < 1e-12, "seed {seed} {i} {j}");
            assert_eq!(fast, d, "seed {seed} {i} {j}");
            assert_eq!(
                single.pairs[[i, j]],
                Some((fa, fb).into()),
                "seed {seed} {i} {j}"
            );
            if submaps.ids[i] == blank || submaps.ids[j] == blank {
                assert_eq!(fast, 1.0, "seed {seed} {i} {j}");
            }
        }
    }
}
