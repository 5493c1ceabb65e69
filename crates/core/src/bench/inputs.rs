//! Generated inputs for benchmarks of any size: a vehicle driving laps of a rectangular
//! loop and excursions into new territory, its trajectory cut into submaps by tracking
//! losses, and descriptors of any dimension from a random-Fourier-feature place model, so
//! that revisits look alike, appearance changes from leg to leg, and the curves are neither
//! trivial nor empty.

use std::path::{Path, PathBuf};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use crate::atomic::write_atomic_with;
use crate::error::Result;
use crate::input::npy::npy_bytes;
use crate::progress::Progress;
use crate::simulate::appearance::PlaceModel;

/// The size of a generated benchmark run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BenchSize {
    /// Tracked frames.
    pub frames: usize,
    /// Descriptor dimensions.
    pub dim: usize,
    /// Submaps.
    pub submaps: usize,
    /// Write the descriptors as float16 instead of float32.
    pub half: bool,
    /// Seed of everything random.
    pub seed: u64,
}

impl BenchSize {
    /// Fails unless the run has at least two frames in at least two submaps, and its
    /// descriptors a dimension.
    pub fn validate(&self) -> Result<()> {
        use crate::error::Error;
        if self.dim == 0 {
            return Err(Error::parameter(
                "dim",
                "expected a positive number of dimensions",
            ));
        }
        if self.submaps < 2 || self.frames < 2 {
            return Err(Error::parameter(
                "submaps",
                format!(
                    "expected at least 2 submaps of at least 2 frames, found {} and {}",
                    self.submaps, self.frames
                ),
            ));
        }
        Ok(())
    }
}

/// The files of a generated run.
#[derive(Debug, Clone)]
pub struct BenchFiles {
    /// The multimap trajectory (tum-submap).
    pub slam: PathBuf,
    /// The ground truth (TUM).
    pub gt: PathBuf,
    /// The descriptors (`.npy`, one row per frame in time order).
    pub descriptors: PathBuf,
    /// The number of frames of each submap.
    pub submap_frames: Vec<usize>,
}

impl BenchFiles {
    /// Frame pairs in different submaps: the pairs whose distances `S_vpr` needs.
    pub fn cross_pairs(&self) -> f64 {
        let n: f64 = self.submap_frames.iter().map(|&w| w as f64).sum();
        let within: f64 = self.submap_frames.iter().map(|&w| (w * w) as f64).sum();
        (n * n - within) / 2.0
    }
}

/// Metres driven between frames.
const SPACING: f64 = 1.0;
/// Seconds between frames.
const PERIOD: f64 = 0.1;
/// Seconds without tracking after each loss.
const LOST: f64 = 3.0;

/// One generated frame: time, ground-truth position and heading, lap, submap.
struct Sample {
    t: f64,
    xy: [f64; 2],
    heading: f64,
    lap: usize,
    submap: usize,
}

/// A position and heading `s` metres into leg `leg` of the drive: even legs are laps of the
/// loop (a 3:2 rectangle of perimeter `p` through the origin, laterally offset per lap),
/// odd legs excursions from the origin into new territory (out along a direction of their
/// own and back on the other side of the road), so that parts of the run are seen once.
fn pose_at(leg: usize, s: f64, p: f64, offset: f64) -> ([f64; 2], f64) {
    use std::f64::consts::{FRAC_PI_2, PI};
    if leg.is_multiple_of(2) {
        let (w, h) = (p * 0.3, p * 0.2);
        if s < w {
            ([s, -offset], 0.0)
        } else if s < w + h {
            ([w + offset, s - w], FRAC_PI_2)
        } else if s < 2.0 * w + h {
            ([w - (s - w - h), h + offset], PI)
        } else {
            ([-offset, h - (s - 2.0 * w - h)], -FRAC_PI_2)
        }
    } else {
        // Directions spread by the golden angle, all pointing away from the loop.
        let theta = PI + 0.5 + (leg / 2) as f64 * 2.399_963 % (PI - 1.0);
        let (c, d) = (theta.cos(), theta.sin());
        let half = p / 2.0;
        if s < half {
            ([s * c + 4.0 * d, s * d - 4.0 * c], theta)
        } else {
            let back = p - s;
            ([back * c - 4.0 * d, back * d + 4.0 * c], theta + PI)
        }
    }
}

fn samples(size: &BenchSize) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(size.seed);
    // Legs of one perimeter each: about four laps and four excursions, whatever the
    // number of frames.
    let offsets: Vec<f64> = (0..size.frames / 50 + 10)
        .map(|_| rng.gen_range(-2.0..2.0))
        .collect();
    // Submap lengths: uniform between half and one and a half of the mean.
    let m = size.submaps.clamp(1, size.frames.max(1));
    let driven = size.frames as f64 * SPACING + m as f64 * LOST * SPACING / PERIOD;
    let perimeter = (driven / 8.0).max(100.0);
    let raw: Vec<f64> = (0..m).map(|_| rng.gen_range(0.5..1.5)).collect();
    let total: f64 = raw.iter().sum();
    let mut ends = Vec::with_capacity(m);
    let mut acc = 0.0;
    for (k, r) in raw.iter().enumerate() {
        acc += r;
        let end = ((acc / total) * size.frames as f64).round() as usize;
        ends.push(end.max(k + 1).min(size.frames - (m - 1 - k)));
    }
    let mut out = Vec::with_capacity(size.frames);
    let (mut submap, mut t) = (0usize, 1.6e9);
    for k in 0..size.frames {
        while k >= ends[submap] {
            submap += 1;
            t += LOST;
        }
        // The vehicle drives on while tracking is lost.
        let s = k as f64 * SPACING + submap as f64 * LOST * SPACING / PERIOD;
        let leg = (s / perimeter) as usize;
        let (xy, heading) = pose_at(
            leg,
            s - leg as f64 * perimeter,
            perimeter,
            offsets[leg % offsets.len()],
        );
        out.push(Sample {
            t,
            xy,
            heading,
            lap: leg,
            submap,
        });
        t += PERIOD;
    }
    out
}

