//! `S_vpr`: the smallest descriptor distance between any frame of submap `i` and any frame of
//! submap `j`, with the frame pair that attains it.
//!
//! The `N x N` matrix of frame distances is never held in memory. Frames are ordered by
//! submap, cut into tiles of [`TILE`] rows, and for every pair of tiles in the upper
//! triangle one matrix product (`f64`, `matrixmultiply`) gives the dot products, which are
//! reduced at once to the minimum of each submap pair the tiles touch. Tile pairs run in
//! parallel; their partial minima are merged in a fixed order with a fixed tie-break
//! (smallest distance, then earliest frame pair), so the result does not depend on the
//! number of threads. The distance of each final pair is then recomputed directly from its
//! two descriptors.

use ndarray::Array2;
use rayon::prelude::*;

use crate::descriptors::{DescriptorMatrix, Metric};
use crate::error::{Error, Result};
use crate::progress::Progress;
use crate::submaps::Submaps;

/// Rows per tile of the blocked distance computation.
pub const TILE: usize = 256;

/// `S_vpr` and the frame pairs behind it.
#[derive(Debug, Clone)]
pub struct VprDistances {
    /// `S_vpr` (M x M, symmetric, zero diagonal).
    pub distances: Array2<f64>,
    /// `pairs[[i, j]] = (a, b)`: frame `a` of submap `i` and frame `b` of submap `j` at
    /// distance `S_vpr[i, j]`; `(usize::MAX, usize::MAX)` on the diagonal.
    pub pairs: Array2<(usize, usize)>,
}

/// A candidate minimum of one submap pair: (distance, frame in the lower submap, frame in
/// the higher submap).
type Candidate = (f64, usize, usize);

fn better(a: &Candidate, b: &Candidate) -> bool {
    a.0.total_cmp(&b.0)
        .then(a.1.cmp(&b.1))
        .then(a.2.cmp(&b.2))
        .is_lt()
}

/// Computes `S_vpr` for the frames of `submaps`; frame `f` has descriptor row `rows[f]`.
pub fn vpr_distances(
    descriptors: &DescriptorMatrix,
    rows: &[usize],
    submaps: &Submaps,
    metric: Metric,
    progress: &dyn Progress,
) -> Result<VprDistances> {
    let n = submaps.frame_count();
    let m = submaps.len();
    let dim = descriptors.dim();
    assert_eq!(rows.len(), n, "one descriptor row per frame");
    if dim == 0 {
        return Err(Error::Invalid(
            "descriptors have 0 dimensions".to_string(),
        ));
    }
    // Position p in the grouped order holds frame order[p].
    let frame_at = &submaps.order;
    let sub_at: Vec<usize> = frame_at.iter().map(|&f| submaps.of_frame[f]).collect();
    let norms_all = descriptors.row_norms();
    let norms: Vec<f64> = frame_at.iter().map(|&f| norms_all[rows[f]]).collect();
    if metric == Metric::Cosine
        && let Some(p) = norms.iter().position(|&x| x == 0.0)
    {
        return Err(Error::Invalid(format!(
            "descriptor row {} is all zeros: the cosine distance is undefined for it",
            rows[frame_at[p]]
        )));
    }
    let tiles = n.div_ceil(TILE);
    let mut tile_pairs = Vec::new();
    for a in 0..tiles {
        for b in a..tiles {
            let (ra, rb) = (tile_range(a, n), tile_range(b, n));
            // Only pairs with sub(row) < sub(col) count; skip tiles that hold none.
            if sub_at[ra.start] < sub_at[rb.end - 1] {
                tile_pairs.push((a, b));
            }
        }
    }
    progress.start("S_vpr", tile_pairs.len() as u64);
    let load = |range: std::ops::Range<usize>| -> Vec<f64> {
        let mut buf = vec![0.0; range.len() * dim];
        for (k, p) in range.enumerate() {
            let out = &mut buf[k * dim..(k + 1) * dim];
            descriptors.row_into(rows[frame_at[p]], out);
            if metric == Metric::Cosine {
                let inv = 1.0 / norms[p];
                out.iter_mut().for_each(|x| *x *= inv);
            }
        }
        buf
    };
    let partials: Vec<Vec<(usize, usize, Candidate)>> = tile_pairs
        .par_iter()
        .map(|&(a, b)| {
            let (ra, rb) = (tile_range(a, n), tile_range(b, n));
            let (ma, mb) = (ra.len(), rb.len());
            let buf_a = load(ra.clone());
            let buf_b = if a == b { buf_a.clone() } else { load(rb.clone()) };
            let mut dots = vec![0.0f64; ma * mb];
            // SAFETY: the pointers address buffers of exactly ma*dim, mb*dim and ma*mb
            // elements with the strides given (row-major A, B read as its transpose).
            unsafe {
                matrixmultiply::dgemm(
                    ma,
                    dim,
                    mb,
                    1.0,
                    buf_a.as_ptr(),
                    dim as isize,
                    1,
                    buf_b.as_ptr(),
                    1,
                    dim as isize,
                    0.0,
                    dots.as_mut_ptr(),
                    mb as isize,
                    1,
                );
            }
            let (sa0, sa1) = (sub_at[ra.start], sub_at[ra.end - 1]);
            let (sb0, sb1) = (sub_at[rb.start], sub_at[rb.end - 1]);
            let (wa, wb) = (sa1 - sa0 + 1, sb1 - sb0 + 1);
            let mut local: Vec<Option<Candidate>> = vec![None; wa * wb];
            for r in 0..ma {
                let pr = ra.start + r;
                let si = sub_at[pr];
                for c in 0..mb {
                    let pc = rb.start + c;
                    let sj = sub_at[pc];
                    if si >= sj {
                        continue;
                    }
                    let dot = dots[r * mb + c];
                    let d = match metric {
                        Metric::Cosine => 1.0 - dot,
                        Metric::Euclidean => {
                            (norms[pr] * norms[pr] + norms[pc] * norms[pc] - 2.0 * dot)
                                .max(0.0)
                                .sqrt()
                        }
                    };
                    let cand = (d, frame_at[pr], frame_at[pc]);
                    let slot = &mut local[(si - sa0) * wb + (sj - sb0)];
                    if slot.as_ref().is_none_or(|s| better(&cand, s)) {
                        *slot = Some(cand);
                    }
                }
            }
            progress.advance(1);
            local
                .into_iter()
                .enumerate()
                .filter_map(|(k, c)| c.map(|c| (sa0 + k / wb, sb0 + k % wb, c)))
                .collect()
        })
        .collect();
    progress.finish();
    let mut best: Vec<Option<Candidate>> = vec![None; m * m];
    for (i, j, cand) in partials.into_iter().flatten() {
        let slot = &mut best[i * m + j];
        if slot.as_ref().is_none_or(|s| better(&cand, s)) {
            *slot = Some(cand);
        }
    }
    let mut distances = Array2::zeros((m, m));
    let mut pairs = Array2::from_elem((m, m), (usize::MAX, usize::MAX));
    for i in 0..m {
        for j in i + 1..m {
            let (_, fa, fb) = best[i * m + j].expect("every submap pair has frames");
            let d = metric.distance(
                &descriptors.row_f64(rows[fa]),
                &descriptors.row_f64(rows[fb]),
            );
            distances[[i, j]] = d;
            distances[[j, i]] = d;
            pairs[[i, j]] = (fa, fb);
            pairs[[j, i]] = (fb, fa);
        }
    }
    Ok(VprDistances { distances, pairs })
}

fn tile_range(t: usize, n: usize) -> std::ops::Range<usize> {
    t * TILE..((t + 1) * TILE).min(n)
}
