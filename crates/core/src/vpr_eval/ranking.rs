//! Each query's best database images, in the two orders `vpr-eval` reports: the
//! benchmark's and single mode's (higher similarity first, then the lower database index,
//! as faiss' flat index and NumPy's argmax give them) and the tutorial's Recall@K order
//! (then the higher index, as a stable ascending sort read from its end). Similarities
//! compare as numbers (`-0.0 == 0.0`), as NumPy compares them.

/// Which of two database images of equal similarity ranks first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ties {
    /// The lower index (the benchmark's order).
    LowerIndex,
    /// The higher index (the tutorial's Recall@K).
    HigherIndex,
}

/// A candidate: (similarity, database index).
pub type Candidate = (f64, u32);

/// Whether `a` ranks before `b`.
#[inline]
pub fn before(a: Candidate, b: Candidate, ties: Ties) -> bool {
    a.0 > b.0
        || (a.0 == b.0
            && match ties {
                Ties::LowerIndex => a.1 < b.1,
                Ties::HigherIndex => a.1 > b.1,
            })
}

/// The best `k` candidates of one query under one order, best first.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Best {
    items: Vec<Candidate>,
}

impl Best {
    /// Room for `k` candidates (and the one that is pushed out).
    pub fn with_capacity(k: usize) -> Self {
        Best {
            items: Vec::with_capacity(k + 1),
        }
    }

    /// The candidates, best first.
    pub fn items(&self) -> &[Candidate] {
        &self.items
    }

    /// Keeps `c` if it is among the best `k`.
    #[inline]
    pub fn offer(&mut self, c: Candidate, k: usize, ties: Ties) {
        if self.items.len() == k && self.items.last().is_none_or(|&w| !before(c, w, ties)) {
            return;
        }
        let at = self.items.partition_point(|&x| before(x, c, ties));
        self.items.insert(at, c);
        self.items.truncate(k);
    }

    /// The smallest similarity that may still enter: the last one's when full.
    pub fn bar(&self, k: usize) -> f64 {
        match self.items.len() == k {
            true => self.items.last().map_or(f64::NEG_INFINITY, |c| c.0),
            false => f64::NEG_INFINITY,
        }
    }
}

/// Every query's best candidates in both orders, for one worker's share of the database.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Rankings {
    benchmark: Vec<Best>,
    tutorial: Vec<Best>,
    k_benchmark: usize,
    k_tutorial: usize,
    /// Per query: the smallest similarity that may enter either list.
    bar: Vec<f64>,
}

impl Rankings {
    /// Empty lists for `queries` queries: `k_benchmark` candidates in the benchmark's
    /// order, `k_tutorial` in the tutorial's.
    pub fn new(queries: usize, k_benchmark: usize, k_tutorial: usize) -> Self {
        Rankings {
            benchmark: vec![Best::with_capacity(k_benchmark); queries],
            tutorial: vec![Best::with_capacity(k_tutorial); queries],
            k_benchmark,
            k_tutorial,
            bar: vec![f64::NEG_INFINITY; queries],
        }
    }

    /// The smallest similarity that may enter the lists of query `q`.
    #[inline]
    pub fn bar(&self, q: usize) -> f64 {
        self.bar[q]
    }

    /// Offers database image `d` of similarity `s` to query `q`.
    #[inline]
    pub fn offer(&mut self, q: usize, s: f64, d: u32) {
        if s < self.bar[q] {
            return;
        }
        self.benchmark[q].offer((s, d), self.k_benchmark, Ties::LowerIndex);
        self.tutorial[q].offer((s, d), self.k_tutorial, Ties::HigherIndex);
        self.raise_bar(q);
    }

    /// The bar of query `q` from its lists.
    fn raise_bar(&mut self, q: usize) {
        self.bar[q] = self.benchmark[q]
            .bar(self.k_benchmark)
            .min(self.tutorial[q].bar(self.k_tutorial));
    }

    /// Its size: queries of each order and candidates kept.
    pub fn shape(&self) -> [usize; 4] {
        let (b, t) = (self.benchmark.len(), self.tutorial.len());
        [b, t, self.k_benchmark, self.k_tutorial]
    }

    /// Adds the candidates of `o`, the rankings of another share of the database (each
    /// database image is in one share only).
    pub fn merge(&mut self, o: &Rankings) {
        for q in 0..self.bar.len() {
            for &c in o.benchmark[q].items() {
                self.benchmark[q].offer(c, self.k_benchmark, Ties::LowerIndex);
            }
            for &c in o.tutorial[q].items() {
                self.tutorial[q].offer(c, self.k_tutorial, Ties::HigherIndex);
            }
            self.raise_bar(q);
        }
    }

    /// The benchmark-order list of query `q`, best first.
    pub fn benchmark(&self, q: usize) -> &[Candidate] {
        self.benchmark[q].items()
    }

    /// The tutorial-order list of query `q`, best first.
    pub fn tutorial(&self, q: usize) -> &[Candidate] {
        self.tutorial[q].items()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    #[test]
    fn lists_in_shares_merge_into_the_sorted_prefix() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        for _ in 0..50 {
            let n = rng.gen_range(1..300u32);
            // coarse values: many ties
            let s: Vec<f64> = (0..n).map(|_| f64::from(rng.gen_range(0..20u8))).collect();
            let (kb, kt) = (rng.gen_range(1..25), rng.gen_range(1..25));
            let mut shares = [Rankings::new(1, kb, kt), Rankings::new(1, kb, kt)];
            for d in 0..n {
                shares[rng.gen_range(0..2)].offer(0, s[d as usize], d);
            }
            let [mut a, b] = shares;
            a.merge(&b);
            let mut order: Vec<u32> = (0..n).collect();
            order.sort_by(|&x, &y| s[y as usize].total_cmp(&s[x as usize]).then(x.cmp(&y)));
            let want: Vec<Candidate> = order.iter().take(kb).map(|&d| (s[d as usize], d)).collect();
            assert_eq!(a.benchmark(0), want.as_slice());
            order.sort_by(|&x, &y| s[y as usize].total_cmp(&s[x as usize]).then(y.cmp(&x)));
            let want: Vec<Candidate> = order.iter().take(kt).map(|&d| (s[d as usize], d)).collect();
            assert_eq!(a.tutorial(0), want.as_slice());
        }
    }
}
