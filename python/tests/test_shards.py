"""Shards on the engines users have: `executor=` with a ProcessPoolExecutor and with a real
Dask LocalCluster (2 worker processes on loopback), whose merged result is the unsharded
document byte for byte for 1, 2 and 7 shards, also when a worker is killed mid-run."""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import submerge
from conftest import oracle, random_run


# The engines' extras of the package (`pip install .[dask]`, `.[submitit]`, `.[ray]`).
EXTRA = {"distributed": ".[dask]", "submitit": ".[submitit]", "ray": ".[ray]"}


def benchmark(tmp_path, n_db=3001, n_q=80, dim=32, seed=0):
    """Unit float32 descriptors and positions in a 60 m square, as arrays and files."""
    rng = np.random.default_rng(seed)

    def rows(n):
        x = rng.standard_normal((n, dim)).astype(np.float32)
        return x / np.linalg.norm(x, axis=1, keepdims=True)

    arrays = {"db": rows(n_db), "q": rows(n_q), "db_pos": rng.uniform(0, 60, (n_db, 2)), "q_pos": rng.uniform(0, 60, (n_q, 2))}
    paths = {}
    for name, a in arrays.items():
        paths[name] = tmp_path / f"{name}.npy"
        np.save(paths[name], a)
    return arrays, paths


def vpr(inputs, **kw):
    return submerge.vpr_eval(
        database={"m": inputs["db"]}, queries=inputs["q"], db_positions=inputs["db_pos"],
        query_positions=inputs["q_pos"], radius=6, progress=False, **kw
    )


@pytest.fixture(scope="module")
def pool():
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as p:
        yield p


def test_vpr_eval_on_a_process_pool_is_the_unsharded_document(pool, tmp_path):
    arrays, paths = benchmark(tmp_path)
    for kw in ({}, {"mode": "single"}, {"metric": "euclidean", "recall_values": (1, 3, 50)}):
        whole = vpr(paths, **kw)
        for shards in (1, 2, 7):
            for inputs in (paths, arrays):
                sharded = vpr(inputs, executor=pool, shards=shards, **kw)
                assert sharded._native.json() == whole._native.json(), (kw, shards)
                for name, p in whole.predictions["m"].items():
                    assert np.array_equal(sharded.predictions["m"][name], p)
    assert not [p for p in os.listdir(".") if p.startswith(".submerge-shards-")]


def test_vpr_eval_with_a_ground_truth_matrix_on_a_process_pool_is_the_unsharded_document(pool, tmp_path):
    arrays, paths = benchmark(tmp_path, n_db=400, n_q=30)
    rng = np.random.default_rng(3)
    gt = rng.random((30, 400)) < 0.01  # queries x database, the default layout
    soft = gt | (rng.random((30, 400)) < 0.02)
    for kw in ({}, {"gt_soft": soft, "mode": "single"}):
        whole = submerge.vpr_eval(database={"m": arrays["db"]}, queries=arrays["q"], gt=gt, progress=False, **kw)
        for shards in (2, 7):
            sharded = submerge.vpr_eval(database={"m": arrays["db"]}, queries=arrays["q"], gt=gt, progress=False,
                                        executor=pool, shards=shards, scratch_dir=tmp_path, **kw)
            assert sharded.to_json() == whole.to_json(), (kw.keys(), shards)


def test_evaluate_on_a_process_pool_is_the_unsharded_document(pool, tmp_path):
    run = random_run(3, frames=2500, submaps=9, dim=24)
    files = run.write(tmp_path)
    whole = submerge.evaluate(files["slam"], files["gt"], {"net": files["desc"]}, progress=False)
    for shards in (1, 2, 7):
        for desc in (files["desc"], run.descriptors):
            sharded = submerge.evaluate(
                files["slam"], files["gt"], {"net": desc}, executor=pool, shards=shards,
                scratch_dir=tmp_path / "scratch", progress=False,
            )
            assert sharded.to_json() == whole.to_json(), shards
            # the frame pairs behind S_vpr, which the document does not show
            assert np.array_equal(sharded.s_vpr_frames("net"), whole.s_vpr_frames("net"), equal_nan=True)


def test_vpr_eval_sequence_on_a_process_pool_is_the_unsharded_document(pool, tmp_path):
    run = random_run(6, frames=1500, submaps=5, dim=16)
    files = run.write(tmp_path)
    kw = dict(slam=files["slam"], gt=files["gt"], exclude_window=5.0, progress=False)
    whole = submerge.vpr_eval(descriptors={"net": files["desc"]}, **kw)
    for shards in (1, 2, 7):
        for desc in (files["desc"], run.descriptors):
            sharded = submerge.vpr_eval(descriptors={"net": desc}, executor=pool, shards=shards, **kw)
            assert sharded.to_json() == whole.to_json(), shards


