//! `S_vpr`: the smallest descriptor distance between any frame of submap `i` and any frame of
//! submap `j`, with the frame pair that attains it.
//!
//! The `N x N` matrix of frame distances is never held in memory. Frames are ordered by
//! submap and cut into tiles of [`TILE`] rows. A task takes a band of row tiles against a
//! run of column tiles of the upper triangle; for every tile pair, single-precision matrix
//! products (`matrixmultiply`, over blocks of 256 dimensions summed in double precision)
//! give the dot products, which are reduced at once to a window of candidates for each
//! submap pair the tiles touch: every frame pair within the products' rounding bound of the
//! smallest value. Tasks run in parallel and their windows are merged in task order. Every
//! candidate is then measured exactly with [`Metric::distance`], and the smallest distance
//! (earliest frame pair on ties) is `S_vpr`, so the result depends neither on the number of
//! threads nor on the precision of the products. A submap pair with more than
//! `MAX_CANDIDATES` candidates is screened again with double-precision products first.

use ndarray::Array2;
use rayon::prelude::*;

use super::kernel::{BLOCK, tile_dots, tile_products_blocked};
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
/// A window that would hold more than its limit overflows instead: it keeps only the
/// smallest key, and the submap pair is measured again in double precision.
#[derive(Debug, Clone, Default)]
struct Window {
    best: f64,
    items: Vec<Candidate>,
    overflow: bool,
}

impl Window {
    fn new() -> Self {
        Window {
            best: f64::INFINITY,
            items: Vec::new(),
            overflow: false,
        }
    }

    fn push(&mut self, c: Candidate, window: f64, limit: usize) {
        if c.0 > self.best + window {
            return;
        }
        if c.0 < self.best {
            self.best = c.0;
            let keep = self.best + window;
            self.items.retain(|x| x.0 <= keep);
        }
        if self.overflow {
            return;
        }
        self.items.push(c);
        if self.items.len() > limit {
            self.overflow = true;
            self.items = Vec::new();
        }
    }

    fn merge(&mut self, other: Window, window: f64, limit: usize) {
        self.best = self.best.min(other.best);
        if other.overflow && !self.overflow {
            self.overflow = true;
            self.items = Vec::new();
        }
        for c in other.items {
            self.push(c, window, limit);
        }
    }

    /// The candidates in order, or `None` when the window overflowed.
    fn finish(mut self, window: f64) -> Option<Vec<Candidate>> {
        if self.overflow {
            return None;
        }
        let keep = self.best + window;
        self.items.retain(|x| x.0 <= keep);
        self.items.sort_by(order);
        Some(self.items)
    }
}

