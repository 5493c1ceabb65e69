//! The candidate windows of `S_vpr`'s screening: for each submap pair, every frame pair
//! whose key could be the smallest once the products' rounding is accounted for.
//!
//! Each screened frame pair has an interval `[lower, upper]` that holds its exact key
//! (the screened key minus and plus its rounding bound). The exact minimum cannot lie
//! above the smallest `upper` seen, so every pair whose `lower` lies above it is dropped:
//! what is left holds the exact minimum and every pair tied with it.
//!
//! The windows of a task are kept in buffers its worker reuses ([`TaskWindows`]), and what
//! a worker found in all its tasks goes into one growing store ([`Found`]), merged in task
//! order at the end: no allocation made during the tile products outlives them, so the
//! allocator's freed blocks are not pinned by small results (see [`crate::scratch`]).

use std::collections::HashMap;

/// A candidate minimum of one submap pair: (lower bound of its key, frame in the lower
/// submap, frame in the higher submap). The key is the cosine distance for the cosine
/// metric and the squared distance for the Euclidean one.
pub(crate) type Candidate = (f64, usize, usize);

/// The cosine distance of an all-zero descriptor to any other (and its screening key).
pub(crate) const ZERO_DISTANCE: f64 = 1.0;

/// Candidates by key, then frames.
pub(crate) fn order(a: &Candidate, b: &Candidate) -> std::cmp::Ordering {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2))
}

/// The candidates of one submap pair whose lower bound lies at or below the smallest
/// upper bound seen: every frame pair that could be the exact minimum. A window that would
/// hold more than its limit overflows instead: it keeps only the smallest upper bound, and
/// the submap pair is screened again at the next precision. Pairs with an all-zero
/// descriptor (cosine) are exact already: only the earliest is kept, apart.
#[derive(Debug, Clone)]
pub(crate) struct Window {
    best: f64,
    items: Vec<Candidate>,
    overflow: bool,
    /// The earliest frame pair with an all-zero descriptor, at [`ZERO_DISTANCE`].
    zero: Option<(usize, usize)>,
}

/// A submap pair's window after the screening: the candidates to measure (`None` when the
/// window overflowed) and the earliest pair at the exact distance [`ZERO_DISTANCE`].
#[derive(Debug, Clone)]
pub(crate) struct Finished {
    /// The candidates in [`order`], or `None` after an overflow.
    pub candidates: Option<Vec<Candidate>>,
    /// The earliest frame pair with an all-zero descriptor.
    pub zero: Option<(usize, usize)>,
}

impl Window {
    /// An empty window.
    pub fn new() -> Self {
        Window {
            best: f64::INFINITY,
            items: Vec::new(),
            overflow: false,
            zero: None,
        }
    }

    /// Empties the window, keeping its buffer.
    fn reset(&mut self) {
        self.best = f64::INFINITY;
        self.items.clear();
        self.overflow = false;
        self.zero = None;
    }

    /// The smallest upper bound seen.
    pub fn best(&self) -> f64 {
        self.best
    }

    /// Whether the window overflowed (its submap pair is to be screened again).
    pub fn overflowed(&self) -> bool {
        self.overflow
    }

    /// Whether any frame pair reached the window.
    pub fn touched(&self) -> bool {
        self.overflow || self.zero.is_some() || self.best < f64::INFINITY
    }

    /// Lowers the smallest upper bound to `upper` where it is smaller, dropping the
    /// candidates that fall above it.
    fn lower(&mut self, upper: f64) {
        if upper < self.best {
            self.best = upper;
            self.items.retain(|x| x.0 <= upper);
        }
    }

    /// Adds a candidate whose key lies in `[c.0, upper]` (kept while its lower bound is
    /// at or below the smallest upper bound).
    pub fn push(&mut self, c: Candidate, upper: f64, limit: usize) {
        if c.0 > self.best {
            return;
        }
        self.lower(upper);
        if self.overflow {
            return;
        }
        self.items.push(c);
        if self.items.len() > limit {
            self.overflow = true;
            self.items.clear();
        }
    }

    /// A frame pair with an all-zero descriptor: at [`ZERO_DISTANCE`] exactly.
    pub fn push_zero(&mut self, pair: (usize, usize)) {
        if self.zero.is_none_or(|z| pair < z) {
            self.zero = Some(pair);
        }
        self.lower(ZERO_DISTANCE);
    }

    /// Adds what another window holds (`items` its candidates; their upper bounds are
    /// accounted for in `other.best`).
    fn merge(&mut self, other: &Head, items: &[Candidate], limit: usize) {
        self.lower(other.best);
        if let Some(z) = other.zero {
            self.push_zero(z);
        }
        if other.overflow && !self.overflow {
            self.overflow = true;
            self.items.clear();
        }
        for &c in items {
            self.push(c, f64::INFINITY, limit);
        }
    }

