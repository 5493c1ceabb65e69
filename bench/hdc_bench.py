"""Benchmark of `submerge describe hdc` against a vectorised NumPy implementation of the
same aggregation, on the same generated local features, in one run; prints a Markdown
table.

The NumPy side is what a researcher would write: per image one BLAS product
(`descriptors @ projection.T`, float64), the standardisation, the position encodings as
K x D `np.where` masks, and a sum. It loads the projection and attractors that submerge
wrote (--save-basis), so both compute the same descriptors; the table gives the largest
difference.

Usage: python3 bench/hdc_bench.py [--submerge target/release/submerge] [--images 200]
       [--features 1000] [--dim 256] [--dims 4096] [--threads 1,2]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def encode(t, attractors):
    """K x D encodings of K coordinates in [0, 1] (fractional mixing)."""
    n, dims = attractors.shape
    if n == 1:
        return np.repeat(attractors[:1], len(t), axis=0)
    p = np.clip(t, 0.0, 1.0) * (n - 1)
    i = np.minimum(np.floor(p).astype(int), n - 2)
    split = np.floor((1.0 - (p - i)) * dims + 0.5).astype(int)
    left = np.arange(dims)[None, :] < split[:, None]
    return np.where(left, attractors[i], attractors[i + 1])


def aggregate(projection, ax, ay, kp, desc, size):
    y = desc.astype(np.float64) @ projection.T
    std = y.std(axis=0)
    z = np.where(std > 0, (y - y.mean(axis=0)) / np.where(std > 0, std, 1.0), 0.0)
    out = (z * encode(kp[:, 0] / size[0], ax) * encode(kp[:, 1] / size[1], ay)).sum(axis=0)
    return out / np.linalg.norm(out)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--submerge", default="target/release/submerge")
    ap.add_argument("--images", type=int, default=200)
    ap.add_argument("--features", type=int, default=1000)
    ap.add_argument("--dim", type=int, default=256)
    ap.add_argument("--dims", type=int, default=4096)
    ap.add_argument("--threads", default="1,2")
    a = ap.parse_args()
    rng = np.random.default_rng(1)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        feats = tmp / "feats"
        feats.mkdir()
        for i in range(a.images):
            np.savez(
                feats / f"{i:06d}.npz",
                keypoints=(rng.random((a.features, 2)) * [640, 480]).astype(np.float32),
                descriptors=rng.standard_normal((a.features, a.dim)).astype(np.float32),
                image_size=np.array([640, 480]),
            )
        rows = []
        basis = tmp / "basis.npz"
        out = tmp / "hdc.npy"
        for threads in a.threads.split(","):
            env = dict(os.environ, RAYON_NUM_THREADS=threads)
            start = time.perf_counter()
            subprocess.run(
                [a.submerge, "describe", "hdc", "--local-features", str(feats), "--dims",
                 str(a.dims), "--save-basis", str(basis), "--out", str(out), "-q"],
                check=True, env=env, stdout=subprocess.DEVNULL,
            )
            rows.append((f"submerge, {threads} thread(s)", time.perf_counter() - start))
        ours = np.load(out).astype(np.float64)
        start = time.perf_counter()
        b = np.load(basis)
        projection, ax, ay = b["projection"], b["x_attractors"], b["y_attractors"]
        theirs = []
        for p in sorted(feats.iterdir()):
            f = np.load(p)
            theirs.append(aggregate(projection, ax, ay, f["keypoints"], f["descriptors"], f["image_size"]))
        numpy_s = time.perf_counter() - start
        diff = float(np.abs(np.array(theirs) - ours).max())
    blas = np.__config__.CONFIG.get("Build Dependencies", {}).get("blas", {}).get("name", "?") \
        if hasattr(np.__config__, "CONFIG") else "?"
    print(f"{a.images} images x {a.features} features x {a.dim}-D -> {a.dims}-D; "
          f"NumPy {np.__version__} ({blas}, all its threads)\n")
    print("| implementation | seconds | images/s | vs NumPy |")
    print("|---|---:|---:|---:|")
    for name, s in rows:
        print(f"| {name} | {s:.2f} | {a.images / s:.1f} | {numpy_s / s:.2f}x |")
    print(f"| NumPy (float64 BLAS, vectorised) | {numpy_s:.2f} | {a.images / numpy_s:.1f} | 1.00x |")
    print(f"\nlargest difference between the two: {diff:.1e}")


if __name__ == "__main__":
    sys.exit(main())
