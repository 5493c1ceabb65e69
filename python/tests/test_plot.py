"""`submerge.plot`: every figure draws on a matplotlib Axes, and the module says what to
install when matplotlib is missing."""

import subprocess
import sys

import numpy as np
import pytest

import submerge
from conftest import oracle, random_run

matplotlib = oracle("matplotlib")
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import submerge.plot as splot  # noqa: E402


@pytest.fixture
def evaluation():
    run = random_run(11, frames=150, submaps=7, noise=0.5)
    return run, submerge.evaluate(run.trajectory(), run.gt(), {"a": run.descriptors, "b": run.descriptors[:, ::-1].copy()}, progress=False)


def test_curves_draw_every_result_from_the_evaluation_or_its_dict(evaluation, tmp_path):
    _, ev = evaluation
    fig, ax = plt.subplots(figsize=(3.5, 2.6))
    lines = splot.curves(ax, ev)
    assert len(lines) == len(ev.results) == 7
    r = ev.results[1]
    x, y = lines[1].get_data()
    assert x[0] == 0 and y[0] == 1 and np.array_equal(x[1:], r.coverage) and np.array_equal(y[1:], r.precision)
    assert f"AUC {r.auc:.3f}" in lines[1].get_label()
    fig2, ax2 = plt.subplots()
    assert len(splot.curves(ax2, ev.to_dict(), rules=["vpr"], descriptors=["b"])) == 1
    fig.savefig(tmp_path / "curves.png", dpi=200, bbox_inches="tight")
    assert (tmp_path / "curves.png").stat().st_size > 1000
    plt.close("all")


def test_matrices_trajectory_pr_and_joined(evaluation, tmp_path):
    run, ev = evaluation
    fig, axes = plt.subplots(1, 3, figsize=(7, 2.4))
    assert len(splot.matrices(axes, ev, "b")) == 3
    fig, ax = plt.subplots()
    assert len(splot.trajectory(ax, run.trajectory())) == len(np.unique(run.submaps))
    r = submerge.vpr_eval(slam=run.trajectory(), gt=run.gt(), descriptors={"a": run.descriptors}, exclude_window=5, progress=False)
    fig, ax = plt.subplots()
    assert len(splot.pr_curves(ax, r)) == 1
    j = submerge.join(run.trajectory(), run.gt(), {"a": run.descriptors}, rule="vpr", threshold=0.2, progress=False)
    fig, ax = plt.subplots()
    assert len(splot.joined(ax, j)) == len(j["components"])
    assert len(set(map(str, splot.submap_colours(30)))) == 30
    plt.close("all")


def test_without_matplotlib_the_import_says_what_to_install():
    code = "import sys; sys.modules['matplotlib'] = None; import submerge.plot"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode != 0 and "submerge.plot needs matplotlib: pip install matplotlib" in p.stderr