/// The most candidates a submap pair keeps from the single-precision products; beyond it
/// (many frame pairs within the rounding bound of each other, as with near-duplicate
/// frames in high dimensions), the pair is screened again with double-precision products,
/// whose window is about 5e8 times narrower. Bounds the memory of the candidates.
const MAX_CANDIDATES: usize = 128;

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
    if let Some(vectors) = descriptors.bow() {
        return Ok(super::bow::bow_distances(vectors, rows, submaps, progress));
    }
    if dim == 0 {
        return Err(Error::Invalid("descriptors have 0 dimensions".to_string()));
    }
    // Position p in the grouped order holds frame order[p].
    let frame_at = &submaps.order;
    let sub_at: Vec<usize> = frame_at.iter().map(|&f| submaps.of_frame[f]).collect();
    let squared = descriptors.row_squared_norms();
    let norms: Vec<f64> = frame_at.iter().map(|&f| squared[rows[f]].sqrt()).collect();
    if metric == Metric::Cosine
        && let Some(p) = norms.iter().position(|&x| x == 0.0)
    {
        return Err(Error::Invalid(format!(
            "descriptor row {} is all zeros: the cosine distance is undefined for it",
            rows[frame_at[p]]
        )));
    }
    let max_squared = norms.iter().fold(0.0f64, |a, &b| a.max(b * b));
    let summed = match screening {
        Screening::F32 => dim.min(BLOCK),
        Screening::F64 => dim,
    };
    let window = screening_window(summed, screening.epsilon(), metric, max_squared);
    let tiles = n.div_ceil(TILE);
    // Only pairs with sub(row) < sub(col) count; tile pairs that hold none are skipped.
    let useful = |a: usize, b: usize| {
        let (ra, rb) = (tile_range(a, n), tile_range(b, n));
        sub_at[ra.start] < sub_at[rb.end - 1]
    };
    let tile_pairs = (0..tiles)
        .map(|a| (a..tiles).filter(|&b| useful(a, b)).count() as u64)
        .sum();
    // A task is a band of row tiles against a run of column tiles: each row tile is loaded
    // once per task, each column tile once per band. Many tasks of similar size keep the
    // threads busy to the end.
    let band = (BAND_BYTES / (TILE * dim * 4)).clamp(1, 8);
    let tasks: Vec<(std::ops::Range<usize>, std::ops::Range<usize>)> = (0..tiles)
        .step_by(band)
        .flat_map(|t| {
            let rows = t..(t + band).min(tiles);
            (t..tiles)
                .step_by(COLUMN_TILES)
                .map(move |c| (rows.clone(), c..(c + COLUMN_TILES).min(tiles)))
        })
        .collect();
    let ctx = Reduction {
        sub_at: &sub_at,
        frame_at,
        norms: &norms,
        metric,
        window,
        limit: match screening {
            Screening::F32 => MAX_CANDIDATES,
            Screening::F64 => usize::MAX,
        },
    };
    let scale_of = |p: usize| match metric {
        Metric::Cosine => 1.0 / norms[p],
        Metric::Euclidean => 1.0,
    };
    let load_f64 = |range: std::ops::Range<usize>| -> Vec<f64> {
        let mut buf = vec![0.0; range.len() * dim];
        for (k, p) in range.enumerate() {
            let out = &mut buf[k * dim..(k + 1) * dim];
            descriptors.row_into(rows[frame_at[p]], out);
            let s = scale_of(p);
            out.iter_mut().for_each(|x| *x *= s);
        }
        buf
    };
    progress.start("S_vpr", tile_pairs);
    // Writes the rows at grouped positions `range`, scaled for the metric, into `out`.
    let load_f32 = |range: std::ops::Range<usize>, out: &mut Vec<f32>| {
        out.clear();
        out.resize(range.len() * dim, 0.0);
        for (k, p) in range.enumerate() {
            let row = &mut out[k * dim..(k + 1) * dim];
            descriptors.row_into_f32(rows[frame_at[p]], scale_of(p), row);
        }
    };
    let partials: Vec<Vec<(usize, usize, Window)>> = tasks
        .par_iter()
        .map(|(band, columns)| {
            let mut found = Vec::new();
            let mut tiles = Tiles::new(screening);
            for a in band.clone() {
                tiles.load_left(tile_range(a, n), &load_f32, &load_f64);
            }
            for b in columns.clone() {
                let pairs: Vec<usize> = band.clone().filter(|&a| a <= b && useful(a, b)).collect();
                if pairs.is_empty() {
                    continue;
                }
                let rb = tile_range(b, n);
                tiles.load_right(rb.clone(), &load_f32, &load_f64);
                for a in pairs {
                    let ra = tile_range(a, n);
                    let dots = tiles.products(a - band.start, ra.len(), rb.len(), dim);
                    ctx.reduce(dots, rb.len(), ra, rb.clone(), &mut found);
                    progress.advance(1);
                }
            }
            found
        })
        .collect();
    progress.finish();
    let refine_start = std::time::Instant::now();
    let mut best: Vec<Window> = vec![Window::new(); m * m];
    for (i, j, w) in partials.into_iter().flatten() {
        best[i * m + j].merge(w, window, ctx.limit);
    }
    let mut distances = Array2::zeros((m, m));
    let mut pairs = Array2::from_elem((m, m), (usize::MAX, usize::MAX));
    let upper: Vec<(usize, usize)> = (0..m)
        .flat_map(|i| (i + 1..m).map(move |j| (i, j)))
        .collect();
    let candidates: Vec<Option<Vec<Candidate>>> =
        best.into_iter().map(|w| w.finish(window)).collect();
    // The positions of each submap's frames in the grouped order.
    let mut span = vec![0..0; m];
    for (p, &s) in sub_at.iter().enumerate() {
        if span[s].is_empty() {
            span[s] = p..p + 1;
        } else {
            span[s].end = p + 1;
        }
    }
    // A submap pair whose window overflowed: its frames again, in double precision.
    let double = Reduction {
        window: screening_window(dim, f64::EPSILON, metric, max_squared),
        limit: usize::MAX,
        ..ctx
    };
    let rescreen = |i: usize, j: usize| -> Vec<Candidate> {
        let mut found = Vec::new();
        for ta in span[i].clone().step_by(TILE) {
            let ra = ta..(ta + TILE).min(span[i].end);
            let left = load_f64(ra.clone());
            for tb in span[j].clone().step_by(TILE) {
                let rb = tb..(tb + TILE).min(span[j].end);
                let right = load_f64(rb.clone());
                let dots = tile_dots(&left, &right, ra.len(), rb.len(), dim);
                double.reduce(&dots, rb.len(), ra.clone(), rb, &mut found);
            }
        }
        let mut w = Window::new();
        for (_, _, part) in found {
            w.merge(part, double.window, usize::MAX);
        }
        w.finish(double.window).expect("no limit")
    };
    let exact: Vec<(Candidate, usize, bool)> = upper
        .par_iter()
        .map_init(
            || (vec![0.0; dim], vec![0.0; dim]),
            |(a, b), &(i, j)| {
                let (list, again) = match &candidates[i * m + j] {
                    Some(list) => (std::borrow::Cow::Borrowed(list), false),
                    None => (std::borrow::Cow::Owned(rescreen(i, j)), true),
                };
                let best = list
                    .iter()
                    .map(|&(_, fa, fb)| {
                        let (ra, rb) = (rows[fa], rows[fb]);
                        descriptors.row_into(ra, a);
                        descriptors.row_into(rb, b);
                        let d = metric.distance_with_norms(a, b, squared[ra], squared[rb]);
                        (d, fa, fb)
                    })
                    .min_by(order)
                    .expect("every submap pair has frames");
                (best, list.len(), again)
            },
        )
        .collect();
    let measured: usize = exact.iter().map(|e| e.1).sum();
    let again = exact.iter().filter(|e| e.2).count();
    progress.timed(
        &format!(
            "exact distances of {measured} candidate pairs ({again} submap pairs screened again in double precision)"
        ),
        refine_start.elapsed().as_secs_f64(),
    );
    let exact: Vec<Candidate> = exact.into_iter().map(|e| e.0).collect();
    for (&(i, j), &(d, fa, fb)) in upper.iter().zip(&exact) {
        distances[[i, j]] = d;
        distances[[j, i]] = d;
        pairs[[i, j]] = (fa, fb);
        pairs[[j, i]] = (fb, fa);
    }
    Ok(VprDistances { distances, pairs })
}

