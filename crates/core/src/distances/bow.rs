//! Distances between bag-of-words descriptors (ORB-BOW), `1 - s` with DBoW2's L1 score `s`,
//! through an inverted index as DBoW2's database does: only frames that share a word are
//! ever compared; all other pairs score 0 (distance exactly 1). This gives `S_vpr` without
//! dense vectors of the vocabulary's size, and the similarity matrix of `vpr-eval`.

use ndarray::Array2;
use rayon::prelude::*;

use super::VprDistances;
use super::vpr::{FramePair, symmetric_pairs};
use crate::descriptors::bow::{BowVector, bow_tile};
use crate::progress::Progress;
use crate::scratch::PerWorker;
use crate::submaps::Submaps;

/// For every word, the `(item, weight)` pairs that contain it, items ascending, in one flat
/// list: word `w`'s at `entries[start[w]..start[w + 1]]` (exactly their number, where a
/// vector per word grown by doubling can take twice the room).
struct InvertedIndex {
    start: Vec<usize>,
    entries: Vec<(usize, f64)>,
}

impl InvertedIndex {
    fn new(vectors: &[&BowVector]) -> Self {
        let words = vectors
            .iter()
            .flat_map(|v| v.iter().map(|&(w, _)| w as usize + 1))
            .max()
            .unwrap_or(0);
        let mut start = vec![0usize; words + 1];
        for &(w, _) in vectors.iter().flat_map(|v| v.iter()) {
            start[w as usize + 1] += 1;
        }
        for k in 0..words {
            start[k + 1] += start[k];
        }
        let mut next = start.clone();
        let mut entries = vec![(0, 0.0); start[words]];
        for (item, v) in vectors.iter().enumerate() {
            for &(w, x) in v.iter() {
                entries[next[w as usize]] = (item, x);
                next[w as usize] += 1;
            }
        }
        InvertedIndex { start, entries }
    }

    /// The items that contain word `w`, ascending, with their weights.
    fn list(&self, w: u32) -> &[(usize, f64)] {
        let w = w as usize;
        match (self.start.get(w), self.start.get(w + 1)) {
            (Some(&a), Some(&b)) => &self.entries[a..b],
            _ => &[],
        }
    }
}

/// The L1 scores of `query` against every indexed item sharing a word with it, by item
/// (`accumulate` gets `(item, score)` in ascending item order). The terms are added in
/// ascending word order, so the sums are deterministic; a score equals
/// [`l1_score`](crate::descriptors::bow::l1_score) of the two vectors.
fn scores_against(
    query: &BowVector,
    index: &InvertedIndex,
    sums: &mut [f64],
    touched: &mut Vec<usize>,
    mut accumulate: impl FnMut(usize, f64),
) {
    for &(w, a) in query {
        for &(item, b) in index.list(w) {
            if sums[item] == 0.0 {
                touched.push(item);
            }
            // Each shared word adds |a - b| - a - b < 0.
            sums[item] += (a - b).abs() - a - b;
        }
    }
    touched.sort_unstable();
    for &item in touched.iter() {
        accumulate(item, (0.0 - sums[item]) / 2.0);
        sums[item] = 0.0;
    }
    touched.clear();
}

/// Frames per piece of work of [`bow_distances`].
const FRAME_CHUNK: usize = 256;

/// The first smallest distance of each submap pair `{i, j}` (`i < j`) over frames in
/// order: `(d, f, g)`, `f` the earlier frame. Keeping the first strictly smaller one, pieces
/// of frames folded in order give what all frames in order give.
type Firsts = std::collections::BTreeMap<(usize, usize), (f64, usize, usize)>;

fn keep_first(firsts: &mut Firsts, key: (usize, usize), value: (f64, usize, usize)) {
    let e = firsts.entry(key).or_insert(value);
    if value.0 < e.0 {
        *e = value;
    }
}

/// `S_vpr` of bag-of-words descriptors (frame `f` has row `rows[f]`): for every submap
/// pair the smallest `1 - s` over their frame pairs, and that pair (the first in frame
/// order among equals; the two first frames when no pair shares a word, at distance 1).
pub fn bow_distances(
    vectors: &[BowVector],
    rows: &[usize],
    submaps: &Submaps,
    progress: &dyn Progress,
) -> VprDistances {
    let n = rows.len();
    let frames: Vec<&BowVector> = rows.iter().map(|&r| &vectors[r]).collect();
    let index = InvertedIndex::new(&frames);
    progress.start("S_vpr (inverted index)", n as u64);
    // Pieces of frames in parallel, each folded to the first minimum of every submap pair
    // it touches; each worker's sums over all frames made once per call (`crate::scratch`).
    let workers = PerWorker::new();
    let pieces: Vec<Firsts> = frames
        .par_chunks(FRAME_CHUNK)
        .enumerate()
        .map(|(c, piece)| {
            let mut firsts = Firsts::new();
            for (k, &query) in piece.iter().enumerate() {
                if progress.cancelled() {
                    break;
                }
                let f = c * FRAME_CHUNK + k;
                workers.with(
                    || (vec![0.0; n], Vec::new()),
                    |(sums, touched)| {
                        let sf = submaps.of_frame[f];
                        // The best later frame g of each other submap.
                        let mut per: std::collections::BTreeMap<usize, (f64, usize)> =
                            Default::default();
                        scores_against(query, &index, sums, touched, |g, s| {
                            let sg = submaps.of_frame[g];
                            if g <= f || sg == sf {
                                return;
                            }
                            let d = 1.0 - s;
                            let e = per.entry(sg).or_insert((d, g));
                            if d < e.0 {
                                *e = (d, g);
                            }
                        });
                        for (sg, (d, g)) in per {
                            keep_first(&mut firsts, (sf.min(sg), sf.max(sg)), (d, f, g));
                        }
                    },
                );
                progress.advance(1);
            }
            firsts
        })
        .collect();
    progress.finish();
    let mut all = Firsts::new();
    for (key, value) in pieces.into_iter().flatten() {
        keep_first(&mut all, key, value);
    }
    from_firsts(all, submaps)
}

