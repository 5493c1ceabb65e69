"""`submerge.evaluate` against a slow literal implementation of the paper's formulas in
NumPy (dense N x N distances, reachability by matrix powers, every threshold state
recomputed from scratch) on random runs."""

import numpy as np
import pytest

import submerge
from conftest import random_run

COMB = {"comb1": (2.0, 10.0, 2.0), "comb2": (0.5, 10.0, 4.0)}


def closure(a: np.ndarray) -> np.ndarray:
    """nonzero(A^n) by repeated squaring of (A + I)."""
    r = (a | np.eye(len(a), dtype=bool)).astype(np.int64)
    for _ in range(int(np.ceil(np.log2(max(len(a), 2)))) + 1):
        r = np.minimum(r @ r, 1)
    return r.astype(bool)


def literal(run, rules, eps_dist=10.0, eps_rot=20.0):
    ids = np.unique(run.submaps)
    m = len(ids)
    of = np.searchsorted(ids, run.submaps)
    w = np.bincount(of, minlength=m).astype(np.int64)
    t = run.times_ns
    first = np.array([t[of == i].min() for i in range(m)])
    last = np.array([t[of == i].max() for i in range(m)])
    gap = np.maximum(0, np.maximum(first[:, None], first[None, :]) - np.minimum(last[:, None], last[None, :]))
    s_time = gap / 1e9
    x = run.descriptors.astype(np.float64)
    n = x / np.linalg.norm(x, axis=1, keepdims=True)
    d = 1.0 - n @ n.T
    s_vpr = np.full((m, m), np.inf)
    p = run.positions
    close = np.linalg.norm(p[:, None] - p[None, :], axis=2) < eps_dist
    q = run.quaternions
    dots = np.abs(q @ q.T).clip(0, 1)
    turned = 2 * np.degrees(np.arccos(dots)) < eps_rot
    near = close & turned
    a_gt = np.eye(m, dtype=bool)
    for i in range(m):
        for j in range(m):
            if i != j:
                block = (of == i)[:, None] & (of == j)[None, :]
                s_vpr[i, j] = d[block].min()
                a_gt[i, j] = near[block].any()
    r_gt = closure(a_gt)
    big_w = np.outer(w, w)
    off = ~np.eye(m, dtype=bool)
    out = {}
    for rule in rules:
        act = np.full((m, m), np.inf)
        for i in range(m):
            for j in range(m):
                st, sv = gap[i, j], s_vpr[i, j]
                if rule == "time":
                    act[i, j] = s_time[i, j]
                elif rule == "vpr":
                    act[i, j] = sv
                else:
                    tt, ft, fv = COMB[rule]
                    if st < tt * 1e9:
                        act[i, j] = -np.inf
                    else:
                        act[i, j] = min(sv, sv / fv if st < ft * tt * 1e9 else np.inf)
        values = np.unique(act[off][np.isfinite(act[off])])
        points = []
        states = [(-np.inf, act <= -np.inf)] + [(v, act <= v) for v in values]
        for k, (tau, a) in enumerate(states):
            r = closure(a | ~off)
            cov = (r & off)[off].astype(np.int64) @ big_w[off] / big_w[off].sum()
            if k == 0 and cov == 0:
                continue
            joined = (r * big_w)[off].sum()
            prec = ((r & r_gt) * big_w)[off].sum() / joined
            points.append((tau, cov, prec))
        c = np.array([0.0] + [pt[1] for pt in points])
        pr = np.array([1.0] + [pt[2] for pt in points])
        auc = float(np.sum((c[1:] - c[:-1]) * (pr[1:] + pr[:-1]) / 2))
        out[rule] = (points, auc)
    return s_time, s_vpr, a_gt, out


@pytest.mark.parametrize("seed", range(6))
def test_curves_match_the_literal_implementation(seed):
    run = random_run(100 + seed, frames=60 + 10 * seed, submaps=3 + seed, noise=0.2 + 0.1 * seed)
    rules = ["time", "vpr", "comb1", "comb2"]
    ev = submerge.evaluate(run.trajectory(), run.gt(), {"d": run.descriptors}, progress=False)
    s_time, s_vpr, a_gt, curves = literal(run, rules)
    assert np.array_equal(ev.s_time, s_time)
    off = ~np.eye(len(s_time), dtype=bool)
    assert np.allclose(ev.s_vpr["d"][off], s_vpr[off], rtol=0, atol=1e-12)
    assert np.array_equal(ev.a_gt, a_gt)
    for rule in rules:
        got = ev.result(rule)
        points, auc = curves[rule]
        assert len(got.threshold) == len(points), rule
        for (tau, c, p), gt, gc, gp in zip(points, got.threshold, got.coverage, got.precision):
            assert (tau == gt) or abs(tau - gt) < 1e-12, rule
            assert abs(c - gc) < 1e-12 and abs(p - gp) < 1e-12, rule
        assert abs(auc - got.auc) < 1e-12, rule


def test_coverage_rises_with_the_threshold():
    run = random_run(7, frames=150, submaps=9)
    ev = submerge.evaluate(run.trajectory(), run.gt(), {"d": run.descriptors}, progress=False)
    for r in ev.results:
        assert np.all(np.diff(r.coverage) >= 0) and np.all(np.diff(r.threshold) > 0), r.label
