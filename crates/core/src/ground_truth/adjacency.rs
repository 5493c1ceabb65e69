//! Ground-truth adjacency `A_gt`: submaps `i` and `j` are adjacent when some frame of `i` and
//! some frame of `j` are closer than `eps_dist` (ground-truth positions, strict `<`) and
//! their ground-truth orientations differ by less than `eps_rot` (the angle of
//! `R_a^T R_b`, strict `<`). The close pairs come from the k-d tree search of
//! [`PlaceIndex`], so the cost grows with the number of close pairs, not with `N^2`.

use ndarray::Array2;
use rayon::prelude::*;

use crate::geometry::{PlaceIndex, Pose, SamePlace};
use crate::submaps::Submaps;

/// The place thresholds of the ground truth.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub struct AdjacencyParams {
    /// Largest distance (exclusive) between frames at the same place, metres (default 10).
    pub eps_dist: f64,
    /// Largest orientation difference (exclusive), degrees (default 20).
    pub eps_rot_deg: f64,
}

impl Default for AdjacencyParams {
    fn default() -> Self {
        AdjacencyParams {
            eps_dist: 10.0,
            eps_rot_deg: 20.0,
        }
    }
}

impl AdjacencyParams {
    /// Frames closer than `eps_dist` metres and `eps_rot_deg` degrees show the same place.
    pub fn new(eps_dist: f64, eps_rot_deg: f64) -> Self {
        AdjacencyParams {
            eps_dist,
            eps_rot_deg,
        }
    }

    /// Fails unless both thresholds are positive (`eps_dist`, `eps_rot`).
    pub fn validate(&self) -> crate::error::Result<()> {
        crate::error::check_positive("eps_dist", self.eps_dist)?;
        crate::error::check_positive("eps_rot", self.eps_rot_deg)
    }

    /// The thresholds as the geometry's same-place test (`eps_rot` in radians).
    pub fn place(&self) -> SamePlace {
        SamePlace {
            eps_dist: self.eps_dist,
            eps_rot: self.eps_rot_deg.to_radians(),
        }
    }

    /// True when two ground-truth poses show the same place.
    pub fn same_place(&self, a: &Pose, b: &Pose) -> bool {
        self.place().holds(a, b)
    }
}

/// `A_gt` (M x M, symmetric, diagonal true) from the ground-truth pose of every frame.
pub fn gt_adjacency(poses: &[Pose], submaps: &Submaps, params: &AdjacencyParams) -> Array2<bool> {
    let m = submaps.len();
    let mut adjacency = Array2::from_elem((m, m), false);
    for j in 0..m {
        adjacency[[j, j]] = true;
    }
    if poses.is_empty() || m < 2 {
        return adjacency;
    }
    let index = PlaceIndex::new(poses, params.place());
    let of = &submaps.of_frame;
    let chunk = 1024;
    let found: Vec<Vec<(usize, usize)>> = (0..poses.len())
        .collect::<Vec<_>>()
        .par_chunks(chunk)
        .map(|frames| {
            let mut local = std::collections::BTreeSet::new();
            for &a in frames {
                for b in index.neighbours_of(a) {
                    if b > a && of[a] != of[b] {
                        local.insert((of[a].min(of[b]), of[a].max(of[b])));
                    }
                }
            }
            local.into_iter().collect()
        })
        .collect();
    for (i, j) in found.into_iter().flatten() {
        adjacency[[i, j]] = true;
        adjacency[[j, i]] = true;
    }
    adjacency
}
