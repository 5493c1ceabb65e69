//! The "same place" search: poses whose positions are closer than `eps_dist` (strict) and
//! whose orientations differ by less than `eps_rot` (the angle of `R_a^T R_b`, strict). The
//! positions within `eps_dist` come from a k-d tree radius search, so the cost grows with
//! the number of close pairs, not with the product of the set sizes.
//!
//! [`RadiusIndex`] is the VPR benchmarks' rule instead: positions within a radius,
//! inclusive, decided as scikit-learn's `radius_neighbors` decides it.

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use super::pose::Pose;

/// When two poses show the same place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamePlace {
    /// Largest distance (exclusive) between the positions, in their unit.
    pub eps_dist: f64,
    /// Largest angle (exclusive) between the orientations, radians.
    pub eps_rot: f64,
}

impl SamePlace {
    /// True when `a` and `b` show the same place. (The angle is symmetric only up to
    /// rounding, so callers keep the order of their poses.)
    pub fn holds(&self, a: &Pose, b: &Pose) -> bool {
        (a.translation - b.translation).norm_squared() < self.eps_dist * self.eps_dist
            && a.rotation_angle_to(b) < self.eps_rot
    }
}

/// A k-d tree over the positions of a set of poses, answering which of them show the same
/// place as a given pose.
pub struct PlaceIndex<'a> {
    poses: &'a [Pose],
    place: SamePlace,
    /// `None` for an empty set.
    tree: Option<ImmutableKdTree<f64, 3>>,
}

impl<'a> PlaceIndex<'a> {
    /// The index of `poses` (finite positions) under the thresholds `place`.
    pub fn new(poses: &'a [Pose], place: SamePlace) -> Self {
        let points: Vec<[f64; 3]> = poses.iter().map(point).collect();
        let tree = (!points.is_empty()).then(|| {
            ImmutableKdTree::new_from_slice(&points).expect("k-d tree over finite positions")
        });
        PlaceIndex { poses, place, tree }
    }

    /// The other indexed poses `b` at the same place as indexed pose `a`
    /// (`holds(poses[a], poses[b])`), in no particular order.
    pub fn neighbours_of(&self, a: usize) -> Vec<usize> {
        let pose = &self.poses[a];
        let mut found = self.within_distance(pose);
        found.retain(|&b| b != a && self.place.holds(pose, &self.poses[b]));
        found
    }

    /// The indexed poses `d` at the same place as a pose from outside the set
    /// (`holds(poses[d], query)`: the indexed pose first), in no particular order.
    pub fn same_place_as(&self, query: &Pose) -> Vec<usize> {
        let mut found = self.within_distance(query);
        found.retain(|&d| self.place.holds(&self.poses[d], query));
        found
    }

    /// The indexed poses closer than `eps_dist` to `query` (strict), in no particular order.
    fn within_distance(&self, query: &Pose) -> Vec<usize> {
        let Some(tree) = &self.tree else {
            return Vec::new();
        };
        tree.query(&point(query))
            .within::<SquaredEuclidean<f64>>(self.place.eps_dist * self.place.eps_dist)
            .exclusive_boundaries()
            .unsorted()
            .execute()
            .into_iter()
            .map(|n| n.item as usize)
            .collect()
    }
}

/// A pose's position as the tree stores it.
fn point(p: &Pose) -> [f64; 3] {
    [p.translation.x, p.translation.y, p.translation.z]
}

/// A k-d tree over positions, answering which lie within a radius of a query position,
/// inclusive, exactly as scikit-learn's `NearestNeighbors.radius_neighbors` decides it (the
/// positives of the VPR benchmarks): the squared distance summed coordinate by coordinate
/// in double precision, `d = 0; d += (q_k - p_k)^2`, compared with `radius * radius`
/// (`within_radius`). The tree only proposes candidates (within a slightly larger radius);
/// each is decided by that rule.
pub struct RadiusIndex<'a> {
    points: &'a [[f64; 3]],
    dims: usize,
    /// `None` for an empty set.
    tree: Option<ImmutableKdTree<f64, 3>>,
}

impl<'a> RadiusIndex<'a> {
    /// The index of `points` (finite; `dims` coordinates used, the others 0).
    pub fn new(points: &'a [[f64; 3]], dims: usize) -> Self {
        let tree = (!points.is_empty()).then(|| {
            ImmutableKdTree::new_from_slice(points).expect("k-d tree over finite positions")
        });
        RadiusIndex { points, dims, tree }
    }

