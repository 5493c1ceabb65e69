//! The spanning forest a rule gives at a threshold: the rule's edges present at `tau`
//! (activation below `tau`), taken most confident first (ascending activation, the order
//! of the sweep; ties by the submaps' ranks, so that relabelling submaps changes nothing),
//! each kept when it joins two components (Kruskal).
//! Its components are the reachability classes of the rule at `tau`.

use crate::evaluate::rule_edges;
use crate::rules::{Activation, Rule};
use crate::sweep::UnionFind;
use crate::sweep::union_find::relabel;
use crate::timestamp::Nanos;
use ndarray::Array2;

/// What made an edge of the forest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EdgeKind {
    /// Place recognition: the submaps' closest descriptors are within the threshold.
    Vpr,
    /// Time: the submaps follow each other closely in time (the `time` rule, or the time
    /// clause `S_time < tau_time` of a combined rule, which joins whatever the descriptors).
    Time,
}

/// One edge of the forest between submaps `a < b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForestEdge {
    /// One submap (index into the run's submaps).
    pub a: usize,
    /// The other submap.
    pub b: usize,
    /// The edge's activation threshold.
    pub activation: Activation,
    /// What made the edge.
    pub kind: EdgeKind,
}

/// The forest of `rule` at threshold `tau` over submaps with distances `s_time` and (for
/// rules that use descriptors) `s_vpr`, ties broken by `rank` (distinct, one per submap;
/// the order of their first frames): its edges in the order they were taken, and the
/// component of every submap (`0..k`, in order of each component's smallest submap).
pub fn spanning_forest(
    rule: &Rule,
    s_time: &Array2<Nanos>,
    s_vpr: Option<&Array2<f64>>,
    tau: f64,
    rank: &[usize],
) -> (Vec<ForestEdge>, Vec<usize>) {
    let m = s_time.nrows();
    let threshold = rule.threshold(tau);
    let mut edges: Vec<_> = rule_edges(rule, s_time, s_vpr)
        .into_iter()
        .filter(|e| e.activation < threshold)
        .collect();
    let key = |a: usize, b: usize| (rank[a].min(rank[b]), rank[a].max(rank[b]));
    edges.sort_by_key(|e| (e.activation, key(e.a, e.b)));
    let mut uf = UnionFind::new(m);
    let mut forest = Vec::new();
    for e in edges {
        if uf.union(e.a, e.b).is_some() {
            let kind = match rule {
                Rule::Time => EdgeKind::Time,
                Rule::Vpr => EdgeKind::Vpr,
                // The time clause makes the edge whenever it holds (activation -inf);
                // otherwise the edge needs descriptors closer than tau or f_vpr tau.
                Rule::Combined(c) if c.within_tau_time(s_time[[e.a, e.b]]) => EdgeKind::Time,
                Rule::Combined(_) => EdgeKind::Vpr,
            };
            forest.push(ForestEdge {
                a: e.a,
                b: e.b,
                activation: e.activation,
                kind,
            });
        }
    }
    let component = relabel(&mut uf, m);
    (forest, component)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Reachability of the rule at `tau` by repeated squaring of the adjacency matrix.
    fn reachable(rule: &Rule, st: &Array2<Nanos>, sv: &Array2<f64>, tau: f64) -> Array2<bool> {
        let m = st.nrows();
        let mut r = Array2::from_shape_fn((m, m), |(i, j)| {
            i == j || rule.adjacent(st[[i, j]], sv[[i, j]], tau)
        });
        for _ in 0..m {
            let next =
                Array2::from_shape_fn((m, m), |(i, j)| (0..m).any(|k| r[[i, k]] && r[[k, j]]));
            if next == r {
                break;
            }
            r = next;
        }
        r
    }

    #[test]
    fn components_are_the_reachability_of_the_rule_and_the_forest_spans_them() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for case in 0..60 {
            let m = rng.gen_range(2..12);
            let mut st = Array2::from_elem((m, m), Nanos::ZERO);
            let mut sv = Array2::zeros((m, m));
            for i in 0..m {
                for j in i + 1..m {
                    let t = [0, 300, 1000, 1900, 2000, 5000, 30_000][rng.gen_range(0..7)];
                    let t = Nanos::from_millis(t);
                    let v = (rng.gen_range(0..20) as f64) * 0.05;
                    st[[i, j]] = t;
                    st[[j, i]] = t;
                    sv[[i, j]] = v;
                    sv[[j, i]] = v;
                }
            }
            for rule in Rule::parse_list("time,vpr,comb1,comb2").unwrap() {
                let tau = match rule {
                    Rule::Time => rng.gen_range(0.0..6.0),
                    _ => rng.gen_range(0.0..1.0),
                };
                let (forest, comp) =
                    spanning_forest(&rule, &st, Some(&sv), tau, &(0..m).collect::<Vec<_>>());
                let r = reachable(&rule, &st, &sv, tau);
                for i in 0..m {
                    for j in 0..m {
                        assert_eq!(comp[i] == comp[j], r[[i, j]], "case {case} {rule} {i} {j}");
                    }
                }
                // A forest: one edge fewer than the submaps in every component.
                let components = comp.iter().max().map_or(0, |c| c + 1);
                assert_eq!(forest.len(), m - components, "case {case} {rule}");
                // Most confident first, and every edge present at tau.
                for w in forest.windows(2) {
                    assert!(w[0].activation <= w[1].activation);
                }
                for e in &forest {
                    assert!(rule.adjacent(st[[e.a, e.b]], sv[[e.a, e.b]], tau));
                    // The kind is the clause that made the edge.
                    let time_clause = match rule {
                        Rule::Time => true,
                        Rule::Vpr => false,
                        Rule::Combined(c) => st[[e.a, e.b]] < c.tau_time,
                    };
                    assert_eq!(e.kind == EdgeKind::Time, time_clause, "case {case} {rule}");
                    assert_eq!(
                        time_clause,
                        e.activation == Activation::Always || rule == Rule::Time
                    );
                }
            }
        }
    }

    #[test]
    fn a_hand_made_chain() {
        // Submaps 0-1 close in time, 1-2 alike, 2-3 neither: comb1 at tau = 0.5 joins
        // {0, 1, 2} with a time edge and a VPR edge, and leaves 3 alone.
        let st = ndarray::arr2(&[
            [0, 1, 50, 90],
            [1, 0, 40, 80],
            [50, 40, 0, 30],
            [90, 80, 30, 0],
        ])
        .mapv(Nanos::from_seconds);
        let sv = ndarray::arr2(&[
            [0.0, 0.9, 0.8, 0.9],
            [0.9, 0.0, 0.2, 0.9],
            [0.8, 0.2, 0.0, 0.7],
            [0.9, 0.9, 0.7, 0.0],
        ]);
        let rule = Rule::parse_list("comb1").unwrap()[0];
        let (forest, comp) = spanning_forest(&rule, &st, Some(&sv), 0.5, &[0, 1, 2, 3]);
        assert_eq!(comp, vec![0, 0, 0, 1]);
        assert_eq!(forest.len(), 2);
        assert_eq!(
            (forest[0].a, forest[0].b, forest[0].kind),
            (0, 1, EdgeKind::Time)
        );
        assert_eq!(forest[0].activation, Activation::Always);
        assert_eq!(
            (forest[1].a, forest[1].b, forest[1].kind),
            (1, 2, EdgeKind::Vpr)
        );
        assert_eq!(forest[1].activation, Activation::Distance(0.2));
    }
}
