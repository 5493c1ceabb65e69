"""One call split into shards on any ``concurrent.futures.Executor``: a
``ProcessPoolExecutor``, a ``dask.distributed.Client``, ``submitit.AutoExecutor`` (Slurm),
or Ray through its ``concurrent.futures`` adapter.

A task is :func:`run_shard` on a request (JSON text: paths and options, a few kilobytes),
a shard number and the path of its partial file: nothing large is pickled, and every worker
memory-maps the same input files (on a filesystem they share). Arrays given in memory are
written once to ``scratch_dir`` first. The partials are merged here, in this process, into
the document of one process, byte for byte. A task that fails or whose worker dies is the
engine's to retry: a shard computed again writes the same partial (atomically).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import uuid
from typing import Any, Callable, List, Optional

import numpy as np

from . import _native


def run_shard(request: str, index: int, count: int, partial: str, threads: Optional[int] = None) -> str:
    """Computes shard ``index`` of ``count`` of ``request`` into the file ``partial``;
    returns its path. A module-level function on plain values, so that every engine can
    pickle it."""
    _native.run_shard(request, index, count, partial, threads)
    return partial


def default_shards(executor: Any) -> int:
    """The executor's workers x 4 (Dask: its workers' threads; else ``_max_workers``, else
    the CPU count)."""
    workers = None
    info = getattr(executor, "scheduler_info", None)
    if callable(info):  # dask.distributed.Client
        try:
            workers = sum(w.get("nthreads", 1) for w in info()["workers"].values())
        except Exception:  # noqa: BLE001  (a client not connected yet)
            workers = None
    if not workers:
        workers = getattr(executor, "_max_workers", None)
    return 4 * max(1, int(workers or os.cpu_count() or 1))


def as_path(value: Any, scratch: "Scratch", name: str) -> Optional[str]:
    """A path as an absolute ``str`` (workers may run elsewhere); an array written to the
    scratch folder as ``.npy``; ``None`` as ``None``."""
    if value is None:
        return None
    if isinstance(value, (str, os.PathLike)):
        return os.path.abspath(os.fspath(value))
    return scratch.save(np.asarray(value), name)


class Scratch:
    """The folder of one call's arrays given in memory and partials: a new folder inside
    ``scratch_dir``, or under the current directory (which a cluster's workers see when it
    is on their shared filesystem); removed when the call ends."""

    def __init__(self, scratch_dir: Any = None):
        parent = os.getcwd() if scratch_dir is None else os.path.abspath(os.fspath(scratch_dir))
        os.makedirs(parent, exist_ok=True)
        self.dir = tempfile.mkdtemp(prefix=".submerge-shards-", dir=parent)
        self.count = 0

    def save(self, array: np.ndarray, name: str) -> str:
        self.count += 1
        safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in name)
        path = os.path.join(self.dir, f"{self.count:03d}-{safe}.npy")
        np.save(path, np.ascontiguousarray(array), allow_pickle=False)
        return path

    def close(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


def run(executor: Any, request: str, shards: Optional[int], scratch: Scratch, threads: Optional[int], merge: Callable[[List[str]], Any]) -> Any:
    """Runs every shard of ``request`` on ``executor`` and merges their partials."""
    count = default_shards(executor) if shards is None else int(shards)
    if count < 1:
        raise _native.SubmergeError(f"`shards`: expected a positive number of shards, found {shards}")
    run_id = uuid.uuid4().hex[:12]
    paths = [os.path.join(scratch.dir, f"{run_id}-{i}.part") for i in range(count)]
    futures = [executor.submit(run_shard, request, i, count, p, threads) for i, p in enumerate(paths)]
    try:
        done = [f.result() for f in futures]
    except BaseException:
        for f in futures:  # the first failure ends the call: the others need not run on
            f.cancel()
        raise
    return merge(done)