    /// The indexed positions within `radius` of `query` (`within_radius`), ascending.
    pub fn within(&self, query: &[f64; 3], radius: f64) -> Vec<u32> {
        let Some(tree) = &self.tree else {
            return Vec::new();
        };
        let r2 = radius * radius;
        // candidates by kiddo's own arithmetic, in a radius a little larger than the rule's
        let wider = r2 * (1.0 + 1e-9) + f64::MIN_POSITIVE;
        let mut found: Vec<u32> = tree
            .query(query)
            .within::<SquaredEuclidean<f64>>(wider)
            .unsorted()
            .execute()
            .into_iter()
            .map(|n| n.item)
            .filter(|&i| within_radius(query, &self.points[i as usize], self.dims, r2))
            .collect();
        found.sort_unstable();
        found
    }
}

/// Whether `p` lies within the radius whose square is `r2` of `q`, as scikit-learn's k-d
/// tree decides it: `d = 0; for k: t = q_k - p_k; d += t * t` in double precision, then
/// `d <= r2`.
pub fn within_radius(q: &[f64; 3], p: &[f64; 3], dims: usize, r2: f64) -> bool {
    let mut d = 0.0f64;
    for k in 0..dims {
        let t = q[k] - p[k];
        d += t * t;
    }
    d <= r2
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{UnitQuaternion, Vector3};
    use rand::{Rng, SeedableRng};

    #[test]
    fn the_tree_finds_what_a_brute_force_test_finds() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut pose = || Pose {
            translation: Vector3::new(rng.gen_range(0.0..30.0), rng.gen_range(0.0..30.0), 0.0),
            rotation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.gen_range(0.0..6.3)),
        };
        let poses: Vec<Pose> = (0..300).map(|_| pose()).collect();
        let outside: Vec<Pose> = (0..50).map(|_| pose()).collect();
        let place = SamePlace {
            eps_dist: 4.0,
            eps_rot: 0.5,
        };
        let index = PlaceIndex::new(&poses, place);
        let sorted = |mut v: Vec<usize>| {
            v.sort_unstable();
            v
        };
        for a in 0..poses.len() {
            let want: Vec<usize> = (0..poses.len())
                .filter(|&b| b != a && place.holds(&poses[a], &poses[b]))
                .collect();
            assert_eq!(sorted(index.neighbours_of(a)), want);
        }
        for q in &outside {
            let want: Vec<usize> = (0..poses.len())
                .filter(|&d| place.holds(&poses[d], q))
                .collect();
            assert_eq!(sorted(index.same_place_as(q)), want);
        }
        assert!(
            PlaceIndex::new(&[], place)
                .same_place_as(&outside[0])
                .is_empty()
        );
    }

    #[test]
    fn radius_search_is_inclusive_and_exact_at_the_boundary() {
        // (15, 20) is exactly 25 away: inside, as for scikit-learn (625 <= 625)
        let db = [
            [15.0, 20.0, 0.0],
            [15.0, 20.000001, 0.0],
            [-25.0, 0.0, 0.0],
            [0.0, 25.0 + 1e-12, 0.0],
        ];
        let index = RadiusIndex::new(&db, 2);
        assert_eq!(index.within(&[0.0, 0.0, 0.0], 25.0), vec![0, 2]);
        // 0.1 + 0.2 away in f64 is 0.30000000000000004: outside a radius of 0.3
        let db = [[0.1 + 0.2, 0.0, 0.0], [0.3, 0.0, 0.0]];
        let index = RadiusIndex::new(&db, 1);
        assert_eq!(index.within(&[0.0, 0.0, 0.0], 0.3), vec![1]);
        assert!(RadiusIndex::new(&[], 2).within(&[0.0; 3], 1.0).is_empty());
    }

    #[test]
    fn radius_search_finds_what_the_literal_rule_finds() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
        let mut p = || {
            [
                rng.gen_range(0.0..100.0f64).round(),
                rng.gen_range(0.0..100.0f64).round(),
                0.0,
            ]
        };
        let db: Vec<[f64; 3]> = (0..2000).map(|_| p()).collect();
        let queries: Vec<[f64; 3]> = (0..100).map(|_| p()).collect();
        let index = RadiusIndex::new(&db, 2);
        for q in &queries {
            // integer positions: many exactly at distance 5 (3-4-5 triangles)
            let want: Vec<u32> = (0..db.len() as u32)
                .filter(|&i| within_radius(q, &db[i as usize], 2, 25.0))
                .collect();
            assert_eq!(index.within(q, 5.0), want);
        }
    }
}
