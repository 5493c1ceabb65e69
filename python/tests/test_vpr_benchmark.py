"""The VPR benchmark form (database and queries with positions) from Python: arrays and
files give the command line's document, the predictions come back as arrays, R@N equals
faiss' IndexFlatL2 with scikit-learn's radius_neighbors, and bad input is refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

import submerge
from conftest import oracle


def benchmark(tmp_path, n_db=400, n_q=60, dim=32, seed=0):
    """Unit float32 descriptors, positions in a 60 m square, written to `tmp_path` too."""
    rng = np.random.default_rng(seed)

    def rows(n):
        x = rng.standard_normal((n, dim)).astype(np.float32)
        return x / np.linalg.norm(x, axis=1, keepdims=True)

    db, q = rows(n_db), rows(n_q)
    db_pos = rng.uniform(0, 60, (n_db, 2))
    q_pos = rng.uniform(0, 60, (n_q, 2))
    for name, a in [("db", db), ("q", q), ("db_pos", db_pos), ("q_pos", q_pos)]:
        np.save(tmp_path / f"{name}.npy", a)
    return db, q, db_pos, q_pos


def test_arrays_and_files_give_the_cli_document(cli, tmp_path):
    db, q, db_pos, q_pos = benchmark(tmp_path)
    out = tmp_path / "cli.json"
    cli("vpr-eval", "--database", f"m={tmp_path / 'db.npy'}", "--queries", tmp_path / "q.npy",
        "--db-positions", tmp_path / "db_pos.npy", "--query-positions", tmp_path / "q_pos.npy",
        "--radius", "6", "--json", out, "--predictions", tmp_path / "cli.npz")
    want = json.loads(out.read_text())
    from_arrays = submerge.vpr_eval(database={"m": db}, queries=q, db_positions=db_pos,
                                    query_positions=q_pos, radius=6, progress=False)
    from_files = submerge.vpr_eval(database={"m": tmp_path / "db.npy"}, queries=tmp_path / "q.npy",
                                   db_positions=tmp_path / "db_pos.npy",
                                   query_positions=str(tmp_path / "q_pos.npy"), radius=6.0,
                                   progress=False)
    assert dict(from_arrays) == want
    assert dict(from_files) == want
    assert want["radius"] == 6 and want["queries"] == 60
    assert list(want["recall_at_n"]) == ["1", "5", "10", "20"]
    # the predictions: the arrays of the CLI's .npz
    p = from_arrays.predictions["m"]
    npz = np.load(tmp_path / "cli.npz")
    for key in ("predictions", "distances", "positives", "first_positive_rank"):
        np.testing.assert_array_equal(p[key], npz[key])
    assert p["predictions"].shape == (60, 20) and p["predictions"].dtype == np.int64
    # R@N from the ranks of the first positives
    r = p["first_positive_rank"]
    for n, v in want["recall_at_n"].items():
        assert v == np.mean((r >= 1) & (r <= int(n)))
    from_arrays.write_predictions(tmp_path / "py.npz")
    np.testing.assert_array_equal(np.load(tmp_path / "py.npz")["distances"], npz["distances"])
    assert "R@1" in from_arrays.table()


def test_recall_equals_faiss_and_scikit_learn(tmp_path):
    faiss = oracle("faiss", "faiss-cpu")
    neighbors = oracle("sklearn.neighbors", "scikit-learn")
    db, q, _, _ = benchmark(tmp_path, n_db=3000, n_q=200, dim=48, seed=3)
    rng = np.random.default_rng(4)
    # integer positions on a street grid (Patch-NetVLAD's Nordland stores integers): many
    # database images exactly at the radius
    db_pos = rng.integers(0, 80, (3000, 2))
    q_pos = rng.integers(0, 80, (200, 2))
    index = faiss.IndexFlatL2(db.shape[1])
    index.add(db)
    _, predictions = index.search(q, 20)
    knn = neighbors.NearestNeighbors(n_jobs=-1).fit(db_pos)
    positives = knn.radius_neighbors(q_pos, radius=10, return_distance=False)
    want = {}
    for n in (1, 5, 10, 20):
        hits = [np.any(np.isin(predictions[i, :n], positives[i])) for i in range(len(q))]
        want[str(n)] = float(np.sum(hits)) / len(q)
    for metric in ("euclidean", "cosine"):
        ev = submerge.vpr_eval(database={"m": db}, queries=q, db_positions=db_pos,
                               query_positions=q_pos, radius=10, metric=metric, progress=False)
        assert ev["recall_at_n"] == want, metric
        np.testing.assert_array_equal(ev.predictions["m"]["predictions"], predictions)
        np.testing.assert_array_equal(ev.predictions["m"]["positives"], [len(p) for p in positives])
        assert ev["queries_without_positive"] == sum(len(p) == 0 for p in positives)


def test_a_patch_netvlad_archive_and_its_radius(tmp_path):
    db, q, db_pos, q_pos = benchmark(tmp_path)
    np.savez(tmp_path / "gt.npz", utmDb=db_pos, utmQ=q_pos, posDistThr=7)
    a = submerge.vpr_eval(database={"m": db}, queries=q, positions=tmp_path / "gt.npz", progress=False)
    b = submerge.vpr_eval(database={"m": db}, queries=q, db_positions=db_pos, query_positions=q_pos,
                          radius=7, progress=False)
    assert dict(a) == dict(b) and a["radius"] == 7


def test_bad_positions_are_refused_by_name(tmp_path):
    db, q, db_pos, q_pos = benchmark(tmp_path)
    call = lambda **kw: submerge.vpr_eval(database={"m": db}, queries=q, progress=False, **kw)
    with pytest.raises(submerge.SubmergeError, match="400 descriptor rows but `db_positions` gives 399"):
        call(db_positions=db_pos[:-1], query_positions=q_pos)
    bad = db_pos.copy()
    bad[5, 0] = np.nan
    with pytest.raises(submerge.SubmergeError, match="row 5: expected finite coordinates"):
        call(db_positions=bad, query_positions=q_pos)
    with pytest.raises(submerge.SubmergeError, match="`radius`"):
        call(db_positions=db_pos, query_positions=q_pos, radius=0)
    with pytest.raises(submerge.SubmergeError, match="go together"):
        call(db_positions=db_pos)
    with pytest.raises(submerge.SubmergeError, match="`recall_values`"):
        call(db_positions=db_pos, query_positions=q_pos, recall_values=[0])
    with pytest.raises(ValueError, match="no query has a database image within 25"):
        call(db_positions=db_pos, query_positions=q_pos + 1e4)
