//! Progress reporting for long stages, kept apart from how it is shown: the library calls
//! a [`Progress`], the command line draws it.

/// Receives progress of a long computation. Every method has a no-op default.
pub trait Progress: Sync {
    /// A stage named `label` starts with `total` units of work.
    fn start(&self, _label: &str, _total: u64) {}
    /// `n` more units are done.
    fn advance(&self, _n: u64) {}
    /// The stage is over.
    fn finish(&self) {}
}

/// Progress that is not shown.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}
