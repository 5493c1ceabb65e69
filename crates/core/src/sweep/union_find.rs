//! Disjoint sets with path halving and union by size.

/// A union-find structure over `0..n`.
#[derive(Debug, Clone)]
pub struct UnionFind {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl UnionFind {
    /// `n` singleton sets.
    pub fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n).collect(),
            size: vec![1; n],
        }
    }

    /// The representative of `x`'s set.
    pub fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    /// Joins the sets of `a` and `b`; returns `Some((kept, absorbed))` representatives when
    /// they were different sets, `None` when they were already one.
    pub fn union(&mut self, a: usize, b: usize) -> Option<(usize, usize)> {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return None;
        }
        let (big, small) = if self.size[ra] >= self.size[rb] {
            (ra, rb)
        } else {
            (rb, ra)
        };
        self.parent[small] = big;
        self.size[big] += self.size[small];
        Some((big, small))
    }
}

/// The connected component of every node of a symmetric boolean adjacency matrix, as labels
/// `0..k` numbered in order of each component's smallest node.
pub fn components(adjacency: &ndarray::Array2<bool>) -> Vec<usize> {
    let m = adjacency.nrows();
    let mut uf = UnionFind::new(m);
    for i in 0..m {
        for j in i + 1..m {
            if adjacency[[i, j]] || adjacency[[j, i]] {
                uf.union(i, j);
            }
        }
    }
    relabel(&mut uf, m)
}

/// Labels `0..k` for the sets of `uf`, numbered in order of each set's smallest member.
pub fn relabel(uf: &mut UnionFind, m: usize) -> Vec<usize> {
    let mut label = vec![usize::MAX; m];
    let mut out = vec![0; m];
    let mut next = 0;
    for (i, o) in out.iter_mut().enumerate() {
        let r = uf.find(i);
        if label[r] == usize::MAX {
            label[r] = next;
            next += 1;
        }
        *o = label[r];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_of_a_small_graph() {
        let mut a = ndarray::Array2::from_elem((5, 5), false);
        a[[0, 3]] = true;
        a[[4, 1]] = true;
        assert_eq!(components(&a), vec![0, 1, 2, 0, 1]);
        let mut uf = UnionFind::new(3);
        assert!(uf.union(0, 1).is_some());
        assert!(uf.union(1, 0).is_none());
        assert_eq!(uf.find(0), uf.find(1));
    }
}