def test_sharded_calls_take_their_keywords_as_the_unsharded_ones(pool, tmp_path):
    arrays, paths = benchmark(tmp_path, n_db=300, n_q=20)
    kw = dict(queries=paths["q"], db_positions=arrays["db_pos"].tolist(),
              query_positions=paths["q_pos"], radius=6, progress=False)
    whole = submerge.vpr_eval(database=str(paths["db"]), **kw)
    assert whole.to_json() == submerge.vpr_eval(database=str(paths["db"]), executor=pool, shards=2, **kw).to_json()
    run = random_run(8)
    files = run.write(tmp_path / "run")
    ints = np.rint(run.descriptors * 10).astype(np.int32)
    whole = submerge.evaluate(files["slam"], files["gt"], [("a", files["desc"]), ("b", ints)], progress=False)
    sharded = submerge.evaluate(files["slam"], files["gt"], [("a", files["desc"]), ("b", ints)],
                                executor=pool, shards=3, scratch_dir=tmp_path / "s", progress=False)
    assert sharded.to_json() == whole.to_json()
    assert os.listdir(tmp_path / "s") == []  # the call's own folder is gone


def test_sharded_calls_refuse_what_they_cannot_split(pool, tmp_path):
    arrays, paths = benchmark(tmp_path, n_db=50, n_q=5)
    with pytest.raises(submerge.SubmergeError, match="give it without similarity"):
        submerge.vpr_eval(np.eye(3), np.eye(3, dtype=bool), executor=pool)
    with pytest.raises(submerge.SubmergeError, match="`gt`: the similarity matrices need a ground truth"):
        submerge.vpr_eval(database={"m": arrays["db"]}, queries=arrays["q"], executor=pool)
    with pytest.raises(submerge.SubmergeError, match="`shards`: expected a positive number"):
        vpr(paths, executor=pool, shards=0)
    run = random_run(4)
    with pytest.raises(submerge.SubmergeError, match="`slam`: with `executor`, expected a path"):
        submerge.evaluate(run.trajectory(), run.gt(), {"net": run.descriptors}, executor=pool)


@pytest.fixture(scope="module")
def dask_client():
    distributed = oracle("distributed", EXTRA["distributed"])
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=50,
    )
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_vpr_eval_and_evaluate_on_a_dask_cluster(dask_client, tmp_path):
    _, paths = benchmark(tmp_path)
    whole = vpr(paths)
    for shards in (1, 2, 7):
        assert vpr(paths, executor=dask_client, shards=shards, threads=1)._native.json() == whole._native.json()
    assert vpr(paths, executor=dask_client)._native.json() == whole._native.json()  # workers x 4
    run = random_run(5, frames=2000, submaps=8, dim=16)
    files = run.write(tmp_path / "run")
    whole = submerge.evaluate(files["slam"], files["gt"], {"net": files["desc"]}, progress=False)
    sharded = submerge.evaluate(files["slam"], files["gt"], {"net": run.descriptors}, executor=dask_client, shards=7, progress=False)
    assert sharded.to_json() == whole.to_json()


def test_a_dask_worker_killed_mid_run_still_gives_the_document(dask_client, tmp_path):
    _, paths = benchmark(tmp_path, n_db=60_000, n_q=300, dim=64)
    whole = vpr(paths)
    scratch = tmp_path / "scratch"
    result = {}
    call = threading.Thread(
        target=lambda: result.update(r=vpr(paths, executor=dask_client, shards=24, threads=1, scratch_dir=scratch))
    )
    call.start()
    deadline = time.time() + 120
    while time.time() < deadline and not (scratch.exists() and any(scratch.rglob("*.part"))):
        time.sleep(0.02)
    pids = dask_client.run(os.getpid)
    victim = sorted(pids.values())[0]
    assert call.is_alive(), "the run ended before the worker could be killed: make it longer"
    os.kill(victim, signal.SIGKILL)  # the nanny starts a new worker; Dask runs its tasks again
    call.join(300)
    assert "r" in result, "the sharded call did not finish"
    assert result["r"]._native.json() == whole._native.json()
    assert dask_client.run(os.getpid) != pids  # a worker was replaced


EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "..", "examples")


