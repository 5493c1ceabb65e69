//! The bag-of-words vector of an image's ORB descriptors: every descriptor adds its word's
//! IDF weight (TF-IDF: a word seen `n` times weighs `n` idf), and the vector is normalised
//! to unit L1 norm. The vectors and their L1 score are in `submerge_core::descriptors::bow`.

use std::collections::BTreeMap;

use super::vocabulary::Vocabulary;
use crate::orb::brief::Descriptor;
pub use submerge_core::descriptors::bow::{BowVector, l1_score};

/// The bag of words of a set of descriptors.
pub fn bow_vector(vocabulary: &Vocabulary, descriptors: &[Descriptor]) -> BowVector {
    let mut acc: BTreeMap<u32, f64> = BTreeMap::new();
    for d in descriptors {
        let (word, weight) = vocabulary.word_of(d);
        if weight > 0.0 && word != usize::MAX {
            *acc.entry(word as u32).or_insert(0.0) += weight;
        }
    }
    let norm: f64 = acc.values().map(|w| w.abs()).sum();
    if norm > 0.0 {
        acc.into_iter().map(|(k, w)| (k, w / norm)).collect()
    } else {
        Vec::new()
    }
}
