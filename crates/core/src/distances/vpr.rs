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
//!
//! Under the cosine metric an all-zero descriptor (a blank image) is at distance exactly 1
//! from every frame: such pairs need no measuring, and each submap pair keeps only the
//! earliest of them, so that a blank submap does not make all its pairs candidates.
//!
//! Each worker thread allocates its tile buffers once per call and reuses them from task
//! to task ([`crate::scratch`]), so the memory does not grow with the number of tasks.

use std::ops::Range;

use ndarray::Array2;
use rayon::prelude::*;

use super::kernel::{BLOCK, tile_dots_into, tile_products_blocked};
use super::window::{
    Candidate, Finished, Found, TaskWindows, Window, ZERO_DISTANCE, finish_single,
    merge_in_task_order, order,
};
use crate::descriptors::tiles::{TileLoader, unit_scale};
use crate::descriptors::{DenseMatrix, DescriptorMatrix, Metric};
use crate::error::{Error, Result};
use crate::progress::{Progress, check_cancelled};
use crate::scratch::PerWorker;
use crate::submaps::Submaps;

/// Rows per tile of the blocked distance computation.
pub const TILE: usize = 256;

/// `S_vpr` and the frame pairs behind it.
#[derive(Debug, Clone)]
pub struct VprDistances {
    /// `S_vpr` (M x M, symmetric, zero diagonal).
    pub distances: Array2<f64>,
    /// `pairs[[i, j]]`: the frame of submap `i` and the frame of submap `j` at distance
    /// `S_vpr[i, j]`; `None` on the diagonal, where no pair is meant.
    pub pairs: Array2<Option<FramePair>>,
}

/// Two frames (indices into the trajectory), one of each of two submaps: the closest pair
/// behind an `S_vpr` entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FramePair {
    /// The frame of the first submap (the row of the entry).
    pub first: usize,
    /// The frame of the second submap (the column of the entry).
    pub second: usize,
}

impl FramePair {
    /// The pair seen from the other submap.
    pub fn swapped(self) -> Self {
        FramePair {
            first: self.second,
            second: self.first,
        }
    }
}

impl From<(usize, usize)> for FramePair {
    fn from((first, second): (usize, usize)) -> Self {
        FramePair { first, second }
    }
}

impl From<FramePair> for (usize, usize) {
    fn from(p: FramePair) -> Self {
        (p.first, p.second)
    }
}

/// The `M x M` pairs of `entries` (`(i, j)`, `i != j`, with the pair of `i` and `j`; a later
/// entry replaces an earlier one of the same two submaps) and their mirror images, `None`
/// on the diagonal and wherever `entries` has none.
pub(crate) fn symmetric_pairs(
    m: usize,
    entries: impl IntoIterator<Item = ((usize, usize), FramePair)>,
) -> Array2<Option<FramePair>> {
    let mut pairs = Array2::from_elem((m, m), None);
    for ((i, j), p) in entries {
        pairs[[i, j]] = Some(p);
        pairs[[j, i]] = Some(p.swapped());
    }
    pairs
}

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
    assert_eq!(
        rows.len(),
        submaps.frame_count(),
        "one descriptor row per frame"
    );
    let descriptors = match descriptors {
        DescriptorMatrix::Bow(b) => {
            let d = super::bow::bow_distances(b.vectors(), rows, submaps, progress);
            return check_cancelled(progress).map(|()| d);
        }
        DescriptorMatrix::Dense(d) => d,
    };
    if descriptors.dim() == 0 {
        return Err(Error::Invalid("descriptors have 0 dimensions".to_string()));
    }
    let frames = Frames::new(descriptors, rows, submaps, metric);
    if let Some(p) = frames.squared.iter().position(|x| !x.is_finite()) {
        return Err(Error::Invalid(format!(
            "descriptor row {p}: its squared norm overflows a double (values beyond about 1e154): scale the descriptors"
        )));
    }
    let ctx = Reduction {
        frames: &frames,
        window: screening_window(
            frames.summed(screening),
            screening.epsilon(),
            metric,
            frames.max_squared,
        ),
        limit: match screening {
            Screening::F32 => MAX_CANDIDATES,
            Screening::F64 => usize::MAX,
        },
    };
    let windows = screen(&ctx, screening, progress);
    check_cancelled(progress)?;
    let refine_start = std::time::Instant::now();
    let (exact, measured, again) = refine(&ctx, windows, submaps.len());
    progress.timed(
        &format!(
            "exact distances of {measured} candidate pairs ({again} submap pairs screened again in double precision)"
        ),
        refine_start.elapsed().as_secs_f64(),
    );
    Ok(exact)
}

