"""Writes the small ONNX models the tests use (random weights, fixed seed), with the
`onnx` package alone (no PyTorch needed):

- tiny_vpr.onnx: images N x 3 x 48 x 64 (dynamic batch) -> Conv, BatchNormalization,
  Relu, Conv, Relu, GlobalAveragePool, Flatten, Gemm -> an L2-normalised 32-D
  descriptor (ReduceL2 + Div, as torch.nn.functional.normalize exports);
- heads.onnx: images N x 3 x 40 x 56 (dynamic batch) -> Conv, GELU (as Erf), Conv ->
  the pooling layers of the published VPR models side by side: GeM (Clip, Pow,
  GlobalAveragePool, Pow, as CosPlace and EigenPlaces) and a NetVLAD layer (1 x 1 Conv,
  Softmax over clusters, MatMul with the features, centroid residuals, intra- and final
  L2 normalisation), concatenated and L2-normalised;
- grey_input.onnx: the same kind of model as tiny_vpr on 1-channel 32 x 32 images, which
  `submerge describe onnx` must refuse with a clear error.

Usage: python3 tests/python/make_onnx_models.py tests/data
"""

import sys
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper


def model(channels, height, width, out_dim, seed):
    rng = np.random.default_rng(seed)

    def init(name, *shape, scale=0.3):
        return numpy_helper.from_array(
            (rng.standard_normal(shape) * scale).astype(np.float32), name
        )

    inits = [
        init("w1", 8, channels, 3, 3),
        init("b1", 8, scale=0.1),
        numpy_helper.from_array((1.0 + rng.random(8)).astype(np.float32), "bn_scale"),
        init("bn_bias", 8, scale=0.1),
        init("bn_mean", 8, scale=0.1),
        numpy_helper.from_array((0.5 + rng.random(8)).astype(np.float32), "bn_var"),
        init("w2", 16, 8, 3, 3),
        init("b2", 16, scale=0.1),
        init("w3", 16, out_dim),
        init("b3", out_dim, scale=0.1),
    ]
    nodes = [
        helper.make_node("Conv", ["images", "w1", "b1"], ["c1"], strides=[2, 2], pads=[1, 1, 1, 1]),
        helper.make_node(
            "BatchNormalization",
            ["c1", "bn_scale", "bn_bias", "bn_mean", "bn_var"],
            ["n1"],
            epsilon=1e-5,
        ),
        helper.make_node("Relu", ["n1"], ["r1"]),
        helper.make_node("Conv", ["r1", "w2", "b2"], ["c2"], strides=[2, 2], pads=[1, 1, 1, 1]),
        helper.make_node("Relu", ["c2"], ["r2"]),
        helper.make_node("GlobalAveragePool", ["r2"], ["g"]),
        helper.make_node("Flatten", ["g"], ["f"], axis=1),
        helper.make_node("Gemm", ["f", "w3", "b3"], ["y"]),
        helper.make_node("ReduceL2", ["y"], ["norm"], axes=[1], keepdims=1),
        helper.make_node("Div", ["y", "norm"], ["descriptor"]),
    ]
    graph = helper.make_graph(
        nodes,
        "tiny_vpr",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, ["batch", channels, height, width])],
        [helper.make_tensor_value_info("descriptor", TensorProto.FLOAT, ["batch", out_dim])],
        inits,
    )
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="submerge tests")
    m.ir_version = 8
    onnx.checker.check_model(m)
    return m


