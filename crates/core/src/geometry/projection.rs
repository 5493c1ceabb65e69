//! Principal spreads of a point set and its projections onto a plane: the plane of the two
//! principal axes of largest spread (PCA), or the two coordinate axes of largest extent.

use nalgebra::{Matrix3, Vector3};

/// The mean of points and the sum of the outer products of their offsets from it.
fn scatter(points: &[Vector3<f64>]) -> (Vector3<f64>, Matrix3<f64>) {
    let n = points.len().max(1) as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let sum = points.iter().fold(Matrix3::zeros(), |a, p| {
        let d = p - mean;
        a + d * d.transpose()
    });
    (mean, sum)
}

/// The principal spreads (standard deviations along the principal axes, descending).
pub fn principal_spreads(points: &[Vector3<f64>]) -> [f64; 3] {
    let (_, sum) = scatter(points);
    let cov = sum / points.len().max(1) as f64;
    let mut e: Vec<f64> = cov
        .symmetric_eigenvalues()
        .iter()
        .map(|v| v.max(0.0).sqrt())
        .collect();
    e.sort_by(|a, b| b.total_cmp(a));
    [e[0], e[1], e[2]]
}

/// The points projected onto the plane of their two principal axes of largest spread,
/// as coordinates along those axes from the mean (so that KITTI's x-z ground plane is
/// found as well as a y-up or z-up one).
pub fn principal_plane(points: &[Vector3<f64>]) -> Vec<[f64; 2]> {
    let (mean, sum) = scatter(points);
    let eig = sum.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let e1 = eig.eigenvectors.column(order[0]).into_owned();
    let e2 = eig.eigenvectors.column(order[1]).into_owned();
    points
        .iter()
        .map(|p| {
            let d = p - mean;
            [d.dot(&e1), d.dot(&e2)]
        })
        .collect()
}

/// The points projected onto the two coordinate axes of largest extent, in axis order,
/// unrotated: a z-up world in x-y, KITTI's y-down camera world in x-z.
pub fn axis_plane(points: &[Vector3<f64>]) -> Vec<[f64; 2]> {
    let extent = |k: usize| {
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p[k]), b.max(p[k]))
            });
        hi - lo
    };
    let up = (0..3)
        .min_by(|&a, &b| extent(a).total_cmp(&extent(b)))
        .unwrap_or(2);
    let (u, v) = match up {
        0 => (1, 2),
        1 => (0, 2),
        _ => (0, 1),
    };
    points.iter().map(|p| [p[u], p[v]]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spreads_and_planes_of_a_flat_rectangle() {
        // A 4 x 2 grid in the x-z plane (y constant): spreads along x, z, then none.
        let points: Vec<Vector3<f64>> = (0..5)
            .flat_map(|i| (0..3).map(move |k| Vector3::new(i as f64, 7.0, k as f64)))
            .collect();
        let s = principal_spreads(&points);
        assert!((s[0] - 2f64.sqrt()).abs() < 1e-12 && s[2] < 1e-7, "{s:?}");
        assert!((s[1] - (2.0f64 / 3.0).sqrt()).abs() < 1e-12, "{s:?}");
        assert_eq!(axis_plane(&points)[4], [1.0, 1.0]);
        // The principal plane keeps every distance between the points.
        let xy = principal_plane(&points);
        for (a, b) in [(0, 14), (3, 8), (5, 6)] {
            let d2 = (xy[a][0] - xy[b][0]).powi(2) + (xy[a][1] - xy[b][1]).powi(2);
            assert!((d2.sqrt() - (points[a] - points[b]).norm()).abs() < 1e-12);
        }
    }
}