    /// The candidates in order, or `None` when the window overflowed, and the zero pair.
    pub fn finish(mut self) -> Finished {
        let candidates = (!self.overflow).then(|| {
            let keep = self.best;
            self.items.retain(|x| x.0 <= keep);
            self.items.sort_by(order);
            self.items
        });
        Finished {
            candidates,
            zero: self.zero,
        }
    }
}

/// The windows of the submap pairs one task touches, in buffers kept from task to task.
#[derive(Default)]
pub(crate) struct TaskWindows {
    /// The slot of each submap pair of the current task.
    index: HashMap<(usize, usize), usize>,
    /// `(i, j, window)`; the first `used` are the current task's, the rest spare buffers.
    windows: Vec<(usize, usize, Window)>,
    used: usize,
}

impl TaskWindows {
    /// Starts a new task.
    pub fn clear(&mut self) {
        self.index.clear();
        self.used = 0;
    }

    /// The slot of the window of submaps `i < j`, empty when it is new to the task.
    pub fn slot(&mut self, i: usize, j: usize) -> usize {
        let next = self.used;
        let k = *self.index.entry((i, j)).or_insert(next);
        if k == next {
            self.used += 1;
            match self.windows.get_mut(k) {
                Some(w) => {
                    (w.0, w.1) = (i, j);
                    w.2.reset();
                }
                None => self.windows.push((i, j, Window::new())),
            }
        }
        k
    }

    /// The window in slot `k`.
    pub fn window(&mut self, k: usize) -> &mut Window {
        &mut self.windows[k].2
    }

    /// The windows of the current task: `(i, j, window)`.
    pub fn current(&self) -> &[(usize, usize, Window)] {
        &self.windows[..self.used]
    }
}

/// A window as stored in [`Found`]: its state and where its candidates lie.
#[derive(Debug, Clone)]
struct Head {
    task: usize,
    i: usize,
    j: usize,
    best: f64,
    overflow: bool,
    zero: Option<(usize, usize)>,
    items: std::ops::Range<usize>,
}

/// The windows one worker found in all its tasks.
#[derive(Default)]
pub(crate) struct Found {
    heads: Vec<Head>,
    items: Vec<Candidate>,
}

impl Found {
    /// Stores the windows of task `task`.
    pub fn keep(&mut self, task: usize, windows: &TaskWindows) {
        for (i, j, w) in windows.current() {
            let start = self.items.len();
            self.items.extend_from_slice(&w.items);
            self.heads.push(Head {
                task,
                i: *i,
                j: *j,
                best: w.best,
                overflow: w.overflow,
                zero: w.zero,
                items: start..self.items.len(),
            });
        }
    }
}

/// The windows of every worker merged into one per submap pair (`i * m + j`), in task
/// order, so the result does not depend on which worker ran which task.
pub(crate) fn merge_in_task_order(found: &[Found], m: usize, limit: usize) -> Vec<Window> {
    let mut heads: Vec<(&Head, &[Candidate])> = found
        .iter()
        .flat_map(|f| f.heads.iter().map(move |h| (h, &f.items[h.items.clone()])))
        .collect();
    heads.sort_by_key(|(h, _)| (h.task, h.i, h.j));
    let mut best: Vec<Window> = vec![Window::new(); m * m];
    for (h, items) in heads {
        best[h.i * m + h.j].merge(h, items, limit);
    }
    best
}

/// The window of a task that touched a single submap pair (a screening again of one
/// pair), finished.
pub(crate) fn finish_single(windows: &TaskWindows) -> Finished {
    debug_assert!(windows.current().len() <= 1, "one submap pair");
    let w = windows.current().first().map(|(_, _, w)| w.clone());
    w.unwrap_or_else(Window::new).finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zero_pair_is_exact_and_prunes_what_lies_beyond_it() {
        let mut w = Window::new();
        w.push((1.45, 0, 9), 1.55, 10);
        w.push((0.9, 1, 9), 1.0, 10);
        w.push_zero((3, 8));
        w.push_zero((2, 9));
        w.push((1.15, 4, 9), 1.25, 10);
        let done = w.finish();
        assert_eq!(done.zero, Some((2, 9)));
        assert_eq!(done.candidates, Some(vec![(0.9, 1, 9)]));
    }

    #[test]
    fn windows_merged_in_task_order_whatever_the_worker() {
        let mut tasks = TaskWindows::default();
        let (mut a, mut b) = (Found::default(), Found::default());
        for (task, key) in [(1usize, 0.5), (0, 0.2), (2, 0.25)] {
            tasks.clear();
            let k = tasks.slot(0, 1);
            tasks.window(k).push((key - 0.05, task, 1), key + 0.05, 10);
            if task == 1 { &mut a } else { &mut b }.keep(task, &tasks);
        }
        let merged = merge_in_task_order(&[a, b], 2, 10);
        let done = merged.into_iter().nth(1).unwrap().finish();
        let lower: Vec<(usize, usize)> = done
            .candidates
            .unwrap()
            .iter()
            .map(|c| (c.1, c.2))
            .collect();
        assert_eq!(lower, vec![(0, 1), (2, 1)]);
    }
}