def pitts_like(tmp_path):
    """A benchmark in Patch-NetVLAD's layout: db.npy, queries.npy, positions.npz."""
    arrays, _ = benchmark(tmp_path, n_db=2000, n_q=60)
    data = tmp_path / "data"
    data.mkdir()
    np.save(data / "db.npy", arrays["db"])
    np.save(data / "queries.npy", arrays["q"])
    np.savez(data / "positions.npz", utmDb=arrays["db_pos"], utmQ=arrays["q_pos"], posDistThr=6.0)
    return data


def test_the_readme_slurm_array_gives_the_unsharded_document(cli, tmp_path):
    import subprocess

    data = pitts_like(tmp_path)
    script = os.path.join(EXAMPLES, "slurm", "vpr_eval.sbatch")
    binary = os.path.dirname(str(cli("--version").args[0]))
    env = dict(os.environ, PATH=f"{binary}:{os.environ['PATH']}", DATA=str(data), SLURM_ARRAY_TASK_COUNT="5")
    for task in range(5):  # as Slurm runs the array's tasks, in any order
        subprocess.run(["bash", script], cwd=tmp_path, env=dict(env, SLURM_ARRAY_TASK_ID=str(4 - task)), check=True)
    parts = sorted(str(p) for p in (tmp_path / "parts").iterdir())
    cli("merge", *parts, "--json", tmp_path / "merged.json")
    cli("vpr-eval", "--database", f"method={data}/db.npy", "--queries", data / "queries.npy",
        "--positions", data / "positions.npz", "--json", tmp_path / "whole.json")
    assert (tmp_path / "merged.json").read_bytes() == (tmp_path / "whole.json").read_bytes()


@pytest.mark.parametrize("engine,script", [("distributed", "dask_vpr_eval.py"), ("ray", "ray_vpr_eval.py")])
def test_the_readme_engine_examples_give_the_unsharded_document(cli, tmp_path, engine, script):
    import subprocess
    import sys

    oracle(engine, EXTRA[engine])
    data = pitts_like(tmp_path)
    out = tmp_path / "sharded.json"
    subprocess.run([sys.executable, os.path.join(EXAMPLES, script), str(data), str(out)], cwd=tmp_path, check=True, capture_output=True)
    cli("vpr-eval", "--database", f"method={data}/db.npy", "--queries", data / "queries.npy",
        "--positions", data / "positions.npz", "--json", tmp_path / "whole.json")
    assert out.read_bytes() == (tmp_path / "whole.json").read_bytes()


def test_submitit_jobs_give_the_unsharded_document(tmp_path):
    # submitit's local executor runs each job as its own process, as Slurm would
    submitit = oracle("submitit", EXTRA["submitit"])
    inputs, _ = benchmark(tmp_path, n_db=1500, n_q=40)
    whole = vpr(inputs)
    executor = submitit.AutoExecutor(folder=tmp_path / "jobs", cluster="local")
    executor.update_parameters(timeout_min=10)
    for shards in (1, 3):
        sharded = vpr(inputs, executor=executor, shards=shards, scratch_dir=tmp_path)
        assert sharded.to_json() == whole.to_json(), shards


def test_the_readme_shows_the_examples_as_they_are():
    readme = open(os.path.join(EXAMPLES, "..", "README.md")).read()
    for name in ("slurm/vpr_eval.sbatch", "dask_vpr_eval.py", "ray_vpr_eval.py"):
        body = open(os.path.join(EXAMPLES, name)).read()
        assert body.strip() in readme, f"README.md does not show examples/{name} as it is"


def folder(path):
    """Every file under `path` by relative name, with its bytes."""
    return {
        os.path.relpath(os.path.join(d, f), path): open(os.path.join(d, f), "rb").read()
        for d, _, files in os.walk(path)
        for f in files
    }


def test_report_on_a_process_pool_and_on_dask_is_the_unsharded_folder(cli, pool, dask_client, tmp_path):
    cli("simulate", "--out", tmp_path / "data", "--sessions", "3", "--fps", "1", "--min-minutes", "10", "--max-minutes", "12")
    config = tmp_path / "data" / "experiments.toml"
    whole = submerge.report(config, tmp_path / "whole", progress=False)
    assert len(whole["datasets"]) == 3
    cli("report", "--config", config, "--out", tmp_path / "cli")
    expected = folder(tmp_path / "cli")
    assert folder(tmp_path / "whole") == expected
    for executor, shards in ((pool, 2), (pool, 7), (dask_client, 3)):
        out = tmp_path / f"sharded-{shards}"
        submerge.report(config, out, executor=executor, shards=shards, progress=False)
        assert folder(out) == expected, shards
