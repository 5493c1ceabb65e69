//! How the heavy stage of a command is cut into [`Shard`]s, and the [`Plan`] each stage
//! follows: the whole, one shard (whose parts go to a partial file), or the merged parts
//! of every shard. The partial files and their merge are [`crate::partials`].

use std::ops::Range;

use crate::error::{Error, Result};

/// The most shards a run splits into.
pub const MAX_SHARDS: usize = 1_000_000;

/// Shard `index` of `count` (`0 <= index < count <= MAX_SHARDS`; checked when read back from
/// a partial too).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "(usize, usize)", into = "(usize, usize)")]
pub struct Shard {
    /// Which shard, from 0.
    pub index: usize,
    /// How many shards in all.
    pub count: usize,
}

impl Shard {
    /// Shard `index` of `count`, checked.
    pub fn new(index: usize, count: usize) -> Result<Shard> {
        match count > 0 && index < count && count <= MAX_SHARDS {
            true => Ok(Shard { index, count }),
            false => Err(Error::parameter(
                "shard",
                format!("expected I/N with 0 <= I < N <= {MAX_SHARDS}, found {index}/{count}"),
            )),
        }
    }

    /// The one shard of a split into one: everything.
    pub fn whole() -> Shard {
        Shard { index: 0, count: 1 }
    }

    /// Parses `I/N` (Slurm's `$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT`).
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || {
            Error::parameter(
                "shard",
                format!("expected I/N with 0 <= I < N (e.g. 3/100), found {s:?}"),
            )
        };
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (i, n) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        Shard::new(i, n)
    }

    /// This shard's part of `0..n`: consecutive, as equal as integers allow, in shard order.
    pub fn part(&self, n: usize) -> Range<usize> {
        let at = |k: usize| (n as u128 * k as u128 / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }

    /// This shard's items of `weights` (consecutive, in order): those whose cumulative
    /// weight before them falls in this shard's part of the total, so that shards get
    /// about equal work.
    pub fn part_by_weight(&self, weights: &[u64]) -> Range<usize> {
        let mut before = Vec::with_capacity(weights.len());
        let mut total = 0u64;
        for &w in weights {
            before.push(total);
            total += w;
        }
        let bounds = self.part(total as usize);
        let first_at = |b: usize| before.partition_point(|&x| (x as usize) < b);
        let end = match self.index + 1 == self.count {
            true => weights.len(),
            false => first_at(bounds.end),
        };
        first_at(bounds.start).min(end)..end
    }
}

impl TryFrom<(usize, usize)> for Shard {
    type Error = Error;
    fn try_from((index, count): (usize, usize)) -> Result<Shard> {
        Shard::new(index, count)
    }
}

impl From<Shard> for (usize, usize) {
    fn from(s: Shard) -> (usize, usize) {
        (s.index, s.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// What a call computes of its heavy stage: all of it (one process), one shard of it (the
/// parts are collected), or nothing (the merged parts are given, in order).
#[derive(Debug)]
pub enum Plan<T> {
    /// One process computes everything.
    Whole,
    /// Compute this shard's parts; the rest of the call is skipped.
    Shard(Shard, Vec<T>),
    /// Take these merged parts instead of computing them, first to last.
    Merged(std::collections::VecDeque<T>),
}

impl<T> Plan<T> {
    /// Whether this is a shard (whose call stops after its heavy stage).
    pub fn is_shard(&self) -> bool {
        matches!(self, Plan::Shard(..))
    }

    /// Fails when merged parts are left over: the partials hold more than the call used.
    pub fn check_used(&self) -> Result<()> {
        match self {
            Plan::Merged(parts) if !parts.is_empty() => Err(Error::Mismatch(format!(
                "the partials hold {} more results than the run needs",
                parts.len()
            ))),
            _ => Ok(()),
        }
    }

    /// The plan of the same kind for a part of another type: the next merged part turned
    /// into one by `take` (`None`: a part of another kind, refused).
    pub fn narrow<U>(&mut self, take: impl FnOnce(T) -> Option<U>) -> Result<Plan<U>> {
        Ok(match self {
            Plan::Whole => Plan::Whole,
            Plan::Shard(shard, _) => Plan::Shard(*shard, Vec::new()),
            Plan::Merged(_) => {
                let part = take(self.next_merged()?).ok_or_else(|| {
                    Error::Mismatch("the partials hold results of another kind".into())
                })?;
                Plan::Merged(std::collections::VecDeque::from([part]))
            }
        })
    }

    /// The parts of a shard's narrowed plan `sub` ([`Plan::narrow`]) added to this one's,
    /// each turned into a part of this type by `wrap`.
    pub fn widen<U>(&mut self, sub: Plan<U>, wrap: impl Fn(U) -> T) {
        if let (Plan::Shard(_, parts), Plan::Shard(_, mine)) = (self, sub) {
            parts.extend(mine.into_iter().map(wrap));
        }
    }

    /// The next merged part; an error when the partials hold fewer than the call needs.
    pub fn next_merged(&mut self) -> Result<T> {
        match self {
            Plan::Merged(parts) => parts.pop_front().ok_or_else(|| {
                Error::Mismatch("the partials hold fewer results than the run needs".into())
            }),
            _ => Err(Error::Internal("no merged parts in this plan".into())),
        }
    }
}

impl<T> Plan<T> {
    /// The parts a shard collected.
    pub fn into_parts(self) -> Vec<T> {
        match self {
            Plan::Shard(_, parts) => parts,
            Plan::Merged(parts) => Vec::from(parts),
            Plan::Whole => Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_cover_every_item_once_in_order() {
        for n in [0, 1, 7, 100, 101] {
            for count in [1, 2, 3, 7, 150] {
                let mut next = 0;
                for index in 0..count {
                    let r = Shard::new(index, count).unwrap().part(n);
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, n);
            }
        }
    }

    #[test]
    fn weighted_parts_cover_every_item_once_and_balance() {
        let weights: Vec<u64> = (0..50).map(|k| (k * 7 % 11) as u64).collect();
        for count in [1, 2, 3, 7, 60] {
            let mut next = 0;
            for index in 0..count {
                let r = Shard::new(index, count).unwrap().part_by_weight(&weights);
                assert_eq!(r.start, next, "{index}/{count}");
                next = r.end;
            }
            assert_eq!(next, weights.len());
        }
        let halves: Vec<u64> = (0..2)
            .map(|i| {
                let r = Shard::new(i, 2).unwrap().part_by_weight(&weights);
                weights[r].iter().sum()
            })
            .collect();
        let total: u64 = weights.iter().sum();
        assert!(halves[0].abs_diff(total / 2) <= 10, "{halves:?}");
    }

    #[test]
    fn a_shard_read_back_is_checked() {
        let good = postcard::to_stdvec(&Shard::new(3, 7).unwrap()).unwrap();
        assert_eq!(
            postcard::from_bytes::<Shard>(&good).unwrap(),
            Shard::new(3, 7).unwrap()
        );
        let bad = postcard::to_stdvec(&(5usize, 3usize)).unwrap();
        assert!(postcard::from_bytes::<Shard>(&bad).is_err());
    }

    #[test]
    fn shards_parse_as_slurm_gives_them() {
        assert_eq!(
            Shard::parse("3/100").unwrap(),
            Shard {
                index: 3,
                count: 100
            }
        );
        for bad in ["3", "100/100", "-1/3", "1/0", "a/b", "1/2/3", "0/1000001"] {
            let e = Shard::parse(bad).unwrap_err().to_string();
            assert!(e.contains("expected I/N"), "{bad}: {e}");
        }
    }
}
