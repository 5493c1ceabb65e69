//! `S_vpr`: the smallest descriptor distance between any frame of submap `i` and any frame of
//! submap `j`, with the frame pair that attains it.
//!
//! The `N x N` matrix of frame distances is never held in memory. Frames are ordered by
//! submap and cut into tiles of [`TILE`] rows. A task takes a band of row tiles against a
//! run of column tiles of the upper triangle; for every tile pair, matrix products in the
//! precision of the [`Screening`] (bf16 on AMX tiles, 8- or 16-bit integers multiplied
//! exactly, f32 by `matrixmultiply` over blocks of 256 dimensions summed in f64, or f64)
//! give the dot products, which are reduced at
//! once to a window of candidates for each submap pair the tiles touch: every frame pair
//! whose exact key could be the smallest, by the rigorous bound of each pair's rounding
//! ([`super::screening`]). Tasks run in parallel and their windows are merged in task
//! order. Every candidate is then measured exactly with [`Metric::distance`], and the
//! smallest distance (earliest frame pair on ties) is `S_vpr`, so the result depends
//! neither on the number of threads nor on the precision of the products. A submap pair
//! with more than `MAX_CANDIDATES` candidates is screened again at the next precision
//! ([`Kernel::next`]: int16 after int8, f32 after bf16 and int16, then f64) first; where
//! more than half of the submap pairs overflow, the whole screening is done again at the
//! next precision instead (one pass over the tiles instead of one per pair).
//!
//! Under the cosine metric an all-zero descriptor (a blank image) is at distance exactly 1
//! from every frame: such pairs need no measuring, and each submap pair keeps only the
//! earliest of them, so that a blank submap does not make all its pairs candidates.
//!
//! Each worker thread allocates its tile buffers once per call and reuses them from task
//! to task ([`crate::scratch`]), so the memory does not grow with the number of tasks.

use std::borrow::Cow;
use std::ops::Range;

use ndarray::Array2;
use rayon::prelude::*;

use super::screening::{Kernel, KeyBound, RowBound, Screening};
use super::tiles::{ScreenTiles, row_bounds};
use super::window::{
    Candidate, Finished, Found, TaskWindows, Window, ZERO_DISTANCE, finish_single,
    merge_in_task_order, order,
};
use crate::descriptors::tiles::{TileLoader, unit_scale};
use crate::descriptors::{DenseMatrix, DescriptorMatrix, Metric};
use crate::error::{Error, Result};
use crate::kernels::integer::IntRows;
use crate::progress::ScreeningStats;
use crate::progress::{Progress, check_cancelled};
use crate::scratch::PerWorker;
use crate::shards::Shard;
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

/// The most candidates a submap pair keeps from bf16 or f32 products; beyond it (many frame
/// pairs within the rounding bound of each other, as with near-duplicate frames in high
/// dimensions), the pair is screened again at the next precision, whose window is about
/// 6e4 (f32 after bf16) or 5e8 (f64 after f32) times narrower. Bounds the memory of the
/// candidates.
const MAX_CANDIDATES: usize = 128;

/// Computes `S_vpr` for the frames of `submaps`; frame `f` has descriptor row `rows[f]`.
///
/// The matrix products screen the frame pairs; every pair whose exact key could be a
/// submap pair's smallest, by its rigorous rounding bound, is then measured exactly with
/// [`Metric::distance`], and the smallest exact distance (earliest frame pair on ties) is
/// taken. The result is therefore the minimum of [`Metric::distance`] over all frame pairs,
/// whatever the [`Screening`] precision (`auto` here).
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
    let input = (descriptors, rows, submaps, metric, screening);
    let d = match descriptors {
        DescriptorMatrix::Bow(b) => super::bow::bow_distances(b.vectors(), rows, submaps, progress),
        DescriptorMatrix::Dense(_) => {
            let minima = dense_minima(input, None, progress)?;
            VprDistances::from_minima(submaps.len(), minima)
        }
    };
    check_cancelled(progress).map(|()| d)
}

