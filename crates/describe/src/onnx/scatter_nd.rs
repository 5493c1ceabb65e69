//! ONNX's `ScatterND` with negative constant indices. The ONNX operator allows an index `i`
//! in `[-s, s - 1]` along an axis of size `s` (`-1` is the last), and PyTorch's dynamo
//! exporter writes such indices for `x[-1] = ...` (SALAD's optimal-transport head does
//! this). tract's `ScatterND` refuses them, so the operator is wrapped: when the indices are
//! a constant and the data's axes they address have a known size, negative indices become
//! `i + s` before tract's own operator is wired.

use tract_onnx::model::{OnnxOpRegister, ParsingContext};
use tract_onnx::pb::NodeProto;
use tract_onnx::prelude::*;
use tract_onnx::tract_hir::infer::*;
use tract_onnx::tract_hir::internal::*;
use tract_onnx::tract_hir::ops::array::{ScatterNd, ScatterReduction};
use tract_onnx::tract_hir::ops::expandable::{Expansion, expand};

/// Replaces the `ScatterND` of `register` with one that accepts negative constant indices.
pub fn register(register: &mut OnnxOpRegister) {
    register.insert("ScatterND", scatter_nd);
}

fn scatter_nd(
    _: &ParsingContext,
    node: &NodeProto,
) -> TractResult<(Box<dyn InferenceOp>, Vec<String>)> {
    let reduction = ScatterReduction::parse(node.get_attr_opt("reduction")?.unwrap_or("none"))?;
    Ok((expand(PositiveIndices(ScatterNd::new(reduction))), vec![]))
}

/// tract's `ScatterND`, wired on indices made positive where they are constant.
#[derive(Debug, Clone, Hash, PartialEq, Eq)]
struct PositiveIndices(ScatterNd);

impl Expansion for PositiveIndices {
    fn name(&self) -> StaticName {
        "ScatterNd".into()
    }

    fn rules<'r, 'p: 'r, 's: 'r>(
        &'s self,
        s: &mut Solver<'r>,
        inputs: &'p [TensorProxy],
        outputs: &'p [TensorProxy],
    ) -> InferenceResult {
        self.0.rules(s, inputs, outputs)
    }

    fn wire(
        &self,
        prefix: &str,
        model: &mut TypedModel,
        inputs: &[OutletId],
    ) -> TractResult<TVec<OutletId>> {
        let mut inputs: TVec<OutletId> = inputs.into();
        let data = model.outlet_fact(inputs[0])?.shape.to_tvec();
        let indices = model.outlet_fact(inputs[1])?.konst.clone();
        if let Some(positive) = indices.and_then(|i| positive_indices(&i, &data)) {
            inputs[1] = model.add_const(format!("{prefix}.positive_indices"), positive)?;
        }
        self.0.wire(prefix, model, &inputs)
    }
}

/// `indices` (`... x r`, addressing the first `r` axes of data of shape `data`) with each
/// negative index `i` along an axis of size `s` replaced by `i + s`; `None` when nothing
/// changes or a size it needs is not known.
fn positive_indices(indices: &Tensor, data: &[TDim]) -> Option<Tensor> {
    let view = indices.to_plain_array_view::<i64>().ok()?;
    if !view.iter().any(|&i| i < 0) {
        return None;
    }
    let r = *view.shape().last()?;
    let sizes: Vec<Option<i64>> = (0..r)
        .map(|axis| data.get(axis).and_then(|d| d.to_i64().ok()))
        .collect();
    let mut out = view.to_owned();
    for (k, i) in out.iter_mut().enumerate() {
        if *i < 0 {
            *i += sizes[k % r]?;
        }
    }
    Some(out.into_tensor())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn indices(values: &[i64], shape: &[usize]) -> Tensor {
        tract_ndarray::ArrayD::from_shape_vec(shape, values.to_vec())
            .unwrap()
            .into_tensor()
    }

    fn values(t: &Tensor) -> Vec<i64> {
        t.to_plain_array_view::<i64>()
            .unwrap()
            .iter()
            .copied()
            .collect()
    }

    #[test]
    fn negative_indices_count_from_the_end_of_their_own_axis() {
        // Two index pairs into data of 65 x 4: (-1, 0) and (3, -2).
        let data = [TDim::from(65), TDim::from(4)];
        let out = positive_indices(&indices(&[-1, 0, 3, -2], &[2, 2]), &data).unwrap();
        assert_eq!(values(&out), [64, 0, 3, 2]);
        assert_eq!(out.shape(), [2, 2]);
        // SALAD's `log_a[-1] = ...`: one index into a vector of 65.
        let out = positive_indices(&indices(&[-1], &[1, 1]), &data[..1]).unwrap();
        assert_eq!(values(&out), [64]);
    }

    #[test]
    fn indices_without_negatives_or_with_unknown_sizes_are_left_alone() {
        let data = [TDim::from(65)];
        assert!(positive_indices(&indices(&[0, 64], &[2, 1]), &data).is_none());
        let symbolic = [TDim::from(SymbolScope::default().sym("batch"))];
        assert!(positive_indices(&indices(&[-1], &[1, 1]), &symbolic).is_none());
    }
}
