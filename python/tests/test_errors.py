"""Bad input raises `SubmergeError` (a `ValueError`) with the CLI's one line; mutated files
and arrays never reach Python as a `PanicException`; long calls release the GIL and stop
on Ctrl-C."""

import os
import signal
import threading
import time

import numpy as np
import pytest

import submerge
from conftest import random_run


def message(fn, *args, **kwargs) -> str:
    with pytest.raises(submerge.SubmergeError) as e:
        fn(*args, progress=False, **kwargs)
    assert isinstance(e.value, ValueError)
    text = str(e.value)
    assert "\n" not in text.strip(), text
    return text


def test_messages_are_the_cli_lines(cli, tmp_path):
    files = random_run(1).write(tmp_path)
    missing = tmp_path / "nope.csv"
    p = cli("evaluate", "--slam", files["slam"], "--gt", missing, ok=False)
    py = message(submerge.evaluate, files["slam"], missing)
    assert p.stderr.strip() == f"error: {py}"
    p = cli("evaluate", "--slam", files["slam"], "--gt", files["gt"], "--gt-format", "kitti", ok=False)
    py = message(submerge.evaluate, files["slam"], files["gt"], gt_format="kitti")
    assert p.stderr.strip() == f"error: {py}" and "expected 12 numbers" in py


def test_errors_are_caught_the_usual_way(tmp_path):
    files = random_run(1).write(tmp_path)
    missing = tmp_path / "nope.csv"
    # a missing file is a FileNotFoundError (an OSError), and still a SubmergeError
    with pytest.raises(FileNotFoundError) as e:
        submerge.evaluate(files["slam"], missing, progress=False)
    assert isinstance(e.value, submerge.SubmergeError) and isinstance(e.value, OSError)
    assert isinstance(e.value, submerge.SubmergeFileNotFoundError)
    assert e.value.path == str(missing) and str(missing) in str(e.value)
    # a bad keyword value is a ValueError naming the keyword
    run = random_run(2)
    t, g, d = run.trajectory(), run.gt(), run.descriptors
    for kwargs, keyword in [
        (dict(eps_dist=-1), "eps_dist"),
        (dict(metric="cosin"), "metric"),
        (dict(rules=["vrp"]), "rules"),
        (dict(threads=0), "threads"),
    ]:
        with pytest.raises(ValueError) as e:
            submerge.evaluate(t, g, {"d": d}, progress=False, **kwargs)
        assert isinstance(e.value, submerge.SubmergeParameterError), (kwargs, type(e.value))
        assert isinstance(e.value, submerge.SubmergeError)
        assert e.value.keyword == keyword and f"`{keyword}`" in str(e.value)
        assert keyword in e.value.keywords
    # keywords that do not go together name the one to change first
    with pytest.raises(submerge.SubmergeParameterError) as e:
        submerge.evaluate(t, g, rules=["vpr"], progress=False)
    assert e.value.keyword == "descriptors" and "need descriptors" in str(e.value)
    # malformed data stays a plain SubmergeError (a ValueError), not an OSError
    with pytest.raises(submerge.SubmergeError) as e:
        submerge.evaluate(files["slam"], files["gt"], gt_format="kitti", progress=False)
    assert isinstance(e.value, ValueError) and not isinstance(e.value, OSError)
    assert e.value.path == str(files["gt"])
    # the classes are exported, in the hierarchy their names promise
    assert issubclass(submerge.SubmergeInternalError, RuntimeError)
    assert issubclass(submerge.SubmergeInternalError, submerge.SubmergeError)
    assert issubclass(submerge.SubmergeOSError, OSError)
    for name in ("SubmergeFileNotFoundError", "SubmergeOSError", "SubmergeParameterError", "SubmergeInternalError"):
        assert name in submerge.__all__ and getattr(submerge, name).__module__ == "submerge"


