//! Properties the pipeline must have on any input: relabelling submaps changes nothing,
//! curves rise in coverage and end at 1, the thread count changes no bit, descriptor row
//! order is followed, and a ground truth that joins everything gives precision 1.

use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use submerge_core::descriptors::{DescriptorMatrix, Metric};
use submerge_core::evaluate::{EvaluateOptions, Evaluation, evaluate_run};
use submerge_core::progress::NoProgress;
use submerge_core::rules::Rule;

use crate::literal::Case;
use crate::random_cases::random_case;

fn evaluate(case: &Case, matrix: &DescriptorMatrix, rows: Vec<usize>) -> Evaluation {
    let run = case
        .run()
        .with_descriptors("d", std::sync::Arc::new(matrix.clone()), rows);
    let options = {
        let mut o = EvaluateOptions::default();
        o.rules = Rule::parse_list("time,vpr,comb1,comb2,comb:1,3,1.5").unwrap();
        o.metric = Metric::Cosine;
        o
    };
    evaluate_run(&run, &options, &NoProgress).unwrap()
}

/// Rule name, points (threshold, coverage, precision) and AUC of every result.
type Curves = Vec<(String, Vec<(f64, f64, f64)>, f64)>;

fn curves(e: &Evaluation) -> Curves {
    e.results
        .iter()
        .map(|r| {
            (
                r.rule.to_string(),
                r.curve
                    .points
                    .iter()
                    .map(|p| (p.threshold, p.coverage, p.precision))
                    .collect(),
                r.auc,
            )
        })
        .collect()
}

#[test]
fn relabelling_submaps_changes_nothing() {
    for seed in 0..40u64 {
        let case = random_case(seed, 8, 5, 4);
        let base = curves(&evaluate(
            &case,
            &case.matrix(),
            (0..case.times.len()).collect(),
        ));
        let mut rng = StdRng::seed_from_u64(seed + 99);
        let mut ids: Vec<i64> = case.labels.clone();
        ids.sort();
        ids.dedup();
        let mut new_ids: Vec<i64> = (0..ids.len() as i64).map(|k| k * 37 - 500).collect();
        new_ids.shuffle(&mut rng);
        let mut relabelled = case.clone();
        for l in relabelled.labels.iter_mut() {
            *l = new_ids[ids.iter().position(|x| x == l).unwrap()];
        }
        let other = curves(&evaluate(
            &relabelled,
            &relabelled.matrix(),
            (0..case.times.len()).collect(),
        ));
        assert_eq!(base, other, "seed {seed}");
    }
}

#[test]
fn descriptor_rows_are_followed() {
    // Store the descriptors in a shuffled order and point every frame at its row.
    for seed in 0..10u64 {
        let case = random_case(seed, 6, 6, 3);
        let n = case.times.len();
        let base = curves(&evaluate(&case, &case.matrix(), (0..n).collect()));
        let mut perm: Vec<usize> = (0..n).collect();
        perm.shuffle(&mut StdRng::seed_from_u64(seed));
        let mut stored = vec![Vec::new(); n];
        for (frame, &row) in perm.iter().enumerate() {
            stored[row] = case.descriptors[frame].clone();
        }
        let matrix = DescriptorMatrix::from_rows_f64(&stored).unwrap();
        assert_eq!(base, curves(&evaluate(&case, &matrix, perm)), "seed {seed}");
    }
}

#[test]
fn curves_rise_to_full_coverage() {
    for seed in 0..60u64 {
        let case = random_case(seed, 9, 5, 3);
        let e = evaluate(&case, &case.matrix(), (0..case.times.len()).collect());
        for r in &e.results {
            let pts = &r.curve.points;
            assert!(!pts.is_empty());
            for w in pts.windows(2) {
                assert!(
                    w[0].threshold < w[1].threshold,
                    "thresholds strictly ascending"
                );
                assert!(w[0].coverage <= w[1].coverage, "coverage never decreases");
            }
            assert_eq!(pts.last().unwrap().coverage, 1.0, "seed {seed} {}", r.rule);
            for p in pts {
                assert!(p.coverage > 0.0 && p.coverage <= 1.0);
                assert!((0.0..=1.0).contains(&p.precision));
            }
            assert!((0.0..=1.0).contains(&r.auc));
        }
    }
}

#[test]
fn a_ground_truth_joining_everything_gives_precision_one() {
    let mut case = random_case(7, 6, 4, 3);
    for p in case.poses.iter_mut() {
        *p = submerge_core::geometry::Pose::identity();
    }
    let e = evaluate(&case, &case.matrix(), (0..case.times.len()).collect());
    for r in &e.results {
        assert!(r.curve.points.iter().all(|p| p.precision == 1.0));
        // the area under precision 1 from coverage 0 to 1
        assert!((r.auc - 1.0).abs() < 1e-15);
    }
}

#[test]
fn thread_count_changes_no_bit() {
    let mut rng = StdRng::seed_from_u64(5);
    let case = random_case(rng.gen_range(0..1000), 12, 80, 16);
    let run_with = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                curves(&evaluate(
                    &case,
                    &case.matrix(),
                    (0..case.times.len()).collect(),
                ))
            })
    };
    let one = run_with(1);
    let two = run_with(2);
    let three = run_with(3);
    assert_eq!(one, two);
    assert_eq!(one, three);
}
