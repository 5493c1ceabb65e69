//! Bags of binary words (DBoW2, as ORB-SLAM uses them): the [`vocabulary`] tree and its
//! text format (`ORBvoc.txt`), [`train`](mod@train)ing one by hierarchical k-means, and the TF-IDF
//! [`vector`] of an image with DBoW2's L1 score; [`describe`] runs them over images.

pub mod describe;
pub mod train;
pub mod vector;
pub mod vocabulary;

pub use train::train;
pub use vector::{BowVector, bow_vector, l1_score};
pub use vocabulary::Vocabulary;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::orb::brief::{Descriptor, hamming};
    use rand::{Rng, SeedableRng};

    /// Descriptors around `centres` with a few bits flipped, `per` of each per image.
    fn images(
        centres: &[Descriptor],
        images: usize,
        per: usize,
        seed: u64,
    ) -> Vec<Vec<Descriptor>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..images)
            .map(|i| {
                (0..per * centres.len())
                    .filter(|k| (k + i) % 3 != 0 || i % 2 == 0)
                    .map(|k| {
                        let mut d = centres[k % centres.len()];
                        for _ in 0..rng.gen_range(0..6) {
                            let bit = rng.gen_range(0..256);
                            d[bit / 8] ^= 1 << (bit % 8);
                        }
                        d
                    })
                    .collect()
            })
            .collect()
    }

    fn centres(n: usize, seed: u64) -> Vec<Descriptor> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n)
            .map(|_| std::array::from_fn(|_| rng.r#gen()))
            .collect()
    }

    #[test]
    fn training_finds_the_clusters_and_weighs_words_by_idf() {
        let c = centres(9, 1);
        let data = images(&c, 6, 5, 2);
        let v = train(&data, 3, 2, 7);
        assert_eq!((v.k, v.levels), (3, 2));
        // Descriptors near one centre share a word; different centres do not.
        let word = |d: &Descriptor| v.word_of(d).0;
        for (i, a) in c.iter().enumerate() {
            for (j, b) in c.iter().enumerate() {
                assert_eq!(word(a) == word(b), i == j, "{i} {j}");
            }
        }
        // IDF: ln(N / N_i) with N_i the training images containing the word.
        for (w, &node) in v.words.iter().enumerate() {
            let n_i = data
                .iter()
                .filter(|im| im.iter().any(|d| word(d) == w))
                .count();
            let expected = if n_i > 0 {
                (6.0 / n_i as f64).ln()
            } else {
                0.0
            };
            assert!((v.nodes[node].weight - expected).abs() < 1e-12, "word {w}");
        }
        // Seeded.
        assert_eq!(v, train(&data, 3, 2, 7));
        assert!(v.words.iter().all(|&n| v.nodes[n].children.is_empty()));
        assert!(hamming(&c[0], &c[1]) > 60);
    }

    #[test]
    fn the_text_format_round_trips_and_gives_the_same_words() {
        let c = centres(20, 3);
        let data = images(&c, 8, 3, 4);
        let v = train(&data, 4, 3, 11);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("voc.txt");
        std::fs::write(&path, v.to_text()).unwrap();
        let back = Vocabulary::read(&path).unwrap();
        assert_eq!(back, v);
        // Written again: the same text.
        assert_eq!(back.to_text(), v.to_text());
        assert!(v.to_text().starts_with("4 3  0 0\n"));
        for im in &data {
            assert_eq!(bow_vector(&back, im), bow_vector(&v, im));
            for d in im {
                assert_eq!(v.word_of(d), back.word_of(d));
            }
        }
        // An image scores 1 with itself.
        let b0 = bow_vector(&v, &data[0]);
        assert!((l1_score(&b0, &b0) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_vocabulary_files_get_one_clear_line() {
        let dir = tempfile::tempdir().unwrap();
        let cases = [
            ("", "empty"),
            ("10 6 0\n", "header"),
            (
                "10 6  1 0\n0 1 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 0.5\n",
                "only L1",
            ),
            ("10 6  0 0\n0 1 1 2 3\n", ":2: expected 35 fields"),
            (
                "10 6  0 0\n5 1 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 0.5\n",
                "parent 5",
            ),
            (
                "10 6  0 0\n0 1 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 300 0.5\n",
                "300",
            ),
            (
                "10 6  0 0\n0 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23 24 25 26 27 28 29 30 31 32 0.5\n",
                "no leaf",
            ),
        ];
        for (text, expected) in cases {
            let p = dir.path().join("v.txt");
            std::fs::write(&p, text).unwrap();
            let e = Vocabulary::read(&p).unwrap_err().to_string();
            assert!(
                e.contains(expected) || (expected == "no leaf" && e.contains("found none")),
                "{text:?}: {e}"
            );
            assert_eq!(e.lines().count(), 1);
        }
    }
}