def test_mistakes_users_make_are_named():
    run = random_run(2)
    t, g = run.trajectory(), run.gt()
    d = run.descriptors
    assert "expected one descriptor row per trajectory frame" in message(submerge.evaluate, t, g, {"d": d[:-3]})
    nan = d.copy()
    nan[4, 2] = np.nan
    assert "row 4, column 2" in message(submerge.evaluate, t, g, {"d": nan})
    assert "N x D" in message(submerge.evaluate, t, g, {"d": d[:, 0]})
    assert "complex" in message(submerge.evaluate, t, g, {"d": d.astype(np.complex64)})
    assert "`metric`" in message(submerge.evaluate, t, g, {"d": d}, metric="cosin")

    class OnTheGpu:  # what a CUDA tensor does when NumPy asks for its values
        def __array__(self, *args, **kwargs):
            raise TypeError("can't convert cuda:0 device type tensor to numpy")

    assert "tensor.detach().cpu().numpy()" in message(submerge.evaluate, t, g, {"d": OnTheGpu()})
    assert "`eps_dist`" in message(submerge.evaluate, t, g, {"d": d}, eps_dist=-1)
    assert "`threads`" in message(submerge.evaluate, t, g, {"d": d}, threads=0)
    assert "`rules`" in message(submerge.evaluate, t, g, {"d": d}, rules=["vrp"])
    assert "need descriptors" in message(submerge.evaluate, t, g, rules=["vpr"])
    # seconds given where nanoseconds were meant: the clocks do not meet
    shifted = submerge.Trajectory(run.times_ns // 10**9, run.positions, run.quaternions)
    assert "another clock or unit" in message(submerge.evaluate, t, shifted) or "covers none" in message(
        submerge.evaluate, t, shifted
    )
    one = submerge.Trajectory(run.times_ns, run.positions, run.quaternions, np.zeros(len(run.times_ns), np.int64))
    assert "1 submap" in message(submerge.evaluate, one, g)
    no_ids = submerge.Trajectory(run.times_ns, run.positions, run.quaternions)
    assert "`submaps`" in message(submerge.evaluate, no_ids, g)
    bad_q = run.quaternions.copy()
    bad_q[3] = 0
    assert "`slam` row 3" in message(submerge.evaluate, submerge.Trajectory(run.times_ns, run.positions, bad_q, run.submaps), g)
    short = submerge.Trajectory(run.times_ns, run.positions[:-1], run.quaternions, run.submaps)
    assert "found 119 x 3" in message(submerge.evaluate, short, g)
    with pytest.raises(submerge.SubmergeError, match="row 0: NaT"):
        submerge.Trajectory(np.array(["NaT"] * 3, "datetime64[ns]"), run.positions[:3], run.quaternions[:3])
    huge = run.times_ns.copy()
    huge[7] = np.iinfo(np.int64).max
    far = submerge.Trajectory(huge, run.positions, run.quaternions, run.submaps)
    assert "`slam` row 7: timestamp 9223372036854775807 ns is out of range" in message(submerge.evaluate, far, g)
    with pytest.raises(submerge.SubmergeError, match="integer submap ids"):
        submerge.Trajectory(run.times_ns, run.positions, run.quaternions, run.submaps + 0.5)
    assert "`threads`" in message(submerge.evaluate, t, g, {"d": d}, threads=-1)
    assert "expected a path or a submerge.Trajectory" in message(submerge.evaluate, 5, g)


def test_bags_of_words_from_python_are_checked_as_files_are():
    run = random_run(5, frames=20, submaps=3)
    n = len(run.times_ns)
    t, g = run.trajectory(), run.gt()
    good = submerge.BowDescriptors(np.arange(n + 1), np.arange(n) % 10, np.ones(n), 10)
    submerge.evaluate(t, g, {"b": good}, rules=["vpr"], progress=False)
    for indptr, indices, data, words in [
        (np.arange(n + 1), -np.ones(n, int), np.ones(n), 10),  # a negative word
        (np.arange(n + 1), np.full(n, 10), np.ones(n), 10),  # a word beyond the vocabulary
        (np.arange(n + 1), np.arange(n) % 10, np.full(n, np.nan), 10),  # a NaN weight
        (np.arange(n + 1) // 2, np.arange(n) % 10, np.ones(n), 10),  # indptr ends early
    ]:
        bad = submerge.BowDescriptors(indptr, indices, data, words)
        assert "ORB-BOW arrays" in message(submerge.evaluate, t, g, {"b": bad}, rules=["vpr"])


def test_repeated_timestamps_are_skipped_with_a_warning():
    run = random_run(3)
    times = run.times_ns.copy()
    times[5] = times[4]
    t = submerge.Trajectory(times, run.positions, run.quaternions, run.submaps)
    d = np.delete(run.descriptors, 5, axis=0)
    with pytest.warns(submerge.SubmergeWarning, match="repeat the timestamp|repeats the timestamp"):
        ev = submerge.evaluate(t, run.gt(), {"d": d}, progress=False)
    assert ev.to_dict()["frames"] == len(times) - 1
    # one descriptor row per row given, the repeated one included: the message says why
    text = message(submerge.evaluate, t, run.gt(), {"d": run.descriptors})
    assert "repeats a timestamp in 1 row and keeps the first of each (slam:5)" in text


def mutate(rng: np.random.Generator, data: bytes) -> bytes:
    b = bytearray(data)
    for _ in range(rng.integers(1, 6)):
        kind = rng.integers(0, 5)
        if not b:
            break
        k = int(rng.integers(0, len(b)))
        if kind == 0:
            b[k] = int(rng.integers(0, 256))
        elif kind == 1:
            del b[k : k + int(rng.integers(1, 40))]
        elif kind == 2:
            b[k:k] = rng.choice([b"nan", b"inf", b"1e400", b"-1", b"\n", b",", b"99999999999999999999"])
        elif kind == 3:
            b = b[:k]
        else:
            b[k:k] = b[k : k + int(rng.integers(1, 80))]
    return bytes(b)


def test_mutated_files_and_arrays_never_panic(tmp_path):
    run = random_run(4, frames=40, submaps=4, dim=4)
    files = run.write(tmp_path / "seed")
    seeds = {name: files[name].read_bytes() for name in ("slam", "gt", "desc")}
    rng = np.random.default_rng(0)
    outcomes = {"ok": 0, "error": 0}
    for case in range(150):
        paths = dict(files)
        name = ("slam", "gt", "desc")[case % 3]
        paths[name] = tmp_path / f"case{case}-{name}"
        paths[name].write_bytes(mutate(rng, seeds[name]))
        try:
            submerge.evaluate(paths["slam"], paths["gt"], {"d": paths["desc"]}, progress=False)
            outcomes["ok"] += 1
        except submerge.SubmergeError:
            outcomes["error"] += 1
    for case in range(100):
        rows = int(rng.integers(0, 50))
        x = rng.choice([0.0, 1.0, -1.0, np.nan, np.inf, 1e30, 1e-30], size=(rows, int(rng.integers(0, 4))))
        times = rng.choice([0, 1, 10**18, -5, 2**62], size=rows).astype(np.int64)
        t = submerge.Trajectory(times, rng.normal(size=(rows, 3)), rng.normal(size=(rows, 4)), rng.integers(0, 3, rows))
        with np.errstate(over="ignore"):
            x = x.astype(rng.choice([np.float16, np.float32, np.float64]))
        try:
            submerge.evaluate(t, t, {"d": x}, progress=False)
            outcomes["ok"] += 1
        except submerge.SubmergeError:
            outcomes["error"] += 1
    assert outcomes["error"] > 0


def big_run():
    """A run large enough that S_vpr takes seconds."""
    rng = np.random.default_rng(0)
    n = 24000
    times = (np.arange(n, dtype=np.int64) + 1) * 10**8
    pos = np.c_[np.arange(n) * 0.5, np.zeros(n), np.zeros(n)]
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    labels = np.arange(n) // 50
    t = submerge.Trajectory(times, pos, quat, labels)
    return t, rng.normal(size=(n, 256)).astype(np.float32)


def test_long_calls_release_the_gil_and_stop_on_ctrl_c():
    t, x = big_run()
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.01)

    ticker = threading.Thread(target=tick)
    ticker.start()
    # Python keeps SIGINT ignored when it starts so (a background job, nohup): make Ctrl-C
    # raise KeyboardInterrupt here whatever the test runner inherited
    inherited = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.8, lambda: os.kill(os.getpid(), signal.SIGINT))
    started = time.monotonic()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            # (f64 products: the slowest screening, so the call still runs when Ctrl-C
            # comes on CPUs whose integer screening takes S_vpr below 0.8 s)
            submerge.evaluate(t, t, {"d": x}, rules=["vpr"], screening="f64", progress=False)
        stopped = time.monotonic() - started
    finally:
        stop.set()
        ticker.join()
        timer.cancel()
        signal.signal(signal.SIGINT, inherited)
    assert stopped < 0.8 + 1.0, f"stopped {stopped:.2f} s after the start, 0.8 s after which Ctrl-C came"
    # the other Python thread ran while the call computed
    assert len([x for x in ticks if started + 0.1 < x < started + 0.7]) > 10
