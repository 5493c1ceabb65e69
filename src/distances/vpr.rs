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

/// A candidate minimum of one submap pair: (screening key, frame in the lower submap,
/// frame in the higher submap). The key is the distance from the matrix product for the
/// cosine metric and its square for the Euclidean one.
type Candidate = (f64, usize, usize);

/// The precision of the matrix products that screen the frame pairs. The result is the
/// same either way (every candidate within the products' rounding bound is measured
/// exactly); `F32` runs about twice as fast, `F64` has a narrower window and so fewer
/// candidates to measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Screening {
    /// Single-precision products (the default).
    #[default]
    F32,
    /// Double-precision products.
    F64,
}

impl std::str::FromStr for Screening {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "f32" => Ok(Screening::F32),
            "f64" => Ok(Screening::F64),
            _ => Err(format!(
                "unknown screening precision {s:?}: expected f32 or f64"
            )),
        }
    }
}

impl Screening {
    /// Machine epsilon of the products.
    fn epsilon(self) -> f64 {
        match self {
            Screening::F32 => f64::from(f32::EPSILON),
            Screening::F64 => f64::EPSILON,
        }
    }
}

fn order(a: &Candidate, b: &Candidate) -> std::cmp::Ordering {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2))
}

/// The candidates of one submap pair whose key lies within `window` of the smallest key
/// seen: every frame pair that could be the exact minimum once rounding is accounted for.
#[derive(Debug, Clone, Default)]
struct Window {
    best: f64,
    items: Vec<Candidate>,
}

impl Window {
    fn new() -> Self {
        Window {
            best: f64::INFINITY,
            items: Vec::new(),
        }
    }

    fn push(&mut self, c: Candidate, window: f64) {
        if c.0 > self.best + window {
            return;
        }
        if c.0 < self.best {
            self.best = c.0;
            let limit = self.best + window;
            self.items.retain(|x| x.0 <= limit);
        }
        self.items.push(c);
    }

    fn merge(&mut self, other: Window, window: f64) {
        for c in other.items {
            self.push(c, window);
        }
    }

    fn finish(mut self, window: f64) -> Vec<Candidate> {
        let limit = self.best + window;
        self.items.retain(|x| x.0 <= limit);
        self.items.sort_by(order);
        self.items
    }
}

/// Computes `S_vpr` for the frames of `submaps`; frame `f` has descriptor row `rows[f]`.
///
/// The matrix products screen the frame pairs; every pair within the products' rounding
/// bound of a submap pair's smallest value is then measured exactly with
/// [`Metric::distance`], and the smallest exact distance (earliest frame pair on ties) is
/// taken. The result is therefore the minimum of [`Metric::distance`] over all frame pairs,
/// whatever the [`Screening`] precision (single precision here).
pub fn vpr_distances(
    descriptors: &DescriptorMatrix,
    rows: &[usize],
    submaps: &Submaps,
    metric: Metric,
    progress: &dyn Progress,
) -> Result<VprDistances> {
    vpr_distances_with(
        descriptors,
        rows,
        submaps,
        metric,
        Screening::default(),
        progress,
    )
}

