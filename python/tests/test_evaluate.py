"""`submerge.evaluate`: the hand example, the CLI's numbers, arrays and paths alike."""

import json

import numpy as np
import pytest

import submerge
from conftest import cli_json, oracle, random_run

# The 4-submap run of tests/integration/hand_example.rs: (t, x, y, yaw deg, descriptor, id).
HAND = np.array(
    [
        (0.0, 0.0, 0.0, 0.0, 0.0, 5),
        (1.0, 1.0, 0.0, 0.0, 0.125, 5),
        (2.0, 2.0, 0.0, 0.0, 0.25, 5),
        (5.0, 2.0, 10.0, 0.0, 1.0, 2),
        (6.0, 58.0, 0.0, 90.0, 1.125, 2),
        (7.0, 5.0, 0.0, 0.0, 0.375, 9),
        (8.0, 50.0, 0.0, 0.0, 2.0, 9),
        (9.0, 51.0, 0.0, 0.0, 2.125, 9),
        (10.0, 52.0, 0.0, 0.0, 2.25, 9),
        (30.0, 55.0, 0.0, 0.0, 1.25, 7),
    ]
)


def hand_trajectory() -> submerge.Trajectory:
    yaw = np.radians(HAND[:, 3])
    q = np.c_[np.zeros(10), np.zeros(10), np.sin(yaw / 2), np.cos(yaw / 2)]
    p = np.c_[HAND[:, 1], HAND[:, 2], np.zeros(10)]
    return submerge.Trajectory(HAND[:, 0], p, q, HAND[:, 5].astype(np.int64))


def test_the_hand_example_gives_every_matrix_point_and_auc():
    t = hand_trajectory()
    with pytest.warns(submerge.SubmergeWarning, match="all zeros"):
        ev = submerge.evaluate(t, t, {"d": HAND[:, 4:5].copy()}, metric="euclidean", progress=False)
    assert ev.submap_ids.tolist() == [2, 5, 7, 9]
    assert ev.submap_frames.tolist() == [2, 3, 1, 4]
    # order of the matrices: B [2], A [5], D [7], C [9]
    assert ev.s_time.tolist() == [[0, 3, 24, 1], [3, 0, 28, 5], [24, 28, 0, 20], [1, 5, 20, 0]]
    assert ev.s_vpr["d"].tolist() == [
        [0, 0.75, 0.125, 0.625],
        [0.75, 0, 1.0, 0.125],
        [0.125, 1.0, 0, 0.75],
        [0.625, 0.125, 0.75, 0],
    ]
    assert ev.a_gt.tolist() == [
        [True, False, False, False],
        [False, True, False, True],
        [False, False, True, True],
        [False, True, True, True],
    ]
    # the frames behind S_vpr(A, C): A's t=2 and C's t=7
    assert ev.s_vpr_frames("d")[1, 3].tolist() == [2.0, 7.0]
    aucs = {r.rule: r.auc for r in ev.results}
    assert aucs["time"] == pytest.approx(11533 / 31850, abs=1e-15)
    assert aucs["vpr"] == pytest.approx(277 / 350, abs=1e-15)
    assert aucs["comb1"] == pytest.approx(11533 / 31850, abs=1e-15)
    assert aucs["comb2"] == pytest.approx(277 / 350, abs=1e-15)
    time = ev.result("time")
    assert time.threshold.tolist() == [1, 3, 5, 20, 24, 28]
    assert time.coverage.tolist() == pytest.approx([16 / 70, 52 / 70, 52 / 70, 1, 1, 1], abs=1e-15)
    comb1 = ev.result("comb1", "d")
    assert comb1.threshold[0] == -np.inf and comb1.threshold[1] == 0.0625
    assert ev.to_dict()["results"][2]["curve"][0]["threshold"] is None
    assert len(ev.warnings) == 1


