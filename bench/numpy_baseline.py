#!/usr/bin/env python3
"""The NumPy/SciPy way of computing what `submerge evaluate` computes, for `submerge bench`.

This is the script a researcher would otherwise write (the approach described in issue 5):
a dense N x N distance matrix, `np.minimum.reduceat` down to the M x M submap minima, a
k-d tree for the ground-truth adjacency, and connected components for every threshold.
It reads the files `submerge bench` generates (a tum-submap trajectory, a TUM ground truth
with the same timestamps, float32/float16 descriptors in frame order), evaluates the rules
time, vpr, comb1 and comb2 with the cosine distance, and writes JSON with its wall time,
its peak memory and the AUC of every rule.

    pip install numpy scipy
    python3 bench/numpy_baseline.py --slam slam.txt --gt gt.txt --descriptors d.npy --json out.json
"""

import argparse
import decimal
import json
import resource
import sys
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

# (tau_time in nanoseconds, f_time, f_vpr): time is integer nanoseconds, as in submerge.
RULES = {
    "time": None,
    "vpr": None,
    "comb1": (2_000_000_000, 10, 2.0),
    "comb2": (500_000_000, 10, 4.0),
}


def nanoseconds(path):
    """The first column of a text file as exact integer nanoseconds. Through float64
    seconds, equal gaps between frames come out unequal (at 1e9 s a double resolves 0.1 us)
    and split one threshold of the time rule into several, which changes its AUC."""
    out = []
    with open(path) as f:
        for line in f:
            fields = line.split()
            if fields and not fields[0].startswith("#"):
                out.append(int(decimal.Decimal(fields[0]).scaleb(9).to_integral_value()))
    return np.array(out, dtype=np.int64)


def quat_to_matrix(q):
    """Rotation matrices from (qx, qy, qz, qw) rows."""
    x, y, z, w = (q[:, k] for k in range(4))
    n = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def activation(rule, s_time, s_vpr):
    if rule == "time":
        return s_time.astype(np.float64)  # exact: gaps below 2^53 ns (104 days)
    if rule == "vpr":
        return s_vpr
    tau_time, f_time, f_vpr = RULES[rule]
    act = np.where(s_time < f_time * tau_time, np.minimum(s_vpr, s_vpr / f_vpr), s_vpr)
    return np.where(s_time < tau_time, -np.inf, act)


