//! The quadtree that spreads a level's corners over the image, as ORB-SLAM's extractor
//! does (Mur-Artal et al.): the region is cut into about square nodes, every node with
//! more than one corner is split in four (children first in the list, the latest split's
//! first), until there are at least as many nodes as wanted or nothing changes; when the
//! next full round would overshoot, the most crowded nodes are split one at a time. Each
//! node keeps its strongest corner (the first of equal scores).
//!
//! ORB-SLAM3 orders nodes of equal size in that last phase by their memory addresses; here
//! the later-created node goes first, which is what sequential allocation gives.

/// A corner to distribute: position relative to the region's corner, score, and anything
/// else the caller carries along.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate<T> {
    /// Column, relative to the region's left edge.
    pub x: f32,
    /// Row, relative to the region's top edge.
    pub y: f32,
    /// The corner's score (the higher, the better).
    pub response: f32,
    /// Carried along.
    pub payload: T,
}

#[derive(Debug, Clone)]
struct Node<T> {
    /// Left, right, top, bottom (integer pixel bounds, as ORB-SLAM keeps them).
    l: i32,
    r: i32,
    t: i32,
    b: i32,
    keys: Vec<Candidate<T>>,
    no_more: bool,
    /// Creation order (for the deterministic tie-break).
    serial: usize,
}

impl<T: Copy> Node<T> {
    /// The non-empty children of a split, in the order they stand at the front of the
    /// list (ORB-SLAM pushes the four to the front one after the other: the last first).
    fn children(&self, serial: &mut usize) -> Vec<Node<T>> {
        let mut group: Vec<Node<T>> = self
            .split(serial)
            .into_iter()
            .filter(|c| !c.keys.is_empty())
            .collect();
        group.reverse();
        group
    }

    fn split(&self, serial: &mut usize) -> [Node<T>; 4] {
        let half_x = ((self.r - self.l) as f32 / 2.0).ceil() as i32;
        let half_y = ((self.b - self.t) as f32 / 2.0).ceil() as i32;
        let (mx, my) = (self.l + half_x, self.t + half_y);
        let mut make = |l, r, t, b| {
            *serial += 1;
            Node {
                l,
                r,
                t,
                b,
                keys: Vec::new(),
                no_more: false,
                serial: *serial,
            }
        };
        let mut n = [
            make(self.l, mx, self.t, my),
            make(mx, self.r, self.t, my),
            make(self.l, mx, my, self.b),
            make(mx, self.r, my, self.b),
        ];
        for k in &self.keys {
            let right = k.x >= mx as f32;
            let below = k.y >= my as f32;
            n[usize::from(right) + 2 * usize::from(below)].keys.push(*k);
        }
        for c in &mut n {
            c.no_more = c.keys.len() == 1;
        }
        n
    }
}