/// [`vpr_distances`] with the precision of the screening products chosen.
pub fn vpr_distances_with(
    descriptors: &DescriptorMatrix,
    rows: &[usize],
    submaps: &Submaps,
    metric: Metric,
    screening: Screening,
    progress: &dyn Progress,
) -> Result<VprDistances> {
    let n = submaps.frame_count();
    let m = submaps.len();
    let dim = descriptors.dim();
    assert_eq!(rows.len(), n, "one descriptor row per frame");
    if dim == 0 {
        return Err(Error::Invalid("descriptors have 0 dimensions".to_string()));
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
    // Two keys from the products differ from their exact values by at most
    // (dim + 2) * epsilon * scale together (the rounding of the inputs and of a dot product
    // of dim terms); the window is four times that.
    let scale = match metric {
        Metric::Cosine => 1.0,
        Metric::Euclidean => 2.0 * norms.iter().fold(0.0f64, |a, &b| a.max(b * b)),
    };
    let window = 4.0 * (dim as f64 + 4.0) * screening.epsilon() * scale;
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
    let partials: Vec<Vec<(usize, usize, Window)>> = tile_pairs
        .par_iter()
        .map(|&(a, b)| {
            let (ra, rb) = (tile_range(a, n), tile_range(b, n));
            let (ma, mb) = (ra.len(), rb.len());
            let buf_a = load(ra.clone());
            let buf_b = if a == b {
                buf_a.clone()
            } else {
                load(rb.clone())
            };
            let dots = match screening {
                Screening::F64 => tile_dots(&buf_a, &buf_b, ma, mb, dim),
                Screening::F32 => {
                    let a32: Vec<f32> = buf_a.iter().map(|&x| x as f32).collect();
                    let b32: Vec<f32> = buf_b.iter().map(|&x| x as f32).collect();
                    tile_dots_f32(&a32, &b32, ma, mb, dim)
                        .into_iter()
                        .map(f64::from)
                        .collect()
                }
            };
            let (sa0, sa1) = (sub_at[ra.start], sub_at[ra.end - 1]);
            let (sb0, sb1) = (sub_at[rb.start], sub_at[rb.end - 1]);
            let (wa, wb) = (sa1 - sa0 + 1, sb1 - sb0 + 1);
            let mut local: Vec<Window> = vec![Window::new(); wa * wb];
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
                    let key = match metric {
                        Metric::Cosine => 1.0 - dot,
                        Metric::Euclidean => {
                            norms[pr] * norms[pr] + norms[pc] * norms[pc] - 2.0 * dot
                        }
                    };
                    local[(si - sa0) * wb + (sj - sb0)]
                        .push((key, frame_at[pr], frame_at[pc]), window);
                }
            }
            progress.advance(1);
            local
                .into_iter()
                .enumerate()
                .filter(|(_, w)| !w.items.is_empty())
                .map(|(k, w)| (sa0 + k / wb, sb0 + k % wb, w))
                .collect()
        })
        .collect();
    progress.finish();
    let mut best: Vec<Window> = vec![Window::new(); m * m];
    for (i, j, w) in partials.into_iter().flatten() {
        best[i * m + j].merge(w, window);
    }
    let mut distances = Array2::zeros((m, m));
    let mut pairs = Array2::from_elem((m, m), (usize::MAX, usize::MAX));
    let upper: Vec<(usize, usize)> = (0..m)
        .flat_map(|i| (i + 1..m).map(move |j| (i, j)))
        .collect();
    let candidates: Vec<Vec<Candidate>> = best.into_iter().map(|w| w.finish(window)).collect();
    let exact: Vec<Candidate> = upper
        .par_iter()
        .map(|&(i, j)| {
            candidates[i * m + j]
                .iter()
                .map(|&(_, fa, fb)| {
                    let d = metric.distance(
                        &descriptors.row_f64(rows[fa]),
                        &descriptors.row_f64(rows[fb]),
                    );
                    (d, fa, fb)
                })
                .min_by(order)
                .expect("every submap pair has frames")
        })
        .collect();
    for (&(i, j), &(d, fa, fb)) in upper.iter().zip(&exact) {
        distances[[i, j]] = d;
        distances[[j, i]] = d;
        pairs[[i, j]] = (fa, fb);
        pairs[[j, i]] = (fb, fa);
    }
    Ok(VprDistances { distances, pairs })
}

/// The rows of tile `t` of `n` rows.
pub(crate) fn tile_range(t: usize, n: usize) -> std::ops::Range<usize> {
    t * TILE..((t + 1) * TILE).min(n)
}

/// `A B^T` in single precision (row-major, `ma x mb`) of two row-major tiles.
fn tile_dots_f32(a: &[f32], b: &[f32], ma: usize, mb: usize, dim: usize) -> Vec<f32> {
    assert!(a.len() >= ma * dim && b.len() >= mb * dim, "tile buffers");
    let mut dots = vec![0.0f32; ma * mb];
    // SAFETY: as in `tile_dots`.
    unsafe {
        matrixmultiply::sgemm(
            ma,
            dim,
            mb,
            1.0,
            a.as_ptr(),
            dim as isize,
            1,
            b.as_ptr(),
            1,
            dim as isize,
            0.0,
            dots.as_mut_ptr(),
            mb as isize,
            1,
        );
    }
    dots
}

/// `A B^T` (row-major, `ma x mb`) of two row-major tiles of `dim` columns.
pub(crate) fn tile_dots(a: &[f64], b: &[f64], ma: usize, mb: usize, dim: usize) -> Vec<f64> {
    assert!(a.len() >= ma * dim && b.len() >= mb * dim, "tile buffers");
    let mut dots = vec![0.0f64; ma * mb];
    // SAFETY: the pointers address buffers of at least ma*dim, mb*dim and ma*mb elements
    // with the strides given (row-major A, B read as its transpose).
    unsafe {
        matrixmultiply::dgemm(
            ma,
            dim,
            mb,
            1.0,
            a.as_ptr(),
            dim as isize,
            1,
            b.as_ptr(),
            1,
            dim as isize,
            0.0,
            dots.as_mut_ptr(),
            mb as isize,
            1,
        );
    }
    dots
}