def test_paths_and_arrays_give_the_cli_document_byte_for_byte(cli, tmp_path):
    run = random_run(1)
    files = run.write(tmp_path)
    doc, text = cli_json(cli, "evaluate", "--slam", files["slam"], "--gt", files["gt"], "--descriptors", f"net={files['desc']}")
    by_path = submerge.evaluate(files["slam"], files["gt"], {"net": files["desc"]}, progress=False)
    assert by_path.to_dict() == doc
    assert by_path.to_json() == text
    by_array = submerge.evaluate(run.trajectory(), run.gt(), {"net": run.descriptors}, progress=False)
    assert by_array.to_json() == text
    # ground truth as a file, trajectory as arrays read from the file's text as floats
    rows = np.loadtxt(files["slam"])
    loaded = submerge.Trajectory(rows[:, 0], rows[:, 1:4], rows[:, 4:8], rows[:, 8].astype(np.int64))
    assert submerge.evaluate(loaded, files["gt"], {"net": run.descriptors}, progress=False).to_json() == text


def test_every_keyword_reaches_the_pipeline_as_the_flag_does(cli, tmp_path):
    run = random_run(2, submaps=5)
    files = run.write(tmp_path)
    flags = ["--rules", "time,vpr,comb:1.5,4,3", "--metric", "euclidean", "--eps-dist", "6", "--eps-rot", "35",
             "--t-max-diff", "0.05", "--gt-max-gap", "0.3", "--screening", "f64"]
    doc, _ = cli_json(cli, "evaluate", "--slam", files["slam"], "--gt", files["gt"], "--descriptors", f"a={files['desc']}", *flags)
    ev = submerge.evaluate(
        files["slam"], files["gt"], {"a": run.descriptors}, rules=["time", "vpr", "comb:1.5,4,3"],
        metric="euclidean", eps_dist=6, eps_rot=35, t_max_diff=0.05, gt_max_gap=0.3, screening="f64",
        threads=1, progress=False,
    )
    assert ev.to_dict() == doc
    assert [r.rule for r in ev.results] == ["time", "vpr", "comb:1.5,4,3"]


def test_every_screening_gives_the_cli_document(cli, tmp_path):
    run = random_run(3, submaps=6)
    files = run.write(tmp_path)
    _, text = cli_json(cli, "evaluate", "--slam", files["slam"], "--gt", files["gt"], "--descriptors",
                       f"net={files['desc']}", "--screening", "f64")
    for screening in ["auto", "bf16", "int8", "int16", "f32", "f64"]:
        ev = submerge.evaluate(files["slam"], files["gt"], {"net": run.descriptors}, screening=screening, progress=False)
        assert ev.to_json() == text, screening


def test_without_descriptors_the_time_rule_alone_is_evaluated(cli, tmp_path):
    files = random_run(3).write(tmp_path)
    doc, _ = cli_json(cli, "evaluate", "--slam", files["slam"], "--gt", files["gt"])
    ev = submerge.evaluate(files["slam"], files["gt"], progress=False)
    assert ev.to_dict() == doc and [r.rule for r in ev.results] == ["time"]
    assert ev.s_vpr == {}


@pytest.mark.parametrize("convert", ["float16", "float64", "fortran", "strided", "int", "list"])
def test_every_dtype_and_layout_gives_the_same_numbers(convert):
    run = random_run(4)
    x = run.descriptors.astype(np.float16).astype(np.float32)  # values every dtype holds exactly
    if convert == "int":
        x = np.round(x * 8).astype(np.float32)
    base = submerge.evaluate(run.trajectory(), run.gt(), {"d": x}, progress=False).to_json()
    y = {
        "float16": lambda: x.astype(np.float16),
        "float64": lambda: x.astype(np.float64),
        "fortran": lambda: np.asfortranarray(x),
        "strided": lambda: np.repeat(x, 2, axis=1)[:, ::2],
        "int": lambda: x.astype(np.int32),
        "list": lambda: x.tolist(),
    }[convert]()
    assert submerge.evaluate(run.trajectory(), run.gt(), {"d": y}, progress=False).to_json() == base


