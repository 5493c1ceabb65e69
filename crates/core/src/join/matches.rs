//! The matched frame pairs behind a VPR edge: every pair of frames of two submaps whose
//! descriptor distance is below the threshold (the pairs a Sim(3) between the submaps is
//! estimated from). Screened by single-precision tile products like `S_vpr`, then measured
//! exactly, so the set is exactly `{(a, b) : Metric::distance(a, b) < threshold}`.
//!
//! The edges of a join are scanned in parallel, one call per edge; each thread keeps its
//! tile buffers from call to call (a few megabytes, kept while the thread lives) instead
//! of allocating them per edge, so the memory does not depend on how the allocator reuses
//! freed blocks (see [`crate::scratch`]).

use std::cell::Cell;

use crate::descriptors::tiles::{TileLoader, TileScores, unit_scale};
use crate::descriptors::{BowMatrix, DenseMatrix, DescriptorMatrix, Metric};
use crate::distances::Screening;
use crate::distances::screening::KeyBound;
use crate::distances::tiles::{ScreenTiles, row_bounds};
use crate::distances::vpr::{TILE, kernel_for, screening_key};
use crate::submaps::Submaps;

/// A matched pair: frame of the first submap, frame of the second, exact distance.
pub type Match = (usize, usize, f64);

/// The frame pairs of submaps `i` and `j` (frame `f` has descriptor row `rows[f]`) whose
/// distance under `metric` is below `threshold`, sorted by distance, then frames.
pub fn matched_pairs(
    descriptors: &DescriptorMatrix,
    rows: &[usize],
    submaps: &Submaps,
    pair: (usize, usize),
    (metric, screening): (Metric, Screening),
    threshold: f64,
) -> Vec<Match> {
    let mut out = Vec::new();
    scan(
        descriptors,
        rows,
        submaps,
        pair,
        (metric, screening),
        threshold,
        |m| out.push(m),
    );
    out.sort_by(by_distance);
    out
}

/// Of the matched pairs (see [`matched_pairs`]), each frame's closest partner on the other
/// side (ties: the smaller frame), the union of both sides, sorted by distance, then
/// frames: so that one frame seen from many cannot outweigh the rest. Kept as the scan
/// goes, in memory proportional to the submaps' frames, not to their pairs.
pub fn best_partners(
    descriptors: &DescriptorMatrix,
    rows: &[usize],
    submaps: &Submaps,
    (i, j): (usize, usize),
    (metric, screening): (Metric, Screening),
    threshold: f64,
) -> Vec<Match> {
    let (fi, fj) = (submaps.frames_of(i), submaps.frames_of(j));
    let mut best_i: Vec<Option<Match>> = vec![None; fi.len()];
    let mut best_j: Vec<Option<Match>> = vec![None; fj.len()];
    let keep = |slot: &mut Option<Match>, m: Match, key: fn(&Match) -> (f64, usize)| {
        let better = slot.as_ref().is_none_or(|old| {
            let (a, b) = (key(&m), key(old));
            a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).is_lt()
        });
        if better {
            *slot = Some(m);
        }
    };
    scan(
        descriptors,
        rows,
        submaps,
        (i, j),
        (metric, screening),
        threshold,
        |m| {
            let (pi, pj) = (
                fi.binary_search(&m.0).expect("frame of i"),
                fj.binary_search(&m.1).expect("frame of j"),
            );
            keep(&mut best_i[pi], m, |m| (m.2, m.1));
            keep(&mut best_j[pj], m, |m| (m.2, m.0));
        },
    );
    let mut out: Vec<Match> = best_i.into_iter().chain(best_j).flatten().collect();
    out.sort_by(by_distance);
    out.dedup();
    out
}

fn by_distance(x: &Match, y: &Match) -> std::cmp::Ordering {
    x.2.total_cmp(&y.2).then(x.0.cmp(&y.0)).then(x.1.cmp(&y.1))
}

/// Calls `visit` with every pair of submaps `i` and `j` below the threshold, in no
/// particular order: bags of words scored tile by tile (exact), dense rows screened by
/// tile products with the rigorous window, then measured.
fn scan(
    descriptors: &DescriptorMatrix,
    rows: &[usize],
    submaps: &Submaps,
    (i, j): (usize, usize),
    (metric, screening): (Metric, Screening),
    threshold: f64,
    visit: impl FnMut(Match),
) {
    let (fi, fj) = (submaps.frames_of(i), submaps.frames_of(j));
    let (si, sj) = (Side::new(fi, rows), Side::new(fj, rows));
    match descriptors {
        DescriptorMatrix::Bow(b) => scan_bow(b, (&si, &sj), threshold, visit),
        DescriptorMatrix::Dense(d) => {
            let (si, sj) = (si.with_norms(d), sj.with_norms(d));
            scan_dense(d, (&si, &sj), (metric, screening), threshold, visit);
        }
    }
}