/// The screening key of a frame pair from the dot product of its (scaled) descriptors:
/// `1 - dot` for the cosine distance of unit vectors, the squared distance
/// `|a|^2 + |b|^2 - 2 dot` for the Euclidean one (`a2`, `b2` the squared norms).
pub(crate) fn screening_key(metric: Metric, dot: f64, a2: f64, b2: f64) -> f64 {
    match metric {
        Metric::Cosine => 1.0 - dot,
        Metric::Euclidean => a2 + b2 - 2.0 * dot,
    }
}

/// How far above the smallest screening key the exact minimum's key can lie, doubled.
///
/// A key from products that sum `summed` dimensions at a time with machine epsilon
/// `epsilon` (unit roundoff u = epsilon / 2) is within (summed + 3) u scale of its exact
/// value: the rounding of the inputs and the bound gamma_k of a dot product of k terms,
/// whatever the order of summation. scale is 1 for the cosine key of unit vectors and
/// 2 max |a|^2 (`max_squared` the largest squared norm) for the Euclidean key. The exact
/// minimum's key is therefore within 2 (summed + 3) u scale = (summed + 3) epsilon scale
/// of the smallest key; the window is twice that, with room to spare for the rounding of
/// the norms.
pub(crate) fn screening_window(
    summed: usize,
    epsilon: f64,
    metric: Metric,
    max_squared: f64,
) -> f64 {
    let scale = match metric {
        Metric::Cosine => 1.0,
        Metric::Euclidean => 2.0 * max_squared,
    };
    2.0 * (summed as f64 + 4.0) * epsilon * scale
}