/// Writes `slam.txt`, `gt.txt` and `descriptors.npy` of a run of `size` into `dir`.
pub fn write_bench_inputs(
    dir: &Path,
    size: &BenchSize,
    progress: &dyn Progress,
) -> Result<BenchFiles> {
    size.validate()?;
    std::fs::create_dir_all(dir).map_err(|e| crate::error::Error::io(dir, "create", e))?;
    let frames = samples(size);
    let mut submap_frames = vec![0usize; frames.last().map_or(0, |s| s.submap + 1)];
    for s in &frames {
        submap_frames[s.submap] += 1;
    }
    let files = BenchFiles {
        slam: dir.join("slam.txt"),
        gt: dir.join("gt.txt"),
        descriptors: dir.join("descriptors.npy"),
        submap_frames,
    };
    write_trajectories(&files, &frames)?;
    progress.start("descriptors", frames.len() as u64);
    let result = write_descriptors(&files.descriptors, size, &frames, progress);
    progress.finish();
    result?;
    Ok(files)
}

/// The yaw `heading` as the `(qz, qw)` of its quaternion.
fn quaternion(heading: f64) -> (f64, f64) {
    ((heading / 2.0).sin(), (heading / 2.0).cos())
}

/// The ground truth (TUM) and the multimap trajectory (TUM with a submap column; each
/// submap in its own frame: positions from its first frame, at half scale).
fn write_trajectories(files: &BenchFiles, frames: &[Sample]) -> Result<()> {
    write_atomic_with(&files.gt, |w| {
        for s in frames {
            let (qz, qw) = quaternion(s.heading);
            writeln!(
                w,
                "{:.6} {:.4} {:.4} 1.5000 0 0 {qz:.9} {qw:.9}",
                s.t, s.xy[0], s.xy[1]
            )?;
        }
        Ok(())
    })?;
    write_atomic_with(&files.slam, |w| {
        let mut origin = [0.0; 2];
        for (k, s) in frames.iter().enumerate() {
            if k == 0 || frames[k - 1].submap != s.submap {
                origin = s.xy;
            }
            let (qz, qw) = quaternion(s.heading);
            writeln!(
                w,
                "{:.6} {:.4} {:.4} 0.0000 0 0 {qz:.9} {qw:.9} {}",
                s.t,
                0.5 * (s.xy[0] - origin[0]),
                0.5 * (s.xy[1] - origin[1]),
                s.submap
            )?;
        }
        Ok(())
    })
}

/// The descriptors of every frame into `path` (`.npy`, f32 or f16), made in parallel a
/// batch at a time: the place (4 m length scale, heading-dependent), a condition field
/// that differs per lap, and noise, each frame from its own seeded generator.
fn write_descriptors(
    path: &Path,
    size: &BenchSize,
    frames: &[Sample],
    progress: &dyn Progress,
) -> Result<()> {
    let place = PlaceModel::with_features(size.seed ^ 0x51ACE, size.dim, 6.0, 1.5);
    let laps = frames.iter().map(|s| s.lap).max().unwrap_or(0) + 1;
    let conditions: Vec<PlaceModel> = (0..laps)
        .map(|l| PlaceModel::with_features(size.seed ^ (0xC0D0 + l as u64), size.dim, 40.0, 1.0))
        .collect();
    let dim = size.dim;
    let (descr, elem) = if size.half { ("<f2", 2) } else { ("<f4", 4) };
    let header = npy_bytes(descr, false, &format!("({}, {dim})", frames.len()), &[]);
    const BATCH: usize = 2048;
    let row_of = |index: usize, s: &Sample| {
        let mut rng = ChaCha8Rng::seed_from_u64(size.seed ^ (index as u64) << 20);
        let mut a = vec![0.0; dim];
        let mut c = vec![0.0; dim];
        place.features(s.xy, s.heading, &mut a);
        conditions[s.lap].features(s.xy, s.heading, &mut c);
        let noise = 0.35 / (dim as f64).sqrt();
        let mut row = Vec::with_capacity(dim * elem);
        for (x, y) in a.iter().zip(&c) {
            let e: f64 = rng.sample(StandardNormal);
            let v = x + 0.6 * y + noise * e;
            if size.half {
                row.extend(half::f16::from_f64(v).to_le_bytes());
            } else {
                row.extend((v as f32).to_le_bytes());
            }
        }
        row
    };
    write_atomic_with(path, |w| {
        w.write_all(&header)?;
        for (b, batch) in frames.chunks(BATCH).enumerate() {
            let bytes: Vec<Vec<u8>> = batch
                .par_iter()
                .enumerate()
                .map(|(k, s)| row_of(b * BATCH + k, s))
                .collect();
            for row in bytes {
                w.write_all(&row)?;
            }
            progress.advance(batch.len() as u64);
        }
        Ok(())
    })
}