def heads(seed):
    rng = np.random.default_rng(seed)
    c, k = 16, 4

    def const(name, values, dtype=np.float32):
        return numpy_helper.from_array(np.asarray(values, dtype=dtype), name)

    def init(name, *shape, scale=0.3):
        return const(name, rng.standard_normal(shape) * scale)

    inits = [
        init("w1", 8, 3, 3, 3),
        init("b1", 8, scale=0.1),
        init("w2", c, 8, 3, 3),
        init("b2", c, scale=0.1),
        const("half", 0.5),
        const("one", 1.0),
        const("sqrt2", np.sqrt(2.0)),
        const("eps", 1e-6),
        const("p", 3.0),
        const("inv_p", 1.0 / 3.0),
        init("w_assign", k, c, 1, 1, scale=1.0),
        init("b_assign", k, scale=0.1),
        init("centroids", k, c, scale=0.5),
        const("flat_c", [0, c, -1], np.int64),
        const("flat_k", [0, k, -1], np.int64),
        const("axis2", [2], np.int64),
    ]
    n = helper.make_node
    nodes = [
        n("Conv", ["images", "w1", "b1"], ["c1"], strides=[2, 2], pads=[1, 1, 1, 1]),
        # GELU, exactly: x / 2 (1 + erf(x / sqrt 2)).
        n("Div", ["c1", "sqrt2"], ["g_a"]),
        n("Erf", ["g_a"], ["g_b"]),
        n("Add", ["g_b", "one"], ["g_c"]),
        n("Mul", ["c1", "g_c"], ["g_d"]),
        n("Mul", ["g_d", "half"], ["gelu"]),
        n("Conv", ["gelu", "w2", "b2"], ["feat"], strides=[2, 2], pads=[1, 1, 1, 1]),
        # GeM pooling.
        n("Clip", ["feat", "eps"], ["clipped"]),
        n("Pow", ["clipped", "p"], ["cubed"]),
        n("GlobalAveragePool", ["cubed"], ["mean3"]),
        n("Pow", ["mean3", "inv_p"], ["gem4"]),
        n("Flatten", ["gem4"], ["gem"], axis=1),
        n("ReduceL2", ["gem"], ["gem_norm"], axes=[1], keepdims=1),
        n("Div", ["gem", "gem_norm"], ["gem_unit"]),
        # NetVLAD.
        n("Conv", ["feat", "w_assign", "b_assign"], ["logits4"]),
        n("Reshape", ["logits4", "flat_k"], ["logits"]),
        n("Softmax", ["logits"], ["assign"], axis=1),
        n("Reshape", ["feat", "flat_c"], ["x"]),
        n("Transpose", ["x"], ["xt"], perm=[0, 2, 1]),
        n("MatMul", ["assign", "xt"], ["vsum"]),
        n("ReduceSum", ["assign", "axis2"], ["mass"], keepdims=1),
        n("Mul", ["mass", "centroids"], ["shift"]),
        n("Sub", ["vsum", "shift"], ["residual"]),
        n("ReduceL2", ["residual"], ["intra"], axes=[2], keepdims=1),
        n("Div", ["residual", "intra"], ["vlad3"]),
        n("Flatten", ["vlad3"], ["vlad"], axis=1),
        n("ReduceL2", ["vlad"], ["vlad_norm"], axes=[1], keepdims=1),
        n("Div", ["vlad", "vlad_norm"], ["vlad_unit"]),
        n("Concat", ["gem_unit", "vlad_unit"], ["both"], axis=1),
        n("ReduceL2", ["both"], ["both_norm"], axes=[1], keepdims=1),
        n("Div", ["both", "both_norm"], ["descriptor"]),
    ]
    graph = helper.make_graph(
        nodes,
        "heads",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, ["batch", 3, 40, 56])],
        [helper.make_tensor_value_info("descriptor", TensorProto.FLOAT, ["batch", c + k * c])],
        inits,
    )
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="submerge tests")
    m.ir_version = 8
    onnx.checker.check_model(m)
    return m


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "tests/data")
    out.mkdir(parents=True, exist_ok=True)
    onnx.save(model(3, 48, 64, 32, seed=1), out / "tiny_vpr.onnx")
    onnx.save(model(1, 32, 32, 8, seed=2), out / "grey_input.onnx")
    onnx.save(heads(seed=3), out / "heads.onnx")


if __name__ == "__main__":
    main()
