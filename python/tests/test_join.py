"""`submerge.join`: the CLI's document and files, and the joined trajectories as arrays."""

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