/// The frames in the grouped order (by submap) and their descriptors, as the kernels load
/// them.
struct Frames<'a> {
    descriptors: &'a DenseMatrix,
    loader: TileLoader<'a>,
    /// The descriptor row of each frame.
    rows: &'a [usize],
    /// The frame at each position of the grouped order.
    frame_at: &'a [usize],
    /// The submap of each position.
    sub_at: Vec<usize>,
    /// The positions of each submap's frames.
    span: Vec<std::ops::Range<usize>>,
    /// The descriptor norm at each position.
    norms: Vec<f64>,
    /// The squared norm of each descriptor row.
    squared: Vec<f64>,
    max_squared: f64,
    metric: Metric,
    dim: usize,
}

impl<'a> Frames<'a> {
    fn new(
        descriptors: &'a DenseMatrix,
        rows: &'a [usize],
        submaps: &'a Submaps,
        metric: Metric,
    ) -> Self {
        let frame_at = &submaps.order;
        let sub_at: Vec<usize> = frame_at.iter().map(|&f| submaps.of_frame[f]).collect();
        let squared = descriptors.row_squared_norms();
        let norms: Vec<f64> = frame_at.iter().map(|&f| squared[rows[f]].sqrt()).collect();
        let mut span = vec![0..0; submaps.len()];
        for (p, &s) in sub_at.iter().enumerate() {
            if span[s].is_empty() {
                span[s] = p..p + 1;
            } else {
                span[s].end = p + 1;
            }
        }
        Frames {
            descriptors,
            loader: TileLoader::new(descriptors),
            rows,
            frame_at,
            sub_at,
            span,
            max_squared: norms.iter().fold(0.0f64, |a, &b| a.max(b * b)),
            norms,
            squared,
            metric,
            dim: descriptors.dim(),
        }
    }

    /// Whether tile pair `(a, b)` holds a pair of frames that counts (`sub(row) < sub(col)`;
    /// tile pairs that hold none are skipped).
    fn useful(&self, a: usize, b: usize) -> bool {
        let n = self.sub_at.len();
        let (ra, rb) = (tile_range(a, n), tile_range(b, n));
        self.sub_at[ra.start] < self.sub_at[rb.end - 1]
    }

    /// Dimensions summed per product in the screening's precision.
    fn summed(&self, screening: Screening) -> usize {
        match screening {
            Screening::F32 => self.dim.min(BLOCK),
            Screening::F64 => self.dim,
        }
    }

    /// The factor the descriptor at position `p` is loaded with: to unit length for the
    /// cosine metric (an all-zero descriptor stays zero).
    fn scale(&self, p: usize) -> f64 {
        unit_scale(self.metric, self.norms[p])
    }

    /// The descriptor rows at positions `range`, with their [`Frames::scale`].
    fn scaled(&self, range: std::ops::Range<usize>) -> impl Iterator<Item = (usize, f64)> + '_ {
        range.map(|p| (self.rows[self.frame_at[p]], self.scale(p)))
    }

    /// Whether the pair at positions `p`, `q` involves an all-zero descriptor under the
    /// cosine metric (distance [`ZERO_DISTANCE`], exact).
    fn zero_pair(&self, p: usize, q: usize) -> bool {
        self.metric == Metric::Cosine && (self.norms[p] == 0.0 || self.norms[q] == 0.0)
    }

    /// Writes the rows at positions `range`, scaled, into `out` in single precision.
    fn load_f32(&self, range: std::ops::Range<usize>, out: &mut Vec<f32>) {
        self.loader
            .load_f32(self.scaled(range.clone()), range.len(), out);
    }

    /// Writes the rows at positions `range`, scaled, into `out` in double precision.
    fn load_f64(&self, range: std::ops::Range<usize>, out: &mut Vec<f64>) {
        self.loader
            .load_f64(self.scaled(range.clone()), range.len(), out);
    }

    /// [`Metric::distance`] of frames `fa` and `fb` (`a`, `b`: buffers of `dim` values).
    fn exact(&self, fa: usize, fb: usize, a: &mut [f64], b: &mut [f64]) -> f64 {
        let (ra, rb) = (self.rows[fa], self.rows[fb]);
        self.descriptors.row_into(ra, a);
        self.descriptors.row_into(rb, b);
        let (a2, b2) = (self.squared[ra], self.squared[rb]);
        self.metric.distance_with_norms(a, b, a2, b2)
    }
}

