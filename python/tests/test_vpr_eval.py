"""`submerge.vpr_eval` in its three forms: the CLI's documents, and the VPR tutorial's
numbers on the real Corridor matrices."""

import numpy as np
import pytest

import submerge
from conftest import cli_json, random_run, shared


def test_corridor_gives_the_cli_document_and_the_tutorial_numbers(cli):
    scores = shared("vpr-corridor", "scores", "NetVLAD.npy")
    gt = shared("vpr-corridor", "ground_truth.csv")
    doc, text = cli_json(cli, "vpr-eval", "--similarity", scores, "--gt", gt, "--thresholds", "100")
    by_path = submerge.vpr_eval(scores, gt, thresholds=100, progress=False)
    by_array = submerge.vpr_eval({"NetVLAD": np.load(scores)}, gt, thresholds=100, progress=False)
    assert by_path == doc and by_array == doc
    assert by_array["auc"] == pytest.approx(0.3358, abs=5e-5)
    assert by_array["r_at_100p"] == pytest.approx(0.0182, abs=5e-5)
    single = submerge.vpr_eval(np.load(scores), gt, mode="single", thresholds=100, progress=False)
    assert single["auc"] == pytest.approx(0.5561, abs=5e-5)
    assert [single["recall_at_k"][k] for k in ("1", "5", "10")] == pytest.approx([0.6757, 0.9369, 0.9910], abs=5e-5)


def test_every_corridor_method_at_once(cli):
    folder = shared("vpr-corridor", "scores")
    gt = shared("vpr-corridor", "ground_truth.csv")
    paths = sorted(folder.glob("*.npy"))
    args = [a for p in paths for a in ("--similarity", f"{p.stem}={p}")]
    doc, _ = cli_json(cli, "vpr-eval", *args, "--gt", gt)
    arrays = {p.stem: np.load(p) for p in paths}
    result = submerge.vpr_eval(arrays, gt, progress=False)
    assert result == doc
    assert set(result.curves) == set(arrays)
    # the curve arrays are the document's points
    first = result["methods"][0]
    pts = result.curves[first["name"]]
    assert pts[:, 1].tolist() == [p["precision"] for p in first["curve"]]


def test_a_boolean_ground_truth_matrix_is_the_csv(cli, tmp_path):
    rng = np.random.default_rng(1)
    s = rng.normal(size=(30, 40))  # 30 queries x 40 database images
    truth = np.zeros((30, 40), dtype=bool)
    for q in range(30):
        truth[q, [q, q + 1, (q * 7) % 40]] = True
    csv = tmp_path / "gt.csv"
    csv.write_text("query,matching_references\n" + "".join(
        f"{q},{' '.join(map(str, np.flatnonzero(truth[q])))}\n" for q in range(30)))
    np.save(tmp_path / "s.npy", s)
    doc, _ = cli_json(cli, "vpr-eval", "--similarity", tmp_path / "s.npy", "--gt", csv, "--mode", "single")
    assert submerge.vpr_eval({"s": s}, truth, mode="single", progress=False) == doc
    assert submerge.vpr_eval({"s": s.T}, truth.T, layout="db-by-query", mode="single", progress=False) == doc
    assert submerge.vpr_eval({"s": -s}, csv, distance=True, mode="single", progress=False) == doc
    assert submerge.vpr_eval(s, truth, mode="single", progress=False)["name"] == "similarity"
    with pytest.raises(submerge.SubmergeError, match="`gt`"):
        submerge.vpr_eval(s, truth[:, :-1], progress=False)


def test_database_and_queries_from_arrays_and_files(cli, tmp_path):
    rng = np.random.default_rng(2)
    db = rng.normal(size=(25, 8)).astype(np.float32)
    q = (db[:20] + 0.3 * rng.normal(size=(20, 8))).astype(np.float32)
    truth = np.zeros((20, 25), dtype=bool)
    truth[np.arange(20), np.arange(20)] = True
    np.save(tmp_path / "gt.npy", truth)
    np.save(tmp_path / "db.npy", db)
    np.save(tmp_path / "q.npy", q)
    doc, _ = cli_json(cli, "vpr-eval", "--database", f"m={tmp_path / 'db.npy'}", "--queries", tmp_path / "q.npy", "--gt", tmp_path / "gt.npy")
    assert submerge.vpr_eval(database={"m": db}, queries=q, gt=truth, progress=False) == doc
    assert submerge.vpr_eval(database={"m": tmp_path / "db.npy"}, queries=[tmp_path / "q.npy"], gt=tmp_path / "gt.npy", progress=False) == doc


def test_the_sequence_form_from_arrays_and_files(cli, tmp_path):
    run = random_run(3, frames=150, submaps=4)
    files = run.write(tmp_path)
    flags = ["--exclude-window", "5", "--eps-dist", "8"]
    doc, _ = cli_json(cli, "vpr-eval", "--slam", files["slam"], "--gt", files["gt"], "--descriptors", f"d={files['desc']}", *flags)
    by_array = submerge.vpr_eval(slam=run.trajectory(), gt=run.gt(), descriptors={"d": run.descriptors},
                                 exclude_window=5, eps_dist=8, progress=False)
    assert by_array == doc
    by_path = submerge.vpr_eval(slam=files["slam"], gt=files["gt"], descriptors={"d": files["desc"]},
                                exclude_window=5, eps_dist=8, progress=False)
    assert by_path == doc


def test_the_figure_is_written(tmp_path):
    rng = np.random.default_rng(4)
    r = submerge.vpr_eval(rng.normal(size=(10, 12)), np.eye(10, 12, dtype=bool), progress=False)
    r.write_plot(tmp_path / "pr.svg")
    assert (tmp_path / "pr.svg").read_text().startswith("<svg")
    r.write_plot(tmp_path / "pr.pdf")
    pdf = (tmp_path / "pr.pdf").read_bytes()
    assert pdf.startswith(b"%PDF") and b"/FontFile2" in pdf
    r.write_plot(tmp_path / "pr.png", dpi=100)
    png = (tmp_path / "pr.png").read_bytes()
    width = int.from_bytes(png[16:20], "big")
    assert width == 350  # 3.5 in at 100 dpi
    with pytest.raises(submerge.SubmergeError):
        r.write_plot(tmp_path / "pr.gif")
    for bad in (10, -1, 2**40):
        with pytest.raises(submerge.SubmergeError, match="dpi"):
            r.write_plot(tmp_path / "pr.png", dpi=bad)


def test_forms_missing_a_part_are_refused_by_name():
    run = random_run(6, frames=80, submaps=4)
    t, g, d = run.trajectory(), run.gt(), {"d": run.descriptors}
    cases = [
        (dict(slam=t, descriptors=d), "`gt`: the sequence form needs the ground truth of `slam`"),
        (dict(slam=t, gt=g, descriptors=d, query_slam=t), "`query_slam` needs `query_gt`"),
        (dict(slam=t, gt=g, descriptors=d, query_slam=t, query_gt=g, query_descriptors=[run.descriptors] * 2),
         "`query_descriptors`: expected one per `descriptors` method (1), found 2"),
        (dict(similarity=np.eye(3)), "`gt`: the similarity matrices need a ground truth"),
        (dict(database={"a": np.eye(3)}, queries=[np.eye(3)] * 2, gt=np.eye(3, dtype=bool)),
         "`database` and `queries`: expected one query file per database file, found 1 and 2"),
    ]
    for keywords, text in cases:
        with pytest.raises(submerge.SubmergeError) as e:
            submerge.vpr_eval(progress=False, **keywords)
        assert str(e.value) == text