/// `S_vpr` and its pairs from the first minimum of every submap pair that shares a word;
/// the others are at distance 1, through their first frames.
fn from_firsts(all: Firsts, submaps: &Submaps) -> VprDistances {
    let m = submaps.len();
    let mut distances = Array2::from_elem((m, m), 1.0);
    // Submap pairs without a common word: their first frames, at distance 1.
    let mut best: Vec<((usize, usize), FramePair)> = (0..m)
        .flat_map(|i| (i + 1..m).map(move |j| (i, j)))
        .map(|(i, j)| {
            (
                (i, j),
                (submaps.frames_of(i)[0], submaps.frames_of(j)[0]).into(),
            )
        })
        .collect();
    for i in 0..m {
        distances[[i, i]] = 0.0;
    }
    for ((a, b), (d, f, g)) in all {
        let (i, j) = (submaps.of_frame[f], submaps.of_frame[g]);
        debug_assert_eq!((a, b), (i.min(j), i.max(j)));
        distances[[i, j]] = d;
        distances[[j, i]] = d;
        best.push(((i, j), (f, g).into()));
    }
    VprDistances {
        distances,
        pairs: symmetric_pairs(m, best),
    }
}

/// The similarity `s[db, query]` (DBoW2's L1 score of the query against the database
/// image, `l1_score(query, db)` to the bit) of every database and query vector.
pub fn bow_similarity(database: &[BowVector], queries: &[BowVector]) -> Array2<f64> {
    let db: Vec<&BowVector> = database.iter().collect();
    let q: Vec<&BowVector> = queries.iter().collect();
    let by_query =
        Array2::from_shape_vec((q.len(), db.len()), bow_tile(&q, &db)).expect("rows x cols scores");
    by_query.reversed_axes().as_standard_layout().into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::descriptors::bow::l1_score;
    use crate::progress::NoProgress;
    use rand::{Rng, SeedableRng};

    fn random_vectors(n: usize, words: u32, seed: u64) -> Vec<BowVector> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                let mut v: Vec<(u32, f64)> = Vec::new();
                for w in 0..words {
                    if rng.gen_bool(0.15) {
                        v.push((w, rng.gen_range(0.1..2.0)));
                    }
                }
                let total: f64 = v.iter().map(|x| x.1).sum();
                for x in &mut v {
                    x.1 /= total;
                }
                v
            })
            .collect()
    }

    #[test]
    fn s_vpr_equals_the_minimum_over_all_pairs() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for case in 0..20 {
            let n = rng.gen_range(2..80);
            let vectors = random_vectors(n, 40, case);
            let times: Vec<crate::timestamp::Nanos> = (0..n)
                .map(|k| crate::timestamp::Nanos::from_seconds(k as i64))
                .collect();
            let labels: Vec<i64> = (0..n).map(|_| rng.gen_range(0..6)).collect();
            let submaps = Submaps::new(&times, &labels);
            let rows: Vec<usize> = (0..n).rev().collect();
            let fast = bow_distances(&vectors, &rows, &submaps, &NoProgress);
            for i in 0..submaps.len() {
                for j in 0..submaps.len() {
                    if i == j {
                        continue;
                    }
                    let mut slow = f64::INFINITY;
                    for &a in submaps.frames_of(i) {
                        for &b in submaps.frames_of(j) {
                            slow = slow.min(1.0 - l1_score(&vectors[rows[a]], &vectors[rows[b]]));
                        }
                    }
                    let d = fast.distances[[i, j]];
                    assert!(
                        (d - slow).abs() < 1e-12,
                        "case {case} {i} {j}: {d} vs {slow}"
                    );
                    let (a, b) = fast.pairs[[i, j]].expect("a pair off the diagonal").into();
                    assert_eq!((submaps.of_frame[a], submaps.of_frame[b]), (i, j));
                    let at = 1.0 - l1_score(&vectors[rows[a]], &vectors[rows[b]]);
                    assert!((at - d).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn the_similarity_matrix_and_tiles_equal_the_pairwise_score() {
        let (db, q) = (random_vectors(30, 25, 5), random_vectors(17, 25, 6));
        let s = bow_similarity(&db, &q);
        let rows: Vec<&BowVector> = db.iter().collect();
        let cols: Vec<&BowVector> = q.iter().collect();
        let tile = bow_tile(&rows, &cols);
        for (i, a) in db.iter().enumerate() {
            for (j, b) in q.iter().enumerate() {
                assert_eq!(s[[i, j]].to_bits(), l1_score(b, a).to_bits());
                // The same sums in the same order: equal to the bit (0 for no common word).
                let t = tile[i * q.len() + j];
                assert_eq!(t.to_bits(), l1_score(a, b).to_bits(), "{t}");
            }
        }
    }
}