/// [`vpr_distances_with`] over the tasks of one `shard` of the screening: the exact
/// smallest distance (and its frame pair) of every submap pair those tasks touch. The
/// minimum of the shards' minima (earliest frame pair on ties) is [`vpr_distances_with`]'s
/// result, whatever the number of shards ([`PartialDistances::merge`]). Bags of words are
/// computed whole by shard 0.
pub fn vpr_distances_part(
    descriptors: &DescriptorMatrix,
    rows: &[usize],
    submaps: &Submaps,
    metric: Metric,
    screening: Screening,
    shard: Shard,
    progress: &dyn Progress,
) -> Result<PartialDistances> {
    let input = (descriptors, rows, submaps, metric, screening);
    let minima = match descriptors {
        DescriptorMatrix::Bow(_) if shard.index > 0 => Vec::new(),
        DescriptorMatrix::Bow(b) => {
            let d = super::bow::bow_distances(b.vectors(), rows, submaps, progress);
            d.minima()
        }
        DescriptorMatrix::Dense(_) => dense_minima(input, Some(shard), progress)?,
    };
    check_cancelled(progress)?;
    Ok(PartialDistances {
        submaps: submaps.len(),
        minima,
    })
}

/// What `S_vpr` is computed from: descriptors, the row of each frame, the submaps, the
/// metric and the screening.
type VprInput<'a> = (
    &'a DescriptorMatrix,
    &'a [usize],
    &'a Submaps,
    Metric,
    Screening,
);

/// The exact minima of the submap pairs touched by the screening's tasks of `shard` (all
/// of them: `None`), dense descriptors.
fn dense_minima(
    (descriptors, rows, submaps, metric, screening): VprInput,
    shard: Option<Shard>,
    progress: &dyn Progress,
) -> Result<Vec<Minimum>> {
    assert_eq!(
        rows.len(),
        submaps.frame_count(),
        "one descriptor row per frame"
    );
    let DescriptorMatrix::Dense(descriptors) = descriptors else {
        unreachable!("dense descriptors")
    };
    if descriptors.dim() == 0 {
        return Err(Error::Invalid("descriptors have 0 dimensions".to_string()));
    }
    let squared = descriptors.row_squared_norms();
    if let Some(p) = squared.iter().position(|x| !x.is_finite()) {
        return Err(Error::format(
            format!("descriptor row {p}"),
            "its squared norm overflows a double (values beyond about 1e154): scale the descriptors",
        ));
    }
    // (A subnormal squared norm has lost its precision: the unit row would not be unit.)
    if let Some(p) = squared
        .iter()
        .position(|&x| x > 0.0 && x < f64::MIN_POSITIVE)
    {
        return Err(Error::format(
            format!("descriptor row {p}"),
            "its squared norm underflows a double (all values below about 1e-154): scale the descriptors",
        ));
    }
    let mut frames = Frames::new(descriptors, squared, rows, submaps, metric, screening);
    let (first, mut crowded) = (frames.kernel, 0);
    let windows = loop {
        let windows = screen(&Reduction::new(&frames, frames.kernel), shard, progress);
        check_cancelled(progress)?;
        // Most submap pairs crowded (rows that a coarse kernel cannot tell apart): one
        // screening of all of them at the next precision costs less than one per pair.
        let over = windows.iter().filter(|w| w.overflowed()).count();
        let touched = windows.iter().filter(|w| w.touched()).count();
        match frames.kernel.next() {
            Some(next) if next != Kernel::F64 && 2 * over > touched => {
                crowded += over;
                frames.bounds = frames.bounds_of(0..frames.sub_at.len(), next);
                frames.kernel = next;
            }
            _ => break windows,
        }
    };
    let ctx = Reduction::new(&frames, frames.kernel);
    let refine_start = std::time::Instant::now();
    let (minima, mut stats) = refine(&ctx, windows, submaps.len(), shard.is_some());
    stats.kernel = first.name().to_string();
    stats.rescreened += crowded;
    progress.timed(
        &format!(
            "exact distances of {} candidate pairs ({} submap pairs screened again)",
            stats.candidates, stats.rescreened
        ),
        refine_start.elapsed().as_secs_f64(),
    );
    progress.screened(&stats);
    Ok(minima)
}