/// The screening: every task's windows, merged in task order into one window per submap
/// pair (`i * m + j`, `i < j`).
fn screen(ctx: &Reduction, screening: Screening, progress: &dyn Progress) -> Vec<Window> {
    let frames = ctx.frames;
    let (n, dim, m) = (frames.sub_at.len(), frames.dim, frames.span.len());
    let useful = |a: usize, b: usize| frames.useful(a, b);
    let (tasks, tile_pairs) = plan_tasks(frames);
    progress.start("S_vpr", tile_pairs);
    let workers: PerWorker<Worker> = PerWorker::new();
    tasks
        .par_iter()
        .enumerate()
        .for_each(|(task, (band, columns))| {
            let make = || Worker::new(screening);
            workers.with(make, |w| {
                w.windows.clear();
                let first = tile_range(band.start, n).start;
                w.tiles
                    .load_left(first..tile_range(band.end - 1, n).end, frames);
                for b in columns.clone() {
                    if progress.cancelled() {
                        break;
                    }
                    // The useful row tiles of the band are a prefix of it (submaps ascend):
                    // one strip of rows, one product per block of dimensions.
                    let count = band.clone().take_while(|&a| a <= b && useful(a, b)).count();
                    if count == 0 {
                        continue;
                    }
                    let rb = tile_range(b, n);
                    let ra = first..tile_range(band.start + count - 1, n).end;
                    w.tiles.load_right(rb.clone(), frames);
                    let dots = w.tiles.products(ra.len(), rb.len(), dim);
                    ctx.reduce(dots, rb.len(), ra, rb, &mut w.windows);
                    progress.advance(count as u64);
                }
                w.found.keep(task, &w.windows);
            });
        });
    progress.finish();
    let found: Vec<Found> = workers.into_values().into_iter().map(|w| w.found).collect();
    merge_in_task_order(&found, m, ctx.window, ctx.limit)
}

/// A task of the screening: a band of row tiles and a run of column tiles.
type Task = (Range<usize>, Range<usize>);

/// The tasks of the screening, each a band of row tiles against a run of column tiles (each
/// row tile is loaded once per task, each column tile once per band; many tasks of similar
/// size keep the threads busy to the end), and the number of useful tile pairs.
fn plan_tasks(frames: &Frames) -> (Vec<Task>, u64) {
    let tiles = frames.sub_at.len().div_ceil(TILE);
    let tile_pairs = (0..tiles)
        .map(|a| (a..tiles).filter(|&b| frames.useful(a, b)).count() as u64)
        .sum();
    let band = (BAND_BYTES / (TILE * frames.dim * 4)).clamp(1, 8);
    let tasks = (0..tiles)
        .step_by(band)
        .flat_map(|t| {
            let rows = t..(t + band).min(tiles);
            (t..tiles)
                .step_by(COLUMN_TILES)
                .map(move |c| (rows.clone(), c..(c + COLUMN_TILES).min(tiles)))
        })
        .collect();
    (tasks, tile_pairs)
}

/// What a worker of the screening keeps from task to task: its tiles, the windows of the
/// current task, and the windows of all its tasks.
struct Worker {
    tiles: Tiles,
    windows: TaskWindows,
    found: Found,
}

impl Worker {
    fn new(screening: Screening) -> Self {
        Worker {
            tiles: Tiles::new(screening),
            windows: TaskWindows::default(),
            found: Found::default(),
        }
    }
}