/// Bytes of single-precision rows per band of row tiles (a band is reused against every
/// column tile of its tasks, so larger bands load the column tiles less often).
const BAND_BYTES: usize = 16 << 20;

/// Column tiles per task.
const COLUMN_TILES: usize = 8;

/// The tiles of one task in the precision of the screening: the band's row tiles, the
/// current column tile, and the products of a pair of them (always `f64`).
enum Tiles {
    /// Single-precision rows; products over blocks of dimensions summed in double.
    F32 {
        left: Vec<Vec<f32>>,
        right: Vec<f32>,
        scratch: Vec<f32>,
        out: Vec<f64>,
    },
    /// Double-precision rows and products.
    F64 {
        left: Vec<Vec<f64>>,
        right: Vec<f64>,
        out: Vec<f64>,
    },
}

type LoadF32<'a> = dyn Fn(std::ops::Range<usize>, &mut Vec<f32>) + 'a;
type LoadF64<'a> = dyn Fn(std::ops::Range<usize>) -> Vec<f64> + 'a;

impl Tiles {
    fn new(screening: Screening) -> Self {
        match screening {
            Screening::F32 => Tiles::F32 {
                left: Vec::new(),
                right: Vec::new(),
                scratch: Vec::new(),
                out: Vec::new(),
            },
            Screening::F64 => Tiles::F64 {
                left: Vec::new(),
                right: Vec::new(),
                out: Vec::new(),
            },
        }
    }

    /// Appends the row tile at grouped positions `range` to the band.
    fn load_left(&mut self, range: std::ops::Range<usize>, f32s: &LoadF32, f64s: &LoadF64) {
        match self {
            Tiles::F32 { left, .. } => {
                let mut buf = Vec::new();
                f32s(range, &mut buf);
                left.push(buf);
            }
            Tiles::F64 { left, .. } => left.push(f64s(range)),
        }
    }

    /// Makes the tile at grouped positions `range` the column tile.
    fn load_right(&mut self, range: std::ops::Range<usize>, f32s: &LoadF32, f64s: &LoadF64) {
        match self {
            Tiles::F32 { right, .. } => f32s(range, right),
            Tiles::F64 { right, .. } => *right = f64s(range),
        }
    }

    /// The products (`ma x mb`, row-major) of row tile `a` of the band and the column tile.
    fn products(&mut self, a: usize, ma: usize, mb: usize, dim: usize) -> &[f64] {
        match self {
            Tiles::F32 {
                left,
                right,
                scratch,
                out,
            } => {
                tile_products_blocked(&left[a], right, ma, mb, dim, scratch, out);
                out
            }
            Tiles::F64 { left, right, out } => {
                *out = tile_dots(&left[a], right, ma, mb, dim);
                out
            }
        }
    }
}

/// What the reduction of a tile of products to submap-pair minima needs to know.
struct Reduction<'a> {
    /// The submap of each position in the grouped order.
    sub_at: &'a [usize],
    /// The frame at each position.
    frame_at: &'a [usize],
    /// The descriptor norm at each position.
    norms: &'a [f64],
    metric: Metric,
    window: f64,
    /// The most candidates per submap pair (see [`Window`]).
    limit: usize,
}

