"""Benchmark of `submerge describe onnx` (tract) against onnxruntime, in one run, on a
generated ResNet-like model (random weights; four strided convolutions 3-32-64-128-256,
GeM pooling, a linear layer to 512, L2 normalisation; about 0.5 GFLOP per 224 x 224
image) and generated images already at the input size. Prints a Markdown table.

submerge's time is the whole command (decoding PNGs, normalising, inference, writing);
onnxruntime's is inference alone on arrays already in memory, with its default threads.

Usage: python3 bench/onnx_bench.py [--submerge target/release/submerge] [--images 100]
       [--size 224] [--batch 8] [--threads 1,2]
"""

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper


def make_model(size):
    rng = np.random.default_rng(1)
    inits, nodes = [], []
    prev, width = "images", 3
    for k, (out, kernel) in enumerate([(32, 7), (64, 3), (128, 3), (256, 3)]):
        w = rng.standard_normal((out, width, kernel, kernel)) * np.sqrt(2.0 / (width * kernel**2))
        inits += [numpy_helper.from_array(w.astype(np.float32), f"w{k}"),
                  numpy_helper.from_array(np.zeros(out, np.float32), f"b{k}")]
        pad = kernel // 2
        nodes += [helper.make_node("Conv", [prev, f"w{k}", f"b{k}"], [f"c{k}"], strides=[2, 2], pads=[pad] * 4),
                  helper.make_node("Relu", [f"c{k}"], [f"r{k}"])]
        prev, width = f"r{k}", out
    inits += [numpy_helper.from_array(np.array(1e-6, np.float32), "eps"),
              numpy_helper.from_array(np.array(3.0, np.float32), "p"),
              numpy_helper.from_array(np.array(1 / 3, np.float32), "inv_p"),
              numpy_helper.from_array((rng.standard_normal((256, 512)) * 0.06).astype(np.float32), "fc"),
              numpy_helper.from_array(np.zeros(512, np.float32), "fcb")]
    nodes += [helper.make_node("Clip", [prev, "eps"], ["cl"]),
              helper.make_node("Pow", ["cl", "p"], ["pw"]),
              helper.make_node("GlobalAveragePool", ["pw"], ["gap"]),
              helper.make_node("Pow", ["gap", "inv_p"], ["gem"]),
              helper.make_node("Flatten", ["gem"], ["flat"], axis=1),
              helper.make_node("Gemm", ["flat", "fc", "fcb"], ["y"]),
              helper.make_node("ReduceL2", ["y"], ["n"], axes=[1], keepdims=1),
              helper.make_node("Div", ["y", "n"], ["descriptor"])]
    graph = helper.make_graph(
        nodes, "bench",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, ["batch", 3, size, size])],
        [helper.make_tensor_value_info("descriptor", TensorProto.FLOAT, ["batch", 512])], inits)
    m = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    m.ir_version = 8
    return m


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--submerge", default="target/release/submerge")
    ap.add_argument("--images", type=int, default=100)
    ap.add_argument("--size", type=int, default=224)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--threads", default="1,2")
    a = ap.parse_args()
    rng = np.random.default_rng(2)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        model = tmp / "bench.onnx"
        onnx.save(make_model(a.size), model)
        img = tmp / "img"
        img.mkdir()
        pixels = []
        for i in range(a.images):
            x = rng.integers(0, 256, (a.size, a.size, 3), dtype=np.uint8)
            pixels.append(x)
            write_png(img / f"{i:06d}.png", x)
        rows = []
        out = tmp / "d.npy"
        for threads in a.threads.split(","):
            env = dict(os.environ, RAYON_NUM_THREADS=threads)
            start = time.perf_counter()
            subprocess.run([a.submerge, "describe", "onnx", "--model", str(model), "--images", str(img),
                            "--batch", str(a.batch), "--out", str(out), "-q"],
                           check=True, env=env, stdout=subprocess.DEVNULL)
            rows.append((f"submerge (tract), {threads} thread(s), whole command", time.perf_counter() - start))
        ours = np.load(out).astype(np.float64)
        mean = np.array([0.485, 0.456, 0.406], np.float32)
        std = np.array([0.229, 0.224, 0.225], np.float32)
        x = np.stack([((p.astype(np.float32) / 255 - mean) / std).transpose(2, 0, 1) for p in pixels]).astype(np.float32)
        session = ort.InferenceSession(str(model), providers=["CPUExecutionProvider"])
        start = time.perf_counter()
        ys = [session.run(None, {"images": x[i:i + a.batch]})[0] for i in range(0, a.images, a.batch)]
        ort_s = time.perf_counter() - start
        theirs = np.concatenate(ys).astype(np.float64)
        theirs /= np.linalg.norm(theirs, axis=1, keepdims=True)
        diff = float(np.abs(theirs - ours).max())
    print(f"{a.images} images of {a.size} x {a.size}, batches of {a.batch}; onnxruntime {ort.__version__}\n")
    print("| implementation | seconds | images/s | vs onnxruntime |")
    print("|---|---:|---:|---:|")
    for name, s in rows:
        print(f"| {name} | {s:.2f} | {a.images / s:.1f} | {ort_s / s:.2f}x |")
    print(f"| onnxruntime, default threads, inference only | {ort_s:.2f} | {a.images / ort_s:.1f} | 1.00x |")
    print(f"\nlargest difference between the two: {diff:.1e}")


def write_png(path, rgb):
    import struct
    import zlib
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 1)) + chunk(b"IEND", b"")
    path.write_bytes(png)


if __name__ == "__main__":
    main()
