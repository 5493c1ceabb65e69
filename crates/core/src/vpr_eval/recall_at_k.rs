//! Recall@K.

use ndarray::Array2;

/// The fraction of queries with at least one true match that have a true match among their
/// `k` most similar database entries (on equal similarity the later database index ranks
/// first). `None` when no query has a true match.
pub fn recall_at_k(s: &Array2<f64>, gt: &Array2<bool>, k: usize) -> Option<f64> {
    let mut queries = 0usize;
    let mut hits = 0usize;
    let mut order: Vec<usize> = Vec::with_capacity(s.nrows());
    for q in 0..s.ncols() {
        let g = gt.column(q);
        if !g.iter().any(|&x| x) {
            continue;
        }
        queries += 1;
        let col = s.column(q);
        order.clear();
        order.extend(0..s.nrows());
        // values compare as numbers (-0.0 == 0.0, as NumPy's sort compares them)
        order.sort_by(|&a, &b| {
            let by_value = col[b]
                .partial_cmp(&col[a])
                .unwrap_or(std::cmp::Ordering::Equal);
            by_value.then(b.cmp(&a))
        });
        if order.iter().take(k).any(|&d| g[d]) {
            hits += 1;
        }
    }
    (queries > 0).then(|| hits as f64 / queries as f64)
}
