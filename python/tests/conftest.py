"""Shared helpers of the Python tests: the command-line binary (to compare with), random
runs written to disk or kept as arrays, the real data of `../shared/data`, and `oracle`:
what a test compares with, a skip when it is missing, a failure under
SUBMERGE_REQUIRE_ORACLES (which `.ci/run` sets)."""

from __future__ import annotations

import importlib
import json
import os
import pathlib
import subprocess
from dataclasses import dataclass

import numpy as np
import pytest

import submerge

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data"


def missing_oracle(what: str):
    """What a test compares with is missing (`what` says which, and how to get it): a skip
    with that reason (`pytest -rs` lists them), a failure under SUBMERGE_REQUIRE_ORACLES."""
    # The test (or, at import, none: pytest names the module), as the Rust tests' skips do.
    test = os.environ.get("PYTEST_CURRENT_TEST", "").split(" ")[0]
    what = f"{test}: {what}" if test else what
    if os.environ.get("SUBMERGE_REQUIRE_ORACLES"):
        pytest.fail(f"SUBMERGE_REQUIRE_ORACLES is set but {what}", pytrace=False)
    pytest.skip(what, allow_module_level=True)


def oracle(module: str, install: str | None = None):
    """Imports the outside implementation `module` (faiss, h5py, dask...), or
    `missing_oracle` saying what to install (`pip install INSTALL`, default the module)."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        error = e
    # (Outside the `except`: a failure then does not print the ImportError chained to it.)
    missing_oracle(f"{module} is not installed (pip install {install or module}): {error}")


def cli_binary() -> pathlib.Path | None:
    """The `submerge` binary: $SUBMERGE_BIN, else target/release or target/debug."""
    env = os.environ.get("SUBMERGE_BIN")
    if env:
        return pathlib.Path(env)
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "submerge"
        if p.exists():
            return p
    return None


@pytest.fixture
def cli():
    """Runs the command line; skips when no binary was built (`cargo build` builds it), fails
    then under SUBMERGE_REQUIRE_ORACLES."""
    binary = cli_binary()
    if binary is None:
        missing_oracle("no submerge binary: run `cargo build` (or set SUBMERGE_BIN) to compare with the CLI")

    def run(*args: str, ok: bool = True) -> subprocess.CompletedProcess:
        p = subprocess.run([str(binary), "--quiet", *map(str, args)], capture_output=True, text=True)
        if ok and p.returncode != 0:
            raise AssertionError(f"submerge {' '.join(map(str, args))} failed: {p.stderr}")
        return p

    return run


def shared(*parts: str) -> pathlib.Path:
    """A file of ../shared/data, or `missing_oracle` saying it is missing."""
    p = SHARED.joinpath(*parts)
    if not p.exists():
        missing_oracle(f"{p} is missing (../shared/data sits beside the project's CI, not in a user's clone)")
    return p


@dataclass
class Run:
    """A random run: frames along a loop driven twice, cut into submaps."""

    times_ns: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    submaps: np.ndarray
    descriptors: np.ndarray

    def trajectory(self) -> submerge.Trajectory:
        return submerge.Trajectory(self.times_ns, self.positions, self.quaternions, self.submaps)

    def gt(self) -> submerge.Trajectory:
        return submerge.Trajectory(self.times_ns, self.positions, self.quaternions)

    def write(self, folder: pathlib.Path) -> dict:
        """Writes slam.txt (tum-submap), gt.txt (TUM) and desc.npy; returns their paths."""
        folder.mkdir(parents=True, exist_ok=True)
        seconds = [f"{t // 10**9}.{t % 10**9:09d}" for t in self.times_ns]
        def numbers(v):
            return " ".join(repr(float(x)) for x in v)

        rows = zip(seconds, self.positions, self.quaternions, self.submaps)
        with open(folder / "slam.txt", "w") as f:
            for s, p, q, m in rows:
                f.write(f"{s} {numbers(p)} {numbers(q)} {m}\n")
        with open(folder / "gt.txt", "w") as f:
            for s, p, q in zip(seconds, self.positions, self.quaternions):
                f.write(f"{s} {numbers(p)} {numbers(q)}\n")
        np.save(folder / "desc.npy", self.descriptors)
        return {"slam": folder / "slam.txt", "gt": folder / "gt.txt", "desc": folder / "desc.npy"}


def random_run(seed: int, frames: int = 120, submaps: int = 6, dim: int = 16, noise: float = 0.3) -> Run:
    """Frames every 0.5 s (with jitter) around a circle of 60 m radius driven one and a half
    times (so that some submaps meet and others do not); submap ids are
    shuffled labels of consecutive pieces; descriptors are random features of the
    position plus noise (float32)."""
    rng = np.random.default_rng(seed)
    lost = 4  # frames lost at each cut: about 20 m without tracking
    total = frames + lost * (submaps - 1)
    steps = rng.integers(300, 700, size=total) * 10**6
    times = np.cumsum(steps).astype(np.int64) + 1_400_000_000 * 10**9
    angle = np.linspace(0.0, 3 * np.pi, total) + rng.normal(0, 0.02, total)
    positions = np.c_[60 * np.cos(angle), 60 * np.sin(angle), rng.normal(0, 0.1, total)]
    yaw = angle + np.pi / 2 + rng.normal(0, 0.25, total)
    quaternions = np.c_[np.zeros(total), np.zeros(total), np.sin(yaw / 2), np.cos(yaw / 2)]
    cuts = np.sort(rng.choice(np.arange(2, frames - 1), size=submaps - 1, replace=False))
    piece = np.searchsorted(cuts, np.arange(frames), side="right")
    # frame k of the run is sample k + lost * (its piece) of the drive
    keep = np.arange(frames) + lost * piece
    labels = rng.permutation(np.arange(submaps) * 3 + 1)[piece]
    basis = rng.normal(size=(2, dim))
    phase = rng.uniform(0, 2 * np.pi, dim)
    positions, quaternions, times = positions[keep], quaternions[keep], times[keep]
    features = np.cos(positions[:, :2] @ basis / 20.0 + phase)
    descriptors = (features + noise * rng.normal(size=(frames, dim))).astype(np.float32)
    return Run(times, positions, quaternions, labels.astype(np.int64), descriptors)


def cli_json(cli, *args: str) -> dict:
    """The `--json` document of a command."""
    out = pathlib.Path(os.environ.get("PYTEST_TMP", "/tmp")) / f"submerge-cli-{os.getpid()}.json"
    cli(*args, "--json", out)
    text = out.read_text()
    out.unlink()
    return json.loads(text), text