/// The frames of one submap in a scan, their descriptor rows and (dense rows) squared
/// norms.
struct Side<'a> {
    frames: &'a [usize],
    rows: Vec<usize>,
    squared: Vec<f64>,
}

impl<'a> Side<'a> {
    fn new(frames: &'a [usize], rows: &[usize]) -> Self {
        let rows = frames.iter().map(|&f| rows[f]).collect();
        Side {
            frames,
            rows,
            squared: Vec::new(),
        }
    }

    fn with_norms(mut self, d: &DenseMatrix) -> Self {
        self.squared = self.rows.iter().map(|&r| d.row_squared_norm(r)).collect();
        self
    }

    /// The positions of each tile of this side.
    fn tiles(&self) -> impl Iterator<Item = std::ops::Range<usize>> + use<> {
        let n = self.frames.len();
        (0..n).step_by(TILE).map(move |t| t..(t + TILE).min(n))
    }
}

/// [`scan`] of bags of words: every pair's L1 score, a tile at a time (a score equals
/// [`l1_score`](crate::descriptors::bow::l1_score) to the bit).
fn scan_bow(b: &BowMatrix, (si, sj): (&Side, &Side), threshold: f64, mut visit: impl FnMut(Match)) {
    let mut scores = Vec::new();
    for ri in si.tiles() {
        for rj in sj.tiles() {
            let tile = b.similarities(&si.rows[ri.clone()], &sj.rows[rj.clone()], &mut scores);
            for (r, row) in tile.chunks_exact(rj.len()).enumerate() {
                for (c, &s) in row.iter().enumerate() {
                    let d = 1.0 - s;
                    if d < threshold {
                        visit((si.frames[ri.start + r], sj.frames[rj.start + c], d));
                    }
                }
            }
        }
    }
}

/// [`scan`] of dense rows: tile products in the precision of `screening` screen every pair
/// against the key of the threshold (see [`screening_key`]), each pair with its own
/// rounding bound; the pairs that could lie below it are measured.
fn scan_dense(
    d: &DenseMatrix,
    (si, sj): (&Side, &Side),
    (metric, screening): (Metric, Screening),
    threshold: f64,
    mut visit: impl FnMut(Match),
) {
    let dim = d.dim();
    if dim == 0 || si.frames.is_empty() || sj.frames.is_empty() || threshold.is_nan() {
        return;
    }
    let limit = match metric {
        Metric::Cosine => threshold,
        Metric::Euclidean => threshold.max(0.0).powi(2),
    };
    let max_squared = si
        .squared
        .iter()
        .chain(&sj.squared)
        .fold(0.0f64, |a, &b| a.max(b));
    let kernel = kernel_for(screening, metric, max_squared);
    let key_bound = KeyBound::new(kernel, metric, dim, max_squared);
    let loader = TileLoader::new(d);
    let bounds = |side: &Side| {
        let rows = scaled_rows(side, 0..side.frames.len(), metric);
        let with_norms = rows
            .zip(&side.squared)
            .map(|((r, s), q)| (r, s, s * q.sqrt()));
        row_bounds(d, with_norms, kernel)
    };
    let (bi, bj) = (bounds(si), bounds(sj));
    let mut buffers = BUFFERS.take().unwrap_or_default();
    let ScanBuffers { tiles, a, b } = &mut buffers;
    let tiles = match tiles {
        Some(t) if t.kernel() == kernel => t,
        _ => tiles.insert(ScreenTiles::new(kernel)),
    };
    a.resize(dim, 0.0);
    b.resize(dim, 0.0);
    for ri in si.tiles() {
        tiles.load_left(&loader, scaled_rows(si, ri.clone(), metric), ri.len());
        for rj in sj.tiles() {
            tiles.load_right(&loader, scaled_rows(sj, rj.clone(), metric), rj.len());
            let (ma, mb) = (ri.len(), rj.len());
            let dots = tiles.products(ma, mb, dim);
            for r in 0..ma {
                for c in 0..mb {
                    let (pi, pj) = (ri.start + r, rj.start + c);
                    let (a2, b2) = (si.squared[pi], sj.squared[pj]);
                    let key = screening_key(metric, dots[r * mb + c], a2, b2);
                    let error = key_bound.error(&bi[pi], &bj[pj]);
                    if key - error > limit {
                        continue;
                    }
                    d.row_into(si.rows[pi], a);
                    d.row_into(sj.rows[pj], b);
                    let dist = metric.distance_with_norms(a, b, a2, b2);
                    if dist < threshold {
                        visit((si.frames[pi], sj.frames[pj], dist));
                    }
                }
            }
        }
    }
    BUFFERS.set(Some(buffers));
}