impl Reduction<'_> {
    /// Reduces the products of rows `ra` and columns `rb` (`dots[r * ld + c]`) into the
    /// candidate windows of the submap pairs they touch, appended to `found`.
    fn reduce(
        &self,
        dots: &[f64],
        ld: usize,
        ra: std::ops::Range<usize>,
        rb: std::ops::Range<usize>,
        found: &mut Vec<(usize, usize, Window)>,
    ) {
        let sub_at = self.sub_at;
        // Runs of columns in one submap.
        let mut runs: Vec<(usize, usize, usize)> = Vec::new();
        for c in 0..rb.len() {
            let s = sub_at[rb.start + c];
            match runs.last_mut() {
                Some(run) if run.2 == s => run.1 = c + 1,
                _ => runs.push((c, c + 1, s)),
            }
        }
        let (sa0, sa1) = (sub_at[ra.start], sub_at[ra.end - 1]);
        let sb0 = sub_at[rb.start];
        let wb = sub_at[rb.end - 1] - sb0 + 1;
        let mut local: Vec<Window> = vec![Window::new(); (sa1 - sa0 + 1) * wb];
        for r in 0..ra.len() {
            let pr = ra.start + r;
            let si = sub_at[pr];
            let row = &dots[r * ld..r * ld + rb.len()];
            let first = runs.partition_point(|run| run.2 <= si);
            for &(c0, c1, sj) in &runs[first..] {
                let w = &mut local[(si - sa0) * wb + (sj - sb0)];
                for (c, &dot) in row[c0..c1].iter().enumerate() {
                    let pc = rb.start + c0 + c;
                    let (nr, nc) = (self.norms[pr], self.norms[pc]);
                    let key = screening_key(self.metric, dot, nr * nr, nc * nc);
                    if key <= w.best + self.window {
                        let c = (key, self.frame_at[pr], self.frame_at[pc]);
                        w.push(c, self.window, self.limit);
                    }
                }
            }
        }
        found.extend(
            local
                .into_iter()
                .enumerate()
                .filter(|(_, w)| !w.items.is_empty() || w.overflow)
                .map(|(k, w)| (sa0 + k / wb, sb0 + k % wb, w)),
        );
    }
}

/// The rows of tile `t` of `n` rows.
pub(crate) fn tile_range(t: usize, n: usize) -> std::ops::Range<usize> {
    t * TILE..((t + 1) * TILE).min(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    /// Keeps the steps reported through [`Progress::timed`].
    #[derive(Default)]
    struct Steps(Mutex<Vec<String>>);

    impl Progress for Steps {
        fn timed(&self, name: &str, _seconds: f64) {
            self.0.lock().unwrap().push(name.to_string());
        }
    }

    #[test]
    fn crowded_windows_are_screened_again_in_double_precision() {
        // Two submaps of 300 identical-looking frames (differences of 1e-9, far inside the
        // single-precision window): far more candidates than a window keeps.
        let n = 600;
        let rows: Vec<Vec<f64>> = (0..n)
            .map(|k| {
                (0..64)
                    .map(|d| 1.0 + ((k * 31 + d) % 7) as f64 * 1e-9)
                    .collect()
            })
            .collect();
        let times: Vec<crate::timestamp::Nanos> = (0..n)
            .map(|k| crate::timestamp::Nanos::from_seconds(k as i64))
            .collect();
        let labels: Vec<i64> = (0..n).map(|k| (k / 300) as i64).collect();
        let submaps = Submaps::new(&times, &labels);
        let matrix = DescriptorMatrix::from_rows_f64(&rows).unwrap();
        let order: Vec<usize> = (0..n).collect();
        let steps = Steps::default();
        let fast = vpr_distances(&matrix, &order, &submaps, Metric::Cosine, &steps).unwrap();
        let reported = steps.0.lock().unwrap().join("; ");
        assert!(
            reported.contains("(1 submap pairs screened again"),
            "{reported}"
        );
        let mut best = (f64::INFINITY, 0, 0);
        for a in 0..300 {
            for b in 300..600 {
                let d = Metric::Cosine.distance(&rows[a], &rows[b]);
                if d < best.0 {
                    best = (d, a, b);
                }
            }
        }
        assert_eq!(fast.distances[[0, 1]], best.0);
        assert_eq!(fast.pairs[[0, 1]], (best.1, best.2));
    }
}
