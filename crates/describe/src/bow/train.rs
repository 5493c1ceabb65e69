//! Training a vocabulary as DBoW2 does: hierarchical k-means over binary descriptors (k
//! branches, L levels), seeded by k-means++ with squared Hamming distances, centres the
//! bitwise majority of their members (a bit is set when at least half of them have it),
//! iterated until no descriptor changes cluster (at most [`MAX_ITERATIONS`] rounds); then
//! every word's weight is its inverse document frequency `ln(N / N_i)` over the `N`
//! training images, `N_i` of which contain it.
//!
//! Unlike DBoW2, a node whose descriptors are all equal is not split further (DBoW2 builds
//! a chain of single children down to level L, which changes no word).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::vocabulary::{Node, Vocabulary};
use crate::orb::brief::{Descriptor, hamming};

/// Lloyd rounds per node at most.
pub const MAX_ITERATIONS: usize = 100;

/// A subtree under construction: its centre and children.
struct Tree {
    descriptor: Descriptor,
    children: Vec<Tree>,
}

/// The bitwise majority of descriptors (a bit set when at least half have it).
pub fn majority(members: &[&Descriptor]) -> Descriptor {
    let mut counts = [0usize; 256];
    for d in members {
        for (bit, c) in counts.iter_mut().enumerate() {
            *c += usize::from(d[bit / 8] >> (bit % 8) & 1);
        }
    }
    let half = members.len().div_ceil(2);
    let mut out = [0u8; 32];
    for (bit, &c) in counts.iter().enumerate() {
        if c >= half {
            out[bit / 8] |= 1 << (bit % 8);
        }
    }
    out
}

/// k-means++ seeds: the first uniformly, each next with probability proportional to the
/// squared distance to the nearest seed so far.
fn seeds(data: &[&Descriptor], k: usize, rng: &mut ChaCha8Rng) -> Vec<Descriptor> {
    let mut centres = vec![*data[rng.gen_range(0..data.len())]];
    let mut nearest: Vec<f64> = data
        .iter()
        .map(|d| f64::from(hamming(d, &centres[0])).powi(2))
        .collect();
    while centres.len() < k {
        let total: f64 = nearest.iter().sum();
        if total <= 0.0 {
            break;
        }
        let mut target = rng.gen_range(0.0..total);
        let mut pick = data.len() - 1;
        for (i, &w) in nearest.iter().enumerate() {
            if target < w {
                pick = i;
                break;
            }
            target -= w;
        }
        let c = *data[pick];
        for (n, d) in nearest.iter_mut().zip(data) {
            *n = n.min(f64::from(hamming(d, &c)).powi(2));
        }
        centres.push(c);
    }
    centres
}

/// The index of the nearest centre (the first of equals).
fn nearest(d: &Descriptor, centres: &[Descriptor]) -> usize {
    let mut best = (u32::MAX, 0);
    for (i, c) in centres.iter().enumerate() {
        let h = hamming(d, c);
        if h < best.0 {
            best = (h, i);
        }
    }
    best.1
}

fn build(data: &[&Descriptor], level: usize, levels: usize, k: usize, seed: u64) -> Vec<Tree> {
    let mut distinct: Vec<Descriptor> = data.iter().map(|d| **d).collect();
    distinct.sort_unstable();
    distinct.dedup();
    let (centres, groups): (Vec<Descriptor>, Vec<Vec<&Descriptor>>) = if distinct.len() <= k {
        // Each distinct descriptor its own cluster.
        let groups = distinct
            .iter()
            .map(|c| data.iter().copied().filter(|d| *d == c).collect())
            .collect();
        (distinct, groups)
    } else {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut centres = seeds(data, k, &mut rng);
        let mut assignment: Vec<usize> = data.iter().map(|d| nearest(d, &centres)).collect();
        for _ in 0..MAX_ITERATIONS {
            let mut groups: Vec<Vec<&Descriptor>> = vec![Vec::new(); centres.len()];
            for (d, &a) in data.iter().zip(&assignment) {
                groups[a].push(d);
            }
            centres = groups
                .iter()
                .zip(&centres)
                .map(|(g, c)| if g.is_empty() { *c } else { majority(g) })
                .collect();
            let next: Vec<usize> = data.iter().map(|d| nearest(d, &centres)).collect();
            if next == assignment {
                break;
            }
            assignment = next;
        }
        let mut groups: Vec<Vec<&Descriptor>> = vec![Vec::new(); centres.len()];
        for (d, &a) in data.iter().zip(&assignment) {
            groups[a].push(d);
        }
        let kept: Vec<(Descriptor, Vec<&Descriptor>)> = centres
            .into_iter()
            .zip(groups)
            .filter(|(_, g)| !g.is_empty())
            .collect();
        kept.into_iter().unzip()
    };
    centres
        .into_par_iter()
        .zip(groups)
        .enumerate()
        .map(|(i, (descriptor, group))| {
            let all_equal = group.iter().all(|d| **d == *group[0]);
            let children = if level + 1 < levels && !all_equal {
                build(
                    &group,
                    level + 1,
                    levels,
                    k,
                    seed.wrapping_mul(31).wrapping_add(i as u64 + 1),
                )
            } else {
                Vec::new()
            };
            Tree {
                descriptor,
                children,
            }
        })
        .collect()
}

/// Trains a vocabulary of `k` branches and `levels` levels on the descriptors of each
/// training image (seeded: the same input gives the same vocabulary), its nodes and words
/// numbered as in its text file.
pub fn train(images: &[Vec<Descriptor>], k: usize, levels: usize, seed: u64) -> Vocabulary {
    let data: Vec<&Descriptor> = images.iter().flatten().collect();
    let top = if data.is_empty() || k < 2 || levels == 0 {
        Vec::new()
    } else {
        build(&data, 0, levels, k, seed)
    };
    let mut vocabulary = Vocabulary {
        k,
        levels,
        nodes: vec![Node::root()],
        words: Vec::new(),
    };
    // Flatten breadth first.
    let mut queue: std::collections::VecDeque<(usize, Tree)> =
        top.into_iter().map(|t| (0, t)).collect();
    while let Some((parent, tree)) = queue.pop_front() {
        let id = vocabulary.nodes.len();
        vocabulary.nodes[parent].children.push(id);
        let word = tree.children.is_empty().then(|| {
            vocabulary.words.push(id);
            vocabulary.words.len() - 1
        });
        vocabulary.nodes.push(Node {
            parent,
            children: Vec::new(),
            descriptor: tree.descriptor,
            weight: 0.0,
            word,
        });
        queue.extend(tree.children.into_iter().map(|c| (id, c)));
    }
    // IDF weights from the training images themselves.
    let n = images.len() as f64;
    let mut containing = vec![0usize; vocabulary.len()];
    for image in images {
        let mut seen: Vec<usize> = image.iter().map(|d| vocabulary.word_of(d).0).collect();
        seen.sort_unstable();
        seen.dedup();
        for w in seen {
            if w != usize::MAX {
                containing[w] += 1;
            }
        }
    }
    for (w, &node) in vocabulary.words.clone().iter().enumerate() {
        vocabulary.nodes[node].weight = if containing[w] > 0 {
            (n / containing[w] as f64).ln()
        } else {
            0.0
        };
    }
    // Numbered as the text format numbers nodes and words, so that writing and reading
    // back gives the same word ids.
    vocabulary.renumbered()
}