/// The descriptor rows of `side` at positions `r`, each with the factor it is loaded with
/// under `metric`.
fn scaled_rows<'s>(
    side: &'s Side,
    r: std::ops::Range<usize>,
    metric: Metric,
) -> impl Iterator<Item = (usize, f64)> + 's {
    r.map(move |p| (side.rows[p], unit_scale(metric, side.squared[p].sqrt())))
}

/// The tile buffers of a [`scan`]: the tiles of the last kernel used, two descriptors.
#[derive(Default)]
struct ScanBuffers {
    tiles: Option<ScreenTiles>,
    a: Vec<f64>,
    b: Vec<f64>,
}

thread_local! {
    /// Each thread's [`ScanBuffers`], taken out while a scan runs.
    static BUFFERS: Cell<Option<ScanBuffers>> = const { Cell::new(None) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn matches_are_exactly_the_pairs_below_the_threshold() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
        for case in 0..12 {
            // Two submaps crossing tile boundaries, descriptors from a few levels (ties
            // with the threshold itself), a permuted row order.
            let (wi, wj) = (rng.gen_range(1..300), rng.gen_range(1..300));
            let n = wi + wj;
            let dim = [3, 40, 300][case % 3];
            let data: Vec<Vec<f64>> = (0..n)
                .map(|_| {
                    (0..dim)
                        .map(|_| rng.gen_range(-2i32..=2) as f64 * 0.25 + 0.5)
                        .collect()
                })
                .collect();
            let times: Vec<crate::timestamp::Nanos> = (0..n)
                .map(|k| crate::timestamp::Nanos::from_seconds(k as i64))
                .collect();
            let labels: Vec<i64> = (0..n).map(|k| i64::from(k >= wi)).collect();
            let submaps = Submaps::new(&times, &labels);
            let matrix = DescriptorMatrix::from_rows_f64(&data).unwrap();
            let rows: Vec<usize> = (0..n).rev().collect();
            let screenings = [
                Screening::Auto,
                Screening::Bf16,
                Screening::F32,
                Screening::F64,
                Screening::Int8,
                Screening::Int16,
            ];
            let metrics = [Metric::Cosine, Metric::Euclidean];
            let all = metrics
                .iter()
                .flat_map(|&m| screenings.iter().map(move |&s| (m, s)));
            for (metric, screening) in all {
                // A threshold equal to an attained distance: strict < must leave it out.
                let probe = metric.distance(&data[rows[0]], &data[rows[n - 1]]);
                for threshold in [probe, probe * 1.5 + 0.01, 0.0] {
                    let fast = matched_pairs(
                        &matrix,
                        &rows,
                        &submaps,
                        (0, 1),
                        (metric, screening),
                        threshold,
                    );
                    let mut slow = Vec::new();
                    for &fa in submaps.frames_of(0) {
                        for &fb in submaps.frames_of(1) {
                            let d = metric.distance(&data[rows[fa]], &data[rows[fb]]);
                            if d < threshold {
                                slow.push((fa, fb, d));
                            }
                        }
                    }
                    slow.sort_by(|x, y| {
                        x.2.total_cmp(&y.2).then(x.0.cmp(&y.0)).then(x.1.cmp(&y.1))
                    });
                    assert_eq!(fast, slow, "case {case} {metric} {screening} {threshold}");
                    // Each frame's closest partner, both sides, from the sorted list: the
                    // first pair a frame appears in.
                    let (mut seen_a, mut seen_b) = (Vec::new(), Vec::new());
                    let expected: Vec<Match> = slow
                        .iter()
                        .filter(|m| {
                            let new_a = !seen_a.contains(&m.0);
                            let new_b = !seen_b.contains(&m.1);
                            seen_a.push(m.0);
                            seen_b.push(m.1);
                            new_a || new_b
                        })
                        .copied()
                        .collect();
                    let best = best_partners(
                        &matrix,
                        &rows,
                        &submaps,
                        (0, 1),
                        (metric, screening),
                        threshold,
                    );
                    assert_eq!(best, expected, "case {case} {metric} {threshold}");
                }
            }
        }
    }
}