def test_a_float32_c_array_is_read_in_place_and_others_are_copied():
    x = np.zeros((10, 4), dtype=np.float32)
    assert submerge._native.reads_in_place(x)
    assert submerge._native.reads_in_place(x.astype(np.float16))
    assert submerge._native.reads_in_place(x.astype(np.float64))
    assert not submerge._native.reads_in_place(np.asfortranarray(np.ones((10, 4), dtype=np.float32)))
    assert not submerge._native.reads_in_place(np.ones((10, 8), dtype=np.float32)[:, ::2])


def test_timestamps_in_int_ns_float_s_and_datetime64_agree():
    run = random_run(5)
    base = submerge.evaluate(run.trajectory(), run.gt(), {"d": run.descriptors}, progress=False).to_json()
    # floats as a file's text gives them (n / 1e9 in floats rounds twice, and misses by 0.2 us)
    seconds = np.array([float(f"{n // 10**9}.{n % 10**9:09d}") for n in run.times_ns])
    for times in (seconds, run.times_ns.astype("datetime64[ns]")):
        t = submerge.Trajectory(times, run.positions, run.quaternions, run.submaps)
        g = submerge.Trajectory(times, run.positions, run.quaternions)
        assert submerge.evaluate(t, g, {"d": run.descriptors}, progress=False).to_json() == base


def test_relabelling_and_reordering_rows_changes_nothing_but_ids():
    run = random_run(6)
    ev = submerge.evaluate(run.trajectory(), run.gt(), {"d": run.descriptors}, progress=False)
    perm = np.random.default_rng(0).permutation(len(run.times_ns))
    t = submerge.Trajectory(run.times_ns[perm], run.positions[perm], run.quaternions[perm], run.submaps[perm] * 7 - 3)
    g = submerge.Trajectory(run.times_ns[perm], run.positions[perm], run.quaternions[perm])
    # descriptor rows follow the frames sorted by time, whatever order the arrays had
    other = submerge.evaluate(t, g, {"d": run.descriptors}, progress=False)
    for a, b in zip(ev.results, other.results):
        assert a.auc == b.auc and a.coverage.tolist() == b.coverage.tolist()
    assert (other.submap_ids == ev.submap_ids * 7 - 3).all()


def test_the_tracked_fraction_from_an_array_or_a_file(tmp_path):
    run = random_run(7)
    images = np.sort(np.r_[run.times_ns, run.times_ns[:-1] + 1000 * 10**6 // 7])
    ev = submerge.evaluate(run.trajectory(), run.gt(), frame_times=images, progress=False)
    path = tmp_path / "times.txt"
    path.write_text("".join(f"{t}\n" for t in images))
    by_file = submerge.evaluate(run.trajectory(), run.gt(), frame_times=path, progress=False)
    fraction = ev.to_dict()["tracked_fraction"]
    assert fraction == pytest.approx(len(run.times_ns) / len(images))
    assert by_file.to_dict()["tracked_fraction"] == fraction


def test_write_gives_the_files_of_evaluate_out(cli, tmp_path):
    files = random_run(8).write(tmp_path / "in")
    cli("evaluate", "--slam", files["slam"], "--gt", files["gt"], "--descriptors", f"d={files['desc']}", "--out", tmp_path / "cli")
    ev = submerge.evaluate(files["slam"], files["gt"], {"d": files["desc"]}, progress=False)
    ev.write(tmp_path / "py")
    names = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "py").iterdir())
    for n in names:
        assert (tmp_path / "cli" / n).read_bytes() == (tmp_path / "py" / n).read_bytes(), n
    assert json.loads((tmp_path / "py" / "results.json").read_text()) == ev.to_dict()