/// Keeps about `wanted` of the corners in a `width` x `height` region, spread out (see the
/// module). The result is in the order of the final node list.
pub fn distribute<T: Copy>(
    corners: Vec<Candidate<T>>,
    width: i32,
    height: i32,
    wanted: usize,
) -> Vec<Candidate<T>> {
    if corners.is_empty() || wanted == 0 {
        return Vec::new();
    }
    let initial = ((width as f32 / height.max(1) as f32).round() as i32).max(1);
    let hx = width as f32 / initial as f32;
    let mut serial = 0;
    let mut list: Vec<Node<T>> = (0..initial)
        .map(|i| {
            serial += 1;
            Node {
                l: (hx * i as f32) as i32,
                r: (hx * (i + 1) as f32) as i32,
                t: 0,
                b: height,
                keys: Vec::new(),
                no_more: false,
                serial,
            }
        })
        .collect();
    for c in corners {
        let k = ((c.x / hx) as usize).min(list.len() - 1);
        list[k].keys.push(c);
    }
    list.retain(|n| !n.keys.is_empty());
    for n in &mut list {
        n.no_more = n.keys.len() == 1;
    }
    loop {
        let before = list.len();
        // One round: every node that can be split is, children to the front.
        // Each split's children go before everything created so far: the groups in
        // reverse order of their splits, each as [n4, n3, n2, n1], then the nodes left.
        let mut groups: Vec<Vec<Node<T>>> = Vec::new();
        let mut rest: Vec<Node<T>> = Vec::new();
        for n in list {
            if n.no_more {
                rest.push(n);
                continue;
            }
            groups.push(n.children(&mut serial));
        }
        list = groups.into_iter().rev().flatten().chain(rest).collect();
        let to_expand = list.iter().filter(|n| n.keys.len() > 1).count();
        if list.len() >= wanted || list.len() == before {
            break;
        }
        if list.len() + 3 * to_expand > wanted {
            // Split the most crowded nodes one at a time until enough.
            loop {
                let before = list.len();
                let mut order: Vec<(usize, usize)> = list
                    .iter()
                    .filter(|n| n.keys.len() > 1)
                    .map(|n| (n.keys.len(), n.serial))
                    .collect();
                order.sort_unstable();
                for &(_, s) in order.iter().rev() {
                    let Some(pos) = list.iter().position(|n| n.serial == s) else {
                        continue;
                    };
                    let parent = list.remove(pos);
                    let mut group = parent.children(&mut serial);
                    group.append(&mut list);
                    list = group;
                    if list.len() >= wanted {
                        break;
                    }
                }
                if list.len() >= wanted || list.len() == before {
                    break;
                }
            }
            break;
        }
    }
    list.into_iter()
        .map(|n| {
            let mut best = n.keys[0];
            for k in &n.keys[1..] {
                if k.response > best.response {
                    best = *k;
                }
            }
            best
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn candidates(points: &[(f32, f32, f32)]) -> Vec<Candidate<usize>> {
        points
            .iter()
            .enumerate()
            .map(|(k, &(x, y, response))| Candidate {
                x,
                y,
                response,
                payload: k,
            })
            .collect()
    }

    #[test]
    fn a_cluster_and_a_loner_give_one_each_and_the_strongest_wins() {
        // Square region 100 x 100: three corners close together top left, one alone bottom
        // right. Two wanted: one node per quadrant with corners, each keeping its best.
        let c = candidates(&[
            (10.0, 10.0, 5.0),
            (12.0, 11.0, 9.0),
            (11.0, 13.0, 9.0),
            (90.0, 90.0, 1.0),
        ]);
        let kept = distribute(c, 100, 100, 2);
        let mut ids: Vec<usize> = kept.iter().map(|k| k.payload).collect();
        ids.sort_unstable();
        // The first of the two equal scores (9.0) is kept.
        assert_eq!(ids, vec![1, 3]);
    }

    #[test]
    fn a_spread_out_grid_is_kept_whole() {
        // 8 x 6 corners 12 px apart in a 96 x 72 region: asking for all keeps all.
        let pts: Vec<(f32, f32, f32)> = (0..48)
            .map(|k| {
                (
                    (k % 8) as f32 * 12.0 + 5.0,
                    (k / 8) as f32 * 12.0 + 5.0,
                    k as f32,
                )
            })
            .collect();
        let kept = distribute(candidates(&pts), 96, 72, 48);
        assert_eq!(kept.len(), 48);
        // Asking for 10 keeps at least 10, at most 10 + 3 (a round overshoots by at most
        // three per split) ... and never more than there are.
        let kept = distribute(candidates(&pts), 96, 72, 10);
        assert!((10..=13).contains(&kept.len()), "{}", kept.len());
    }

    #[test]
    fn never_more_nodes_than_corners_and_about_as_many_as_wanted() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for case in 0..200 {
            let n = rng.gen_range(1..400);
            let (w, h) = (rng.gen_range(20..400), rng.gen_range(20..300));
            let pts: Vec<(f32, f32, f32)> = (0..n)
                .map(|_| {
                    (
                        rng.gen_range(0.0..w as f32),
                        rng.gen_range(0.0..h as f32),
                        rng.gen_range(0..50) as f32,
                    )
                })
                .collect();
            let wanted = rng.gen_range(1..300);
            let kept = distribute(candidates(&pts), w, h, wanted);
            // Distinct corners, each the best of its node, at most all of them. (Fewer
            // than wanted is possible: a round that splits nothing into more nodes ends
            // the search, as in ORB-SLAM.)
            let mut ids: Vec<usize> = kept.iter().map(|k| k.payload).collect();
            ids.sort_unstable();
            ids.dedup();
            assert_eq!(ids.len(), kept.len(), "case {case}");
            assert!(kept.len() <= n, "case {case}");
            assert!(!kept.is_empty(), "case {case}");
            // Deterministic.
            assert_eq!(kept, distribute(candidates(&pts), w, h, wanted));
        }
    }
}