/// The smallest distance of submaps `i < j` and the frames that attain it:
/// `(i, j, distance, frame of i, frame of j)`.
pub type Minimum = (u32, u32, f64, u64, u64);

impl VprDistances {
    /// `S_vpr` of `m` submaps from the minimum of every pair `i < j`.
    fn from_minima(m: usize, minima: Vec<Minimum>) -> VprDistances {
        let mut distances = Array2::zeros((m, m));
        for &(i, j, d, _, _) in &minima {
            distances[[i as usize, j as usize]] = d;
            distances[[j as usize, i as usize]] = d;
        }
        let pairs = symmetric_pairs(
            m,
            minima
                .into_iter()
                .map(|(i, j, _, a, b)| ((i as usize, j as usize), (a as usize, b as usize).into())),
        );
        VprDistances { distances, pairs }
    }

    /// The minimum of every pair `i < j`, ascending.
    fn minima(&self) -> Vec<Minimum> {
        let m = self.distances.nrows();
        (0..m)
            .flat_map(|i| (i + 1..m).map(move |j| (i, j)))
            .filter_map(|(i, j)| {
                let p = self.pairs[[i, j]]?;
                let d = self.distances[[i, j]];
                Some((i as u32, j as u32, d, p.first as u64, p.second as u64))
            })
            .collect()
    }
}

/// The minima of the submap pairs one shard of `S_vpr` touched ([`vpr_distances_part`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PartialDistances {
    /// The number of submaps.
    pub submaps: usize,
    /// The minimum of each submap pair touched, ascending by pair.
    pub minima: Vec<Minimum>,
}

impl PartialDistances {
    /// The minima of `self` and `other` (the smaller distance, the earlier frame pair on
    /// ties: the order of one process).
    pub fn merge(self, other: PartialDistances) -> PartialDistances {
        let mut all = self.minima;
        all.extend(other.minima);
        all.sort_by(|a, b| {
            (a.0, a.1)
                .cmp(&(b.0, b.1))
                .then(a.2.total_cmp(&b.2))
                .then((a.3, a.4).cmp(&(b.3, b.4)))
        });
        all.dedup_by(|later, first| (later.0, later.1) == (first.0, first.1));
        PartialDistances {
            submaps: self.submaps.max(other.submaps),
            minima: all,
        }
    }

    /// `S_vpr` once every submap pair has its minimum; an error names a pair without one.
    pub fn into_distances(self) -> Result<VprDistances> {
        let m = self.submaps;
        let expected = m * m.saturating_sub(1) / 2;
        let fits = |&(i, j, ..): &Minimum| i < j && (j as usize) < m;
        if !self.minima.iter().all(fits) {
            return Err(Error::Mismatch(format!(
                "the partials of S_vpr name submap pairs beyond the run's {m} submaps"
            )));
        }
        if self.minima.len() != expected {
            return Err(Error::Mismatch(format!(
                "the partials of S_vpr hold {} of the {expected} submap pairs: merge every shard",
                self.minima.len()
            )));
        }
        Ok(VprDistances::from_minima(m, self.minima))
    }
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
    /// The kernel of the screening.
    kernel: Kernel,
    /// The bound of each position's row in the precision of `kernel`.
    bounds: Vec<RowBound>,
}