/// Buffers of the exact measurement of one worker: two descriptors, and the tiles of a
/// screening in double precision.
#[derive(Default)]
struct Refine {
    a: Vec<f64>,
    b: Vec<f64>,
    left: Vec<f64>,
    right: Vec<f64>,
    dots: Vec<f64>,
    windows: TaskWindows,
}

/// The exact `S_vpr` from the screened windows (`m` submaps), with the number of candidate
/// pairs measured and of submap pairs screened again in double precision.
fn refine(ctx: &Reduction, windows: Vec<Window>, m: usize) -> (VprDistances, usize, usize) {
    let frames = ctx.frames;
    let dim = frames.dim;
    let upper: Vec<(usize, usize)> = (0..m)
        .flat_map(|i| (i + 1..m).map(move |j| (i, j)))
        .collect();
    let finished: Vec<Finished> = windows.into_iter().map(|w| w.finish(ctx.window)).collect();
    // A submap pair whose window overflowed: its frames again, in double precision.
    let double = Reduction {
        window: screening_window(dim, f64::EPSILON, frames.metric, frames.max_squared),
        limit: usize::MAX,
        ..*ctx
    };
    let workers: PerWorker<Refine> = PerWorker::new();
    let exact: Vec<(Candidate, usize, bool)> = upper
        .par_iter()
        .map(|&(i, j)| {
            workers.with(Refine::default, |buf| {
                let done = &finished[i * m + j];
                let again = done
                    .candidates
                    .is_none()
                    .then(|| double.rescreen(i, j, buf));
                let done = again.as_ref().unwrap_or(done);
                let list = done.candidates.as_deref().unwrap_or_default();
                buf.a.resize(dim, 0.0);
                buf.b.resize(dim, 0.0);
                let best = list
                    .iter()
                    .map(|&(_, fa, fb)| (frames.exact(fa, fb, &mut buf.a, &mut buf.b), fa, fb))
                    .chain(done.zero.map(|(fa, fb)| (ZERO_DISTANCE, fa, fb)))
                    .min_by(order)
                    .expect("every submap pair has frames");
                (best, list.len(), again.is_some())
            })
        })
        .collect();
    drop(workers);
    let measured: usize = exact.iter().map(|e| e.1).sum();
    let again = exact.iter().filter(|e| e.2).count();
    let mut distances = Array2::zeros((m, m));
    for (&(i, j), &((d, _, _), _, _)) in upper.iter().zip(&exact) {
        distances[[i, j]] = d;
        distances[[j, i]] = d;
    }
    let best = upper.iter().zip(&exact);
    let pairs = symmetric_pairs(
        m,
        best.map(|(&ij, &((_, fa, fb), _, _))| (ij, (fa, fb).into())),
    );
    (VprDistances { distances, pairs }, measured, again)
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

/// The tiles of one worker in the precision of the screening: the current task's band of
/// rows, its column tile, and the products of a strip of the band with the column tile
/// (always `f64`). Kept from task to task, so each buffer is allocated once per worker.
struct Tiles {
    screening: Screening,
    left32: Vec<f32>,
    left64: Vec<f64>,
    right32: Vec<f32>,
    right64: Vec<f64>,
    /// Single-precision products of one block of dimensions.
    scratch: Vec<f32>,
    out: Vec<f64>,
}

impl Tiles {
    fn new(screening: Screening) -> Self {
        Tiles {
            screening,
            left32: Vec::new(),
            left64: Vec::new(),
            right32: Vec::new(),
            right64: Vec::new(),
            scratch: Vec::new(),
            out: Vec::new(),
        }
    }

    /// Makes the rows at grouped positions `range` the band.
    fn load_left(&mut self, range: std::ops::Range<usize>, frames: &Frames) {
        match self.screening {
            Screening::F32 => frames.load_f32(range, &mut self.left32),
            Screening::F64 => frames.load_f64(range, &mut self.left64),
        }
    }

    /// Makes the tile at grouped positions `range` the column tile.
    fn load_right(&mut self, range: std::ops::Range<usize>, frames: &Frames) {
        match self.screening {
            Screening::F32 => frames.load_f32(range, &mut self.right32),
            Screening::F64 => frames.load_f64(range, &mut self.right64),
        }
    }

    /// The products (`ma x mb`, row-major) of the first `ma` rows of the band and the
    /// column tile.
    fn products(&mut self, ma: usize, mb: usize, dim: usize) -> &[f64] {
        let out = &mut self.out;
        match self.screening {
            Screening::F32 => {
                let (left, right) = (&self.left32, &self.right32);
                tile_products_blocked(left, right, ma, mb, dim, &mut self.scratch, out);
            }
            Screening::F64 => tile_dots_into(&self.left64, &self.right64, ma, mb, dim, out),
        }
        out
    }
}

/// What the reduction of a tile of products to submap-pair minima needs to know.
#[derive(Clone, Copy)]
struct Reduction<'a> {
    frames: &'a Frames<'a>,
    window: f64,
    /// The most candidates per submap pair (see [`Window`]).
    limit: usize,
}