def test_help_shows_the_keywords_and_their_defaults():
    import inspect

    sig = inspect.signature(submerge.evaluate)
    assert sig.parameters["eps_dist"].default == 10.0
    assert sig.parameters["metric"].default == "cosine"
    assert sig.parameters["t_max_diff"].default == 0.02
    assert "precision" not in sig.parameters and "ground truth" in submerge.evaluate.__doc__
    assert submerge.__version__ == submerge._native.__version__


def test_the_slam_systems_merges_and_log_as_the_flags_give_them(cli, tmp_path):
    run = random_run(4)
    files = run.write(tmp_path)
    ids = sorted(set(int(i) for i in run.submaps))
    merges = {ids[0]: ids[1], ids[2]: ids[1]}
    (tmp_path / "merges.txt").write_text("# submap map\n" + "".join(f"{a} {b}\n" for a, b in merges.items()))
    log = "Creation of new map with id: 0\nFail to track local map!\nCreation of new map with id: 1\n*Merge detected\n"
    (tmp_path / "orbslam3.log").write_text(log)
    flags = ["--slam-merges", tmp_path / "merges.txt", "--slam-log", tmp_path / "orbslam3.log"]
    doc, text = cli_json(cli, "evaluate", "--slam", files["slam"], "--gt", files["gt"], *flags)
    for given in [tmp_path / "merges.txt", merges]:
        ev = submerge.evaluate(files["slam"], files["gt"], slam_merges=given, slam_log=tmp_path / "orbslam3.log",
                               progress=False)
        assert ev.to_json() == text
    assert ev.slam_merging == doc["slam_merging"] and ev.slam_merging["maps"] == len(ids) - 2
    assert ev.slam_log["maps_created"] == 2 and ev.slam_log["merges"] == 1
    plain = submerge.evaluate(files["slam"], files["gt"], progress=False)
    assert plain.slam_merging is None and plain.slam_log is None and "slam_merging" not in plain.to_dict()
    with pytest.raises(submerge.SubmergeError, match="submap 12345 is not in the trajectory"):
        submerge.evaluate(files["slam"], files["gt"], slam_merges={12345: 1}, progress=False)
    with pytest.raises(submerge.SubmergeError, match="expected a path or a dict"):
        submerge.evaluate(files["slam"], files["gt"], slam_merges=[(1, 2)], progress=False)


def test_hloc_global_features_read_as_their_npz(tmp_path):
    h5py = oracle("h5py")
    run = random_run(5)
    files = run.write(tmp_path)
    with h5py.File(tmp_path / "global-feats-netvlad.h5", "w", libver="latest") as f:
        for t, row in zip(run.times_ns[::-1], run.descriptors[::-1]):
            f.create_group(f"db/{t}.png").create_dataset("global_descriptor", data=row)
    by_h5 = submerge.evaluate(files["slam"], files["gt"], {"net": tmp_path / "global-feats-netvlad.h5"}, progress=False)
    by_npy = submerge.evaluate(files["slam"], files["gt"], {"net": files["desc"]}, progress=False)
    assert by_h5.to_json() == by_npy.to_json()


def test_operating_points_follow_each_curve():
    run = random_run(3, submaps=6)
    ev = submerge.evaluate(run.trajectory(), run.gt(), {"d": run.descriptors}, progress=False)
    for r, doc in zip(ev.results, ev.to_dict()["results"]):
        assert list(r.coverage_at_precision) == ["1", "0.95", "0.9"]
        assert r.coverage_at_precision == doc["coverage_at_precision"]
        assert r.threshold_at_precision == doc["threshold_at_precision"]
        for key in ("1", "0.95", "0.9"):
            precise = np.flatnonzero(r.precision >= float(key))
            if len(precise) == 0:
                assert r.coverage_at_precision[key] == 0 and r.threshold_at_precision[key] is None
                continue
            last = precise[-1]
            assert r.coverage_at_precision[key] == r.coverage[precise].max() == r.coverage[last]
            t = r.threshold[last]
            assert r.threshold_at_precision[key] == (None if t == -np.inf else t)