impl<'a> Frames<'a> {
    fn new(
        descriptors: &'a DenseMatrix,
        squared: Vec<f64>,
        rows: &'a [usize],
        submaps: &'a Submaps,
        metric: Metric,
        screening: Screening,
    ) -> Self {
        let frame_at = &submaps.order;
        let sub_at: Vec<usize> = frame_at.iter().map(|&f| submaps.of_frame[f]).collect();
        let norms: Vec<f64> = frame_at.iter().map(|&f| squared[rows[f]].sqrt()).collect();
        let mut span = vec![0..0; submaps.len()];
        for (p, &s) in sub_at.iter().enumerate() {
            if span[s].is_empty() {
                span[s] = p..p + 1;
            } else {
                span[s].end = p + 1;
            }
        }
        let max_squared = norms.iter().fold(0.0f64, |a, &b| a.max(b * b));
        let mut frames = Frames {
            descriptors,
            loader: TileLoader::new(descriptors),
            rows,
            frame_at,
            sub_at,
            span,
            norms,
            squared,
            max_squared,
            metric,
            dim: descriptors.dim(),
            kernel: kernel_for(screening, metric, max_squared),
            bounds: Vec::new(),
        };
        frames.bounds = frames.bounds_of(0..frames.sub_at.len(), frames.kernel);
        frames
    }

    /// The bounds of the rows at positions `range` screened by `kernel`.
    fn bounds_of(&self, range: Range<usize>, kernel: Kernel) -> Vec<RowBound> {
        const CHUNK: usize = 1024;
        let starts: Vec<usize> = range.clone().step_by(CHUNK).collect();
        let chunks: Vec<Vec<RowBound>> = starts
            .par_iter()
            .map(|&p| {
                let r = p..(p + CHUNK).min(range.end);
                let rows = self
                    .scaled(r.clone())
                    .zip(r)
                    .map(|((row, s), p)| (row, s, s * self.norms[p]));
                row_bounds(self.descriptors, rows, kernel)
            })
            .collect();
        chunks.concat()
    }

