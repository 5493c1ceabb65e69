//! The native module of the `submerge` Python package (`submerge._native`): thin front
//! ends over the library, one library call each. The Python layer (`python/submerge`)
//! gives them their keywords, defaults and documentation.

mod call;
mod convert;
mod describe;
mod error;
mod evaluate;
mod join;
mod shards;
mod vpr_eval;

use pyo3::prelude::*;

/// The module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    error::register(m)?;
    m.add("HAS_ONNX", cfg!(feature = "onnx"))?;
    m.add_class::<evaluate::NativeEvaluation>()?;
    m.add_class::<join::NativeJoin>()?;
    m.add_class::<vpr_eval::NativeVprEval>()?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(join::join, m)?)?;
    m.add_function(wrap_pyfunction!(join::transferred_threshold, m)?)?;
    m.add_function(wrap_pyfunction!(vpr_eval::vpr_eval, m)?)?;
    m.add_function(wrap_pyfunction!(shards::vpr_eval_request, m)?)?;
    m.add_function(wrap_pyfunction!(shards::evaluate_request, m)?)?;
    m.add_function(wrap_pyfunction!(shards::run_shard, m)?)?;
    m.add_function(wrap_pyfunction!(shards::merge_vpr_eval, m)?)?;
    m.add_function(wrap_pyfunction!(shards::merge_evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(shards::report, m)?)?;
    m.add_function(wrap_pyfunction!(shards::report_request, m)?)?;
    m.add_function(wrap_pyfunction!(shards::merge_report, m)?)?;
    m.add_function(wrap_pyfunction!(describe::orb_bow, m)?)?;
    m.add_function(wrap_pyfunction!(describe::hdc, m)?)?;
    #[cfg(feature = "onnx")]
    m.add_function(wrap_pyfunction!(describe::onnx, m)?)?;
    m.add_function(wrap_pyfunction!(describe::train_vocabulary, m)?)?;
    m.add_function(wrap_pyfunction!(reads_in_place, m)?)?;
    Ok(())
}

/// Whether descriptors given as `value` are read in place rather than copied (for tests).
#[pyfunction]
fn reads_in_place(value: &Bound<'_, PyAny>) -> PyResult<bool> {
    Ok(convert::descriptors("descriptors", value)?
        .matrix
        .is_mapped())
}
