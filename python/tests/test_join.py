"""`submerge.join`: the CLI's document and files, and the joined trajectories as arrays."""

import json

import numpy as np
import pytest

import submerge
from conftest import cli_json, random_run


def test_join_gives_the_cli_document_files_and_trajectories(cli, tmp_path):
    run = random_run(5, frames=120, submaps=5)
    files = run.write(tmp_path / "in")
    args = ["join", "--slam", files["slam"], "--gt", files["gt"], "--descriptors", f"d={files['desc']}",
            "--rule", "comb1", "--threshold", "0.3", "--out", tmp_path / "cli"]
    doc, text = cli_json(cli, *args)
    result = submerge.join(run.trajectory(), run.gt(), {"d": run.descriptors}, rule="comb1", threshold=0.3,
                           out=tmp_path / "py", progress=False)
    assert result == doc
    for name in sorted(p.name for p in (tmp_path / "cli").iterdir()):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    assert len(result.trajectories) == len(doc["components"])
    for (t, p, q), comp in zip(result.trajectories, doc["components"]):
        rows = np.loadtxt(tmp_path / "cli" / comp["trajectory"], ndmin=2)
        assert len(t) == comp["frames"] == len(rows)
        assert np.allclose(rows[:, 0], t, atol=1e-9, rtol=0)
        assert np.allclose(rows[:, 1:4], p, atol=1e-6)
        assert np.allclose(np.abs((rows[:, 4:8] * q).sum(axis=1)), 1, atol=1e-6)
    assert "joined into" in result.summary()
    # every figure as SVG, PDF and PNG; the PNG's size follows dpi (the joined map is 7 in wide)
    assert {"joined_map.svg", "joined_map.pdf", "joined_map.png"} <= {p.name for p in (tmp_path / "py").iterdir()}
    result.write(tmp_path / "lo", dpi=100)
    png = (tmp_path / "lo" / "joined_map.png").read_bytes()
    assert int.from_bytes(png[16:20], "big") == 700
    with pytest.raises(submerge.SubmergeError, match="dpi"):
        result.write(tmp_path / "bad", dpi=5000)


def test_the_time_rule_without_ground_truth_and_its_mistakes():
    run = random_run(6)
    result = submerge.join(run.trajectory(), rule="time", threshold=1.5, progress=False)
    assert result["rule"] == "time" and all(c["ate_rmse"] is None for c in result["components"])
    with pytest.warns(submerge.SubmergeWarning, match="does not use descriptors"):
        submerge.join(run.trajectory(), descriptors={"d": run.descriptors}, rule="time", threshold=1.5, progress=False)
    with pytest.raises(submerge.SubmergeError, match="needs descriptors"):
        submerge.join(run.trajectory(), rule="vpr", threshold=0.2, progress=False)
    with pytest.raises(submerge.SubmergeError, match="`descriptors`"):
        two = {"a": run.descriptors, "b": run.descriptors}
        submerge.join(run.trajectory(), descriptors=two, rule="vpr", threshold=0.2, progress=False)


def test_a_threshold_transferred_from_a_report_as_the_cli_takes_it(cli, tmp_path):
    cli("demo", "--sessions", "2", "--out", tmp_path / "demo")
    summary = tmp_path / "demo" / "summary.json"
    doc = json.loads(summary.read_text())
    row = next(r for r in doc["transfer"] if r["rule"] == "vpr" and r["descriptor"] == "sim-strong")
    t = submerge.transferred_threshold(summary, "vpr", "sim-strong", held_out="session-1")
    assert t["threshold"] == row["datasets"]["session-1"]["threshold"]
    if t["threshold"] is None:
        assert t["join_threshold"] is None
    else:
        assert t["join_threshold"] == np.nextafter(t["threshold"], np.inf)
    assert "transferred to session-1" in t["origin"]
    assert submerge.transferred_threshold(summary, "vpr", "sim-strong")["threshold"] == row["threshold_from_all"]
    session = tmp_path / "demo" / "data" / "session-1"
    files = dict(slam=session / "slam.txt", gt=session / "gt.txt")
    desc = session / "descriptors" / "sim-strong.npy"
    cli_doc, _ = cli_json(cli, "join", "--slam", files["slam"], "--gt", files["gt"], "--descriptors",
                          f"sim-strong={desc}", "--rule", "vpr", "--threshold-from", summary,
                          "--held-out", "session-1", "--out", tmp_path / "cli")
    result = submerge.join(files["slam"], files["gt"], {"sim-strong": desc}, rule="vpr",
                           threshold_from=summary, held_out="session-1", progress=False)
    assert result == cli_doc
    for wrong in (dict(threshold=1.0, threshold_from=summary), dict(), dict(threshold=1.0, held_out="session-1")):
        with pytest.raises(submerge.SubmergeError, match="expected `threshold`, or `threshold_from`"):
            submerge.join(files["slam"], rule="time", progress=False, **wrong)
    # two descriptors, or none for a rule that needs one: said before the summary is read
    missing = tmp_path / "missing.json"
    with pytest.raises(submerge.SubmergeError, match="expected one method, found 2"):
        two = {"a": desc, "b": desc}
        submerge.join(files["slam"], descriptors=two, rule="vpr", threshold_from=missing, progress=False)
    with pytest.raises(submerge.SubmergeError, match="needs descriptors"):
        submerge.join(files["slam"], rule="vpr", threshold_from=missing, progress=False)
    with pytest.raises(submerge.SubmergeError, match="session-9"):
        submerge.transferred_threshold(summary, "vpr", "sim-strong", held_out="session-9")
    with pytest.raises(submerge.SubmergeError, match="missing.json"):
        submerge.transferred_threshold(tmp_path / "missing.json", "vpr")