    /// Whether tile pair `(a, b)` holds a pair of frames that counts (`sub(row) < sub(col)`;
    /// tile pairs that hold none are skipped).
    fn useful(&self, a: usize, b: usize) -> bool {
        let n = self.sub_at.len();
        let (ra, rb) = (tile_range(a, n), tile_range(b, n));
        self.sub_at[ra.start] < self.sub_at[rb.end - 1]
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

    /// Loads the rows at positions `range` as the band of `tiles`.
    fn load_left(&self, range: Range<usize>, tiles: &mut ScreenTiles) {
        tiles.load_left(&self.loader, self.scaled(range.clone()), range.len());
    }

    /// Loads the rows at positions `range` as the column tile of `tiles`.
    fn load_right(&self, range: Range<usize>, tiles: &mut ScreenTiles) {
        tiles.load_right(&self.loader, self.scaled(range.clone()), range.len());
    }

    /// Of the candidates `list` of a bf16 screening, those that f32 dot products of their
    /// stored rows cannot rule out (`zero`: the pair has a pair at exactly
    /// [`ZERO_DISTANCE`]), with the same argument as the screening's windows; `None` for
    /// f64 rows, which f32 would round, and where an f32 dot product overflows (cosine
    /// rows are stored unscaled). The stored rows are exact in f32, so a finite f32 dot
    /// product errs only by its accumulation (γ of [`Kernel::F32`]) and, scaled to unit
    /// rows, by what underflowed.
    fn narrowed(
        &self,
        list: &[Candidate],
        zero: bool,
        buf: &mut (Vec<f32>, Vec<f32>),
    ) -> Option<Vec<Candidate>> {
        let bound = KeyBound::new(Kernel::F32, self.metric, self.dim, self.max_squared);
        let mut best = if zero { ZERO_DISTANCE } else { f64::INFINITY };
        let mut keyed = Vec::with_capacity(list.len());
        for &(_, fa, fb) in list {
            let (ra, rb) = (self.rows[fa], self.rows[fb]);
            let dot = self.descriptors.stored_dot_f32(ra, rb, buf)?;
            if !dot.is_finite() {
                return None;
            }
            let (a2, b2) = (self.squared[ra], self.squared[rb]);
            let (sa, sb) = (
                unit_scale(self.metric, a2.sqrt()),
                unit_scale(self.metric, b2.sqrt()),
            );
            let key = screening_key(self.metric, dot * sa * sb, a2, b2);
            let rounded = |n: f64| RowBound::rounded(n, 0.0, self.dim);
            let underflow = 2.0 * self.dim as f64 * 2f64.powi(-147) * sa * sb;
            let e = bound.error(&rounded(sa * a2.sqrt()), &rounded(sb * b2.sqrt())) + underflow;
            best = best.min(key + e);
            keyed.push((key - e, fa, fb));
        }
        keyed.retain(|c| c.0 <= best);
        Some(keyed)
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

/// The kernel of `screening` for rows of the metric: f64 where the products of Euclidean
/// rows could overflow single precision (every product and sum is at most `max |a|^2`,
/// which must stay well below f32's 3.4e38; bf16 has the same range). Cosine rows are unit.
pub(crate) fn kernel_for(screening: Screening, metric: Metric, max_squared: f64) -> Kernel {
    let kernel = screening.kernel();
    let overflows = metric == Metric::Euclidean && max_squared > 1e30;
    if overflows { Kernel::F64 } else { kernel }
}

/// The screening: every task's windows (of `shard`'s tasks only, if given), merged in task
/// order into one window per submap pair (`i * m + j`, `i < j`).
fn screen(ctx: &Reduction, shard: Option<Shard>, progress: &dyn Progress) -> Vec<Window> {
    let frames = ctx.frames;
    let (n, dim, m) = (frames.sub_at.len(), frames.dim, frames.span.len());
    let useful = |a: usize, b: usize| frames.useful(a, b);
    let (mut tasks, mut tile_pairs) = plan_tasks(frames);
    if let Some(shard) = shard {
        let weights: Vec<u64> = tasks.iter().map(|t| task_tile_pairs(frames, t)).collect();
        let mine = shard.part_by_weight(&weights);
        tile_pairs = weights[mine.clone()].iter().sum();
        tasks = tasks[mine].to_vec();
    }
    let store = ColumnStore::new(frames, ctx.kernel, &tasks);
    progress.start("S_vpr", tile_pairs);
    let workers: PerWorker<Worker> = PerWorker::new();
    tasks
        .par_iter()
        .enumerate()
        .for_each(|(task, (band, columns))| {
            let make = || Worker::new(ctx.kernel);
            workers.with(make, |w| {
                w.windows.clear();
                let first = tile_range(band.start, n).start;
                let rows = first..tile_range(band.end - 1, n).end;
                if w.band.as_ref() != Some(&rows) {
                    frames.load_left(rows.clone(), &mut w.tiles);
                    w.band = Some(rows);
                }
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
                    let dots = match store.tile(b) {
                        Some(kept) => w.tiles.products_with(kept, ra.len(), rb.len()),
                        None => {
                            frames.load_right(rb.clone(), &mut w.tiles);
                            w.tiles.products(ra.len(), rb.len(), dim)
                        }
                    };
                    let bounds = (&frames.bounds[ra.clone()], &frames.bounds[rb.clone()]);
                    ctx.reduce(dots, rb.len(), (ra, rb), bounds, &mut w.windows);
                    progress.advance(count as u64);
                }
                w.found.keep(task, &w.windows);
            });
        });
    progress.finish();
    let found: Vec<Found> = workers.into_values().into_iter().map(|w| w.found).collect();
    merge_in_task_order(&found, m, ctx.limit)
}

/// A task of the screening: a band of row tiles and a run of column tiles.
type Task = (Range<usize>, Range<usize>);

/// The most bytes of quantised column tiles kept for a whole screening.
const STORE_BYTES: usize = 160 << 20;

/// Column tiles of an integer screening quantised once and kept for all its tasks (each
/// column tile is otherwise quantised again for every band above it): the last tiles,
/// which most bands use, as many as [`STORE_BYTES`] hold. Empty for the other kernels.
struct ColumnStore {
    first: usize,
    tiles: Vec<IntRows>,
}

impl ColumnStore {
    /// The kept tiles of `kernel` for `tasks` (from the first column tile they use).
    fn new(frames: &Frames, kernel: Kernel, tasks: &[Task]) -> Self {
        let n = frames.sub_at.len();
        let count = n.div_ceil(TILE);
        let Some((bits, _)) = kernel.integer() else {
            return ColumnStore {
                first: count,
                tiles: Vec::new(),
            };
        };
        let tile_bytes = TILE * bits.steps(frames.dim) * 4;
        let used = tasks.iter().map(|t| t.1.start).min().unwrap_or(count);
        let first = used.max(count.saturating_sub(STORE_BYTES / tile_bytes));
        let tiles = (first..count)
            .into_par_iter()
            .map(|t| {
                let rows = frames.scaled(tile_range(t, n));
                ScreenTiles::quantised_column(&frames.loader, kernel, rows, tile_range(t, n).len())
            })
            .collect();
        ColumnStore { first, tiles }
    }

    /// Column tile `t`, when it is kept.
    fn tile(&self, t: usize) -> Option<&IntRows> {
        t.checked_sub(self.first).and_then(|k| self.tiles.get(k))
    }
}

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

/// The useful tile pairs of `task`.
fn task_tile_pairs(frames: &Frames, (band, columns): &Task) -> u64 {
    let pairs = band
        .clone()
        .flat_map(|a| columns.clone().map(move |b| (a, b)))
        .filter(|&(a, b)| a <= b && frames.useful(a, b));
    pairs.count() as u64
}

/// What a worker of the screening keeps from task to task: its tiles, the positions of
/// the band they hold (a worker's consecutive tasks often share it), the windows of the
/// current task, and the windows of all its tasks.
struct Worker {
    tiles: ScreenTiles,
    band: Option<Range<usize>>,
    windows: TaskWindows,
    found: Found,
}

impl Worker {
    fn new(kernel: Kernel) -> Self {
        Worker {
            tiles: ScreenTiles::new(kernel),
            band: None,
            windows: TaskWindows::default(),
            found: Found::default(),
        }
    }
}

/// Buffers of the exact measurement of one worker: two descriptors, and the tiles of a
/// screening again (one set per kernel, made when first needed).
#[derive(Default)]
struct Refine {
    a: Vec<f64>,
    b: Vec<f64>,
    /// Two stored rows in f32 (f16 files), for [`Frames::narrowed`].
    rows32: (Vec<f32>, Vec<f32>),
    tiles: Vec<ScreenTiles>,
    windows: TaskWindows,
}

impl Refine {
    /// The tiles of `kernel`.
    fn tiles(&mut self, kernel: Kernel) -> &mut ScreenTiles {
        let k = match self.tiles.iter().position(|t| t.kernel() == kernel) {
            Some(k) => k,
            None => {
                self.tiles.push(ScreenTiles::new(kernel));
                self.tiles.len() - 1
            }
        };
        &mut self.tiles[k]
    }
}

/// The exact minimum of one submap pair, its candidates kept by the screening and of them
/// measured exactly, and the kernel it was last screened again with (`None` when it was
/// not).
type PairResult = (Candidate, (usize, usize), Option<Kernel>);

/// The exact minima of the screened windows (`m` submaps; only of the windows that hold
/// a frame pair when `touched`, a shard's), with what the screening found.
fn refine(
    ctx: &Reduction,
    windows: Vec<Window>,
    m: usize,
    touched: bool,
) -> (Vec<Minimum>, ScreeningStats) {
    let frames = ctx.frames;
    let finished: Vec<Finished> = windows.into_iter().map(|w| w.finish()).collect();
    let seen =
        |f: &Finished| f.zero.is_some() || f.candidates.as_ref().is_none_or(|c| !c.is_empty());
    let upper: Vec<(usize, usize)> = (0..m)
        .flat_map(|i| (i + 1..m).map(move |j| (i, j)))
        .filter(|&(i, j)| !touched || seen(&finished[i * m + j]))
        .collect();
    let workers: PerWorker<Refine> = PerWorker::new();
    let exact: Vec<PairResult> = upper
        .par_iter()
        .map(|&(i, j)| {
            workers.with(Refine::default, |buf| {
                let (done, again) = ctx.settle((i, j), &finished[i * m + j], buf);
                let kept = done.candidates.as_deref().unwrap_or_default();
                let coarse = again.unwrap_or(ctx.kernel).is_coarse();
                let narrowed = (coarse && kept.len() > 1)
                    .then(|| frames.narrowed(kept, done.zero.is_some(), &mut buf.rows32))
                    .flatten();
                let list = narrowed.as_deref().unwrap_or(kept);
                buf.a.resize(frames.dim, 0.0);
                buf.b.resize(frames.dim, 0.0);
                let best = list
                    .iter()
                    .map(|&(_, fa, fb)| (frames.exact(fa, fb, &mut buf.a, &mut buf.b), fa, fb))
                    .chain(done.zero.map(|(fa, fb)| (ZERO_DISTANCE, fa, fb)))
                    .min_by(order)
                    .expect("every submap pair has frames");
                (best, (kept.len(), list.len()), again)
            })
        })
        .collect();
    drop(workers);
    let stats = ScreeningStats {
        kernel: ctx.kernel.name().to_string(),
        submap_pairs: upper.len(),
        screened: exact.iter().map(|e| e.1.0).sum(),
        candidates: exact.iter().map(|e| e.1.1).sum(),
        max_candidates: exact.iter().map(|e| e.1.1).max().unwrap_or(0),
        rescreened: exact.iter().filter(|e| e.2.is_some()).count(),
        rescreened_f64: exact.iter().filter(|e| e.2 == Some(Kernel::F64)).count(),
    };
    let minima = upper.iter().zip(&exact);
    let minima =
        minima.map(|(&(i, j), &((d, fa, fb), _, _))| (i as u32, j as u32, d, fa as u64, fb as u64));
    (minima.collect(), stats)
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

/// Bytes of single-precision rows per band of row tiles (a band is reused against every
/// column tile of its tasks, so larger bands load the column tiles less often).
const BAND_BYTES: usize = 16 << 20;

/// Column tiles per task.
const COLUMN_TILES: usize = 8;

/// What the reduction of a tile of products to submap-pair minima needs to know.
#[derive(Clone, Copy)]
struct Reduction<'a> {
    frames: &'a Frames<'a>,
    kernel: Kernel,
    /// The bound on each key's error.
    bound: KeyBound,
    /// The most candidates per submap pair (see [`Window`]).
    limit: usize,
}

impl<'a> Reduction<'a> {
    /// The reduction of products by `kernel`.
    fn new(frames: &'a Frames<'a>, kernel: Kernel) -> Self {
        Reduction {
            frames,
            kernel,
            bound: KeyBound::new(kernel, frames.metric, frames.dim, frames.max_squared),
            limit: match kernel {
                Kernel::F64 => usize::MAX,
                _ => MAX_CANDIDATES,
            },
        }
    }

    /// Reduces the products of rows `ra` and columns `rb` (`dots[r * ld + c]`; `bounds` the
    /// rows' and columns' [`RowBound`]s) into the candidate windows of the submap pairs
    /// they touch.
    fn reduce(
        &self,
        dots: &[f64],
        ld: usize,
        (ra, rb): (Range<usize>, Range<usize>),
        (bound_a, bound_b): (&[RowBound], &[RowBound]),
        windows: &mut TaskWindows,
    ) {
        let frames = self.frames;
        let sub_at = &frames.sub_at;
        // The largest column terms of the bound: a cheap first test of every entry.
        let max_b = bound_b.iter().fold(RowBound::default(), |m, b| RowBound {
            residual: m.residual.max(b.residual),
            norm: m.norm.max(b.norm),
            exact_norm: m.exact_norm.max(b.exact_norm),
        });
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
            let br = &bound_a[r];
            let row_error = self.bound.error(br, &max_b);
            let nr = frames.norms[pr];
            for &(c0, c1, _, k) in &runs[first..] {
                let w = windows.window(k);
                for (c, &dot) in row[c0..c1].iter().enumerate() {
                    let pc = rb.start + c0 + c;
                    let nc = frames.norms[pc];
                    let key = screening_key(frames.metric, dot, nr * nr, nc * nc);
                    if key - row_error > w.best() {
                        continue;
                    }
                    let (fr, fc) = (frames.frame_at[pr], frames.frame_at[pc]);
                    if frames.zero_pair(pr, pc) {
                        w.push_zero((fr, fc));
                    } else {
                        let e = self.bound.error(br, &bound_b[c0 + c]);
                        w.push((key - e, fr, fc), key + e, self.limit);
                    }
                }
            }
        }
    }

    /// The finished window of submaps `i` and `j` (`done` from the screening), screened
    /// again at the next precisions while it overflows, and the kernel it was last
    /// screened with when it was screened again.
    fn settle<'f>(
        &self,
        (i, j): (usize, usize),
        done: &'f Finished,
        buf: &mut Refine,
    ) -> (Cow<'f, Finished>, Option<Kernel>) {
        let (mut done, mut kernel) = (Cow::Borrowed(done), None);
        while done.candidates.is_none() {
            let next = kernel.unwrap_or(self.kernel).next();
            let next = next.expect("f64 windows never overflow");
            done = Cow::Owned(Reduction::new(self.frames, next).rescreen(i, j, buf));
            kernel = Some(next);
        }
        (done, kernel)
    }

