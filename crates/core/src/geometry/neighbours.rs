//! The "same place" search: poses whose positions are closer than `eps_dist` (strict) and
//! whose orientations differ by less than `eps_rot` (the angle of `R_a^T R_b`, strict). The
//! positions within `eps_dist` come from a k-d tree radius search, so the cost grows with
//! the number of close pairs, not with the product of the set sizes.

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
}
