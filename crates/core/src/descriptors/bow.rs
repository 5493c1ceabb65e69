//! Bag-of-words vectors (DBoW2, as ORB-SLAM uses them) and DBoW2's L1 score: every
//! descriptor adds its word's IDF weight (TF-IDF: a word seen `n` times weighs `n` idf), the
//! vector is normalised to unit L1 norm, and two vectors score
//! `s(v, w) = -1/2 sum over common words (|v_i - w_i| - |v_i| - |w_i|)`, which is
//! `1 - |v - w|_1 / 2` in [0, 1]; the distance is `1 - s`.

use rayon::prelude::*;

/// A sparse bag-of-words vector: `(word, weight)`, ascending words, unit L1 norm (or empty).
pub type BowVector = Vec<(u32, f64)>;

/// DBoW2's L1 score of two bag-of-words vectors.
pub fn l1_score(v: &[(u32, f64)], w: &[(u32, f64)]) -> f64 {
    let (mut i, mut j, mut s) = (0, 0, 0.0);
    while i < v.len() && j < w.len() {
        match v[i].0.cmp(&w[j].0) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                let (a, b) = (v[i].1, w[j].1);
                s += (a - b).abs() - a.abs() - b.abs();
                i += 1;
                j += 1;
            }
        }
    }
    // (+0 for no common word, never -0.)
    (0.0 - s) / 2.0
}

/// The L1 scores of every row vector against every column vector, row-major
/// (`rows.len() x cols.len()`): the tile of a similarity matrix, through an inverted index
/// of the columns (a map, so that its size follows the tile, not the vocabulary).
pub fn bow_tile(rows: &[&BowVector], cols: &[&BowVector]) -> Vec<f64> {
    let mut index: std::collections::HashMap<u32, Vec<(usize, f64)>> = Default::default();
    for (c, v) in cols.iter().enumerate() {
        for &(w, x) in v.iter() {
            index.entry(w).or_default().push((c, x));
        }
    }
    let m = cols.len();
    let mut out = vec![0.0; rows.len() * m];
    if m == 0 {
        return out;
    }
    out.par_chunks_mut(m).zip(rows).for_each(|(sums, v)| {
        // Terms in ascending word order, as `l1_score` adds them.
        for &(w, a) in v.iter() {
            if let Some(list) = index.get(&w) {
                for &(c, b) in list {
                    sums[c] += (a - b).abs() - a - b;
                }
            }
        }
        for x in sums.iter_mut() {
            // (+0 where no word is shared, never -0.)
            *x = (0.0 - *x) / 2.0;
        }
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_score_is_one_minus_half_the_l1_distance() {
        // Hand-made unit vectors: v = (0.5, 0.5, 0, 0), w = (0, 0.25, 0.25, 0.5) over words
        // 1, 2, 3, 4: |v - w|_1 = 0.5 + 0.25 + 0.25 + 0.5 = 1.5, score 0.25.
        let v = vec![(1, 0.5), (2, 0.5)];
        let w = vec![(2, 0.25), (3, 0.25), (4, 0.5)];
        assert!((l1_score(&v, &w) - 0.25).abs() < 1e-15);
        assert!((l1_score(&v, &v) - 1.0).abs() < 1e-15);
        assert_eq!(l1_score(&v, &[(7, 1.0)]).to_bits(), 0.0f64.to_bits());
        assert_eq!(l1_score(&v, &[]), 0.0);
        // Symmetric.
        assert_eq!(l1_score(&v, &w), l1_score(&w, &v));
    }

    #[test]
    fn random_vectors_agree_with_the_dense_formula() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for _ in 0..500 {
            let dense = |rng: &mut rand_chacha::ChaCha8Rng| -> Vec<f64> {
                let v: Vec<f64> = (0..12)
                    .map(|_| {
                        if rng.gen_bool(0.4) {
                            rng.gen_range(0.0..1.0)
                        } else {
                            0.0
                        }
                    })
                    .collect();
                let n: f64 = v.iter().sum();
                if n > 0.0 {
                    v.iter().map(|x| x / n).collect()
                } else {
                    v
                }
            };
            let (a, b) = (dense(&mut rng), dense(&mut rng));
            let sparse = |v: &[f64]| -> BowVector {
                v.iter()
                    .enumerate()
                    .filter(|(_, x)| **x > 0.0)
                    .map(|(k, x)| (k as u32, *x))
                    .collect()
            };
            let l1: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).sum();
            let expected = if a.iter().sum::<f64>() > 0.0 && b.iter().sum::<f64>() > 0.0 {
                1.0 - l1 / 2.0
            } else {
                0.0
            };
            assert!((l1_score(&sparse(&a), &sparse(&b)) - expected).abs() < 1e-12);
        }
    }
}