impl Reduction<'_> {
    /// Reduces the products of rows `ra` and columns `rb` (`dots[r * ld + c]`) into the
    /// candidate windows of the submap pairs they touch.
    fn reduce(
        &self,
        dots: &[f64],
        ld: usize,
        ra: std::ops::Range<usize>,
        rb: std::ops::Range<usize>,
        windows: &mut TaskWindows,
    ) {
        let frames = self.frames;
        let sub_at = &frames.sub_at;
        // Runs of columns in one submap: (first, end, submap, window slot of the row's
        // submap with it).
        let mut runs: Vec<(usize, usize, usize, usize)> = Vec::new();
        for c in 0..rb.len() {
            let s = sub_at[rb.start + c];
            match runs.last_mut() {
                Some(run) if run.2 == s => run.1 = c + 1,
                _ => runs.push((c, c + 1, s, 0)),
            }
        }
        let mut row_submap = usize::MAX;
        let mut first = 0;
        for r in 0..ra.len() {
            let pr = ra.start + r;
            let si = sub_at[pr];
            if si != row_submap {
                row_submap = si;
                first = runs.partition_point(|run| run.2 <= si);
                for run in &mut runs[first..] {
                    run.3 = windows.slot(si, run.2);
                }
            }
            let row = &dots[r * ld..r * ld + rb.len()];
            for &(c0, c1, _, k) in &runs[first..] {
                let w = windows.window(k);
                for (c, &dot) in row[c0..c1].iter().enumerate() {
                    let pc = rb.start + c0 + c;
                    let (nr, nc) = (frames.norms[pr], frames.norms[pc]);
                    let key = screening_key(frames.metric, dot, nr * nr, nc * nc);
                    if key <= w.best() + self.window {
                        let (fr, fc) = (frames.frame_at[pr], frames.frame_at[pc]);
                        if frames.zero_pair(pr, pc) {
                            w.push_zero((fr, fc), self.window);
                        } else {
                            w.push((key, fr, fc), self.window, self.limit);
                        }
                    }
                }
            }
        }
    }

    /// The window of submaps `i` and `j` from every one of their frame pairs, screened
    /// with this reduction (double precision, no limit) in the buffers of `buf`.
    fn rescreen(&self, i: usize, j: usize, buf: &mut Refine) -> Finished {
        let frames = self.frames;
        let (si, sj) = (frames.span[i].clone(), frames.span[j].clone());
        buf.windows.clear();
        for ta in si.clone().step_by(TILE) {
            let ra = ta..(ta + TILE).min(si.end);
            frames.load_f64(ra.clone(), &mut buf.left);
            for tb in sj.clone().step_by(TILE) {
                let rb = tb..(tb + TILE).min(sj.end);
                frames.load_f64(rb.clone(), &mut buf.right);
                let (ma, mb) = (ra.len(), rb.len());
                tile_dots_into(&buf.left, &buf.right, ma, mb, frames.dim, &mut buf.dots);
                self.reduce(&buf.dots, mb, ra.clone(), rb, &mut buf.windows);
            }
        }
        finish_single(&buf.windows, self.window)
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
        assert_eq!(fast.pairs[[0, 1]], Some((best.1, best.2).into()));
    }
}