    /// The window of submaps `i` and `j` from every one of their frame pairs, screened
    /// with this reduction's kernel in the buffers of `buf`.
    fn rescreen(&self, i: usize, j: usize, buf: &mut Refine) -> Finished {
        let frames = self.frames;
        let (si, sj) = (frames.span[i].clone(), frames.span[j].clone());
        let (bi, bj) = (
            frames.bounds_of(si.clone(), self.kernel),
            frames.bounds_of(sj.clone(), self.kernel),
        );
        buf.windows.clear();
        let mut windows = std::mem::take(&mut buf.windows);
        let tiles = buf.tiles(self.kernel);
        for ta in si.clone().step_by(TILE) {
            let ra = ta..(ta + TILE).min(si.end);
            frames.load_left(ra.clone(), tiles);
            for tb in sj.clone().step_by(TILE) {
                let rb = tb..(tb + TILE).min(sj.end);
                frames.load_right(rb.clone(), tiles);
                let dots = tiles.products(ra.len(), rb.len(), frames.dim);
                let bounds = (
                    &bi[ra.start - si.start..ra.end - si.start],
                    &bj[rb.start - sj.start..rb.end - sj.start],
                );
                self.reduce(dots, rb.len(), (ra.clone(), rb), bounds, &mut windows);
            }
        }
        let done = finish_single(&windows);
        buf.windows = windows;
        done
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
        // (f32 named: `auto` may measure its way to int16, whose crowded pair goes through
        // f32 first and is counted twice)
        let (cosine, f32) = (Metric::Cosine, Screening::F32);
        let fast = vpr_distances_with(&matrix, &order, &submaps, cosine, f32, &steps).unwrap();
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