def curve(act, weights, gt_labels):
    """Coverage and precision for every distinct activation value, one connected
    components call per threshold."""
    m = len(weights)
    W = np.outer(weights, weights).astype(np.float64)
    np.fill_diagonal(W, 0.0)
    total = W.sum()
    R_gt = gt_labels[:, None] == gt_labels[None, :]
    iu = np.triu_indices(m, 1)
    values = act[iu]
    points = []

    def point(adj):
        n, labels = connected_components(csr_matrix(adj), directed=False)
        R = labels[:, None] == labels[None, :]
        reached = (R * W).sum()
        correct = (R * R_gt * W).sum()
        return reached / total, (correct / reached if reached > 0 else 1.0)

    finite = np.unique(values[np.isfinite(values)])
    if np.isneginf(values).any():
        c, p = point(act == -np.inf)
        if c > 0:
            points.append((c, p))
    for t in finite:
        c, p = point(act <= t)
        points.append((c, p))
    area, c0, p0 = 0.0, 0.0, 1.0
    for c, p in points:
        area += (c - c0) * (p + p0) / 2.0
        c0, p0 = c, p
    return area


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--slam", required=True)
    ap.add_argument("--gt", required=True)
    ap.add_argument("--descriptors", required=True)
    ap.add_argument("--json", required=True)
    ap.add_argument("--eps-dist", type=float, default=10.0)
    ap.add_argument("--eps-rot", type=float, default=20.0)
    ap.add_argument(
        "--float64",
        action="store_true",
        help="compute the distances in double precision (slower; float32 may merge or swap near-tied thresholds)",
    )
    a = ap.parse_args()
    start = time.perf_counter()
    stages = {}

    t = time.perf_counter()
    slam = np.loadtxt(a.slam)
    gt = np.loadtxt(a.gt)
    slam_ns, gt_ns = nanoseconds(a.slam), nanoseconds(a.gt)
    stages["read trajectory and ground truth"] = time.perf_counter() - t

    t = time.perf_counter()
    order = np.argsort(slam_ns, kind="stable")
    slam = slam[order]
    times, labels = slam_ns[order], slam[:, 8].astype(np.int64)
    k = np.clip(np.searchsorted(gt_ns, times), 1, len(gt) - 1)
    nearest = np.where(np.abs(gt_ns[k - 1] - times) <= np.abs(gt_ns[k] - times), k - 1, k)
    keep = np.abs(gt_ns[nearest] - times) <= 20_000_000
    times, labels, nearest = times[keep], labels[keep], nearest[keep]
    pos, rot = gt[nearest, 1:4], quat_to_matrix(gt[nearest, 4:8])
    ids, sub = np.unique(labels, return_inverse=True)
    m = len(ids)
    weights = np.bincount(sub, minlength=m)
    first = np.array([times[sub == i].min() for i in range(m)])
    last = np.array([times[sub == i].max() for i in range(m)])
    s_time = np.maximum(0, np.maximum(first[:, None], first[None, :]) - np.minimum(last[:, None], last[None, :]))
    np.fill_diagonal(s_time, 0)
    stages["associate, submaps, S_time"] = time.perf_counter() - t

    t = time.perf_counter()
    X = np.load(a.descriptors)[order][keep].astype(np.float64 if a.float64 else np.float32)
    X /= np.linalg.norm(X, axis=1, keepdims=True)
    grouped = np.argsort(sub, kind="stable")
    Xs = X[grouped]
    starts = np.searchsorted(sub[grouped], np.arange(m))
    stages["read descriptors"] = time.perf_counter() - t

    t = time.perf_counter()
    G = Xs @ Xs.T
    gemm_seconds = time.perf_counter() - t
    D = 1.0 - G
    del G
    s_vpr = np.minimum.reduceat(np.minimum.reduceat(D, starts, axis=0), starts, axis=1).astype(np.float64)
    del D
    np.fill_diagonal(s_vpr, 0.0)
    stages["S_vpr (dense N x N)"] = time.perf_counter() - t

    t = time.perf_counter()
    tree = cKDTree(pos)
    pairs = tree.query_pairs(a.eps_dist, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    close = np.linalg.norm(pos[i] - pos[j], axis=1) < a.eps_dist
    rel = np.einsum("nji,njk->nik", rot[i], rot[j])
    angle = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    ok = close & (angle < a.eps_rot) & (sub[i] != sub[j])
    A_gt = np.eye(m, dtype=bool)
    A_gt[sub[i[ok]], sub[j[ok]]] = True
    A_gt[sub[j[ok]], sub[i[ok]]] = True
    _, gt_labels = connected_components(csr_matrix(A_gt), directed=False)
    stages["ground-truth adjacency"] = time.perf_counter() - t

    t = time.perf_counter()
    auc = {rule: curve(activation(rule, s_time, s_vpr), weights, gt_labels) for rule in RULES}
    stages["rules and sweep"] = time.perf_counter() - t

    n, dim = Xs.shape
    out = {
        "frames": int(n),
        "submaps": int(m),
        "total_seconds": time.perf_counter() - start,
        "stages": stages,
        "peak_memory_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        # X @ X.T runs as a symmetric rank-k update: N (N + 1) D flop.
        "gemm_gflops": n * (n + 1) * dim / gemm_seconds / 1e9,
        "auc": auc,
    }
    with open(a.json, "w") as f:
        json.dump(out, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
