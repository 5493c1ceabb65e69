"""submerge: how much of a multimap SLAM run could visual place recognition join, and how
correctly (Weißflog et al., "Towards Revisiting Visual Place Recognition for Joining
Submaps in Multimap SLAM", TAROS 2024).

The same library as the ``submerge`` command, called on paths or NumPy arrays:

>>> ev = submerge.evaluate(slam="run/", gt="gt.csv", descriptors={"netvlad": X})
>>> ev.results[0].auc, ev.to_dict()          # the document `evaluate --json` writes

Every function takes the command's flags as keywords with the same defaults, releases the
GIL while it computes, stops on Ctrl-C, and raises :class:`SubmergeError` (a
``ValueError``) with the command's one-line message on bad input. Its subclasses are caught
the usual way too: :class:`SubmergeFileNotFoundError` is a ``FileNotFoundError`` (a file
that does not exist), :class:`SubmergeOSError` an ``OSError`` (a file the system refused),
:class:`SubmergeParameterError` names the keyword to change in ``.keyword``, and
:class:`SubmergeInternalError` is a ``RuntimeError`` (a bug in submerge).
"""

from __future__ import annotations

import json
import operator
import os
import warnings as _warnings
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native, _shards
from ._native import (
    SubmergeError,
    SubmergeFileNotFoundError,
    SubmergeInternalError,
    SubmergeOSError,
    SubmergeParameterError,
)

__version__: str = _native.__version__

__all__ = [
    "BowDescriptors",
    "Evaluation",
    "JoinResult",
    "RuleResult",
    "SubmergeError",
    "SubmergeFileNotFoundError",
    "SubmergeInternalError",
    "SubmergeOSError",
    "SubmergeParameterError",
    "SubmergeWarning",
    "Trajectory",
    "VprEvaluation",
    "describe",
    "evaluate",
    "join",
    "report",
    "transferred_threshold",
    "vpr_eval",
]

PathLike = Union[str, "os.PathLike[str]"]


def _keyword_error(keyword: str, message: str) -> SubmergeParameterError:
    """A SubmergeParameterError about ``keyword``: the message reads "`keyword`: message"."""
    e = SubmergeParameterError(f"`{keyword}`: {message}")
    e.keyword, e.keywords = keyword, (keyword,)
    return e


class SubmergeWarning(UserWarning):
    """A warning about the inputs (repeated timestamps, frames without ground truth,
    blank images); every result also keeps them in ``.warnings``."""


class Trajectory:
    """A trajectory in memory: one row per frame.

    ``timestamps``: N values, ``int64`` nanoseconds, or floats in seconds (nanoseconds when
    any exceeds 1e10, as in files; each float is read as its shortest decimal text, so
    values parsed from a file give the file's exact nanoseconds). ``datetime64`` works too.
    ``positions``: N x 3. ``quaternions``: N x 4 in TUM's order ``qx qy qz qw`` (SciPy's
    ``Rotation.as_quat()``). ``submaps``: N integer submap ids (needed for ``slam``;
    ignored for ground truth).
    """

    def __init__(self, timestamps: Any, positions: Any, quaternions: Any, submaps: Any = None):
        self.timestamps = _time_array(timestamps, "timestamps")
        self.positions = np.ascontiguousarray(positions, dtype=np.float64)
        self.quaternions = np.ascontiguousarray(quaternions, dtype=np.float64)
        self.submaps = None if submaps is None else _ids(submaps)

    def __len__(self) -> int:
        return len(self.timestamps)

    def __repr__(self) -> str:
        m = "" if self.submaps is None else f", {len(np.unique(self.submaps))} submaps"
        return f"Trajectory({len(self)} frames{m})"

    def _native(self) -> tuple:
        return (self.timestamps, self.positions, self.quaternions, self.submaps)


class BowDescriptors:
    """Bags of words (ORB-BOW), one row per image, as CSR arrays: row ``i`` has words
    ``indices[indptr[i]:indptr[i+1]]`` with weights ``data[...]`` (unit L1 norm).
    Compared by DBoW2's L1 score. ``timestamps`` (seconds) come from the file names."""

    def __init__(self, indptr: Any, indices: Any, data: Any, words: int, timestamps: Any = None):
        self.indptr = np.asarray(indptr, dtype=np.int64)
        self.indices = np.asarray(indices, dtype=np.int64)
        self.data = np.asarray(data, dtype=np.float64)
        self.words = int(words)
        self.timestamps = timestamps

    @property
    def shape(self) -> Tuple[int, int]:
        """(images, words)."""
        return (len(self.indptr) - 1, self.words)

    def __len__(self) -> int:
        return self.shape[0]

    def __repr__(self) -> str:
        return f"BowDescriptors({self.shape[0]} images, {self.words} words)"

    def to_scipy(self):
        """The rows as a ``scipy.sparse.csr_matrix``."""
        from scipy.sparse import csr_matrix

        return csr_matrix((self.data, self.indices, self.indptr), shape=self.shape)

    def _native(self) -> tuple:
        return ("bow", self.indptr, self.indices, self.data, self.words)


def _time_array(values: Any, what: str) -> np.ndarray:
    a = np.asarray(values)
    if a.dtype.kind == "M":
        if np.isnat(a).any():
            raise SubmergeError(f"`{what}` row {int(np.flatnonzero(np.isnat(a))[0])}: NaT is not a timestamp")
        return np.ascontiguousarray(a.astype("datetime64[ns]").astype(np.int64))
    if a.dtype.kind == "u" and a.size and a.max() > np.iinfo(np.int64).max:
        raise SubmergeError(f"`{what}`: unsigned timestamps beyond int64 nanoseconds")
    if a.dtype.kind in "iu":
        return np.ascontiguousarray(a, dtype=np.int64)
    if a.dtype.kind == "f":
        return np.ascontiguousarray(a, dtype=np.float64)
    raise SubmergeError(f"`{what}`: expected int64 nanoseconds or float seconds, found {a.dtype}")


def _ids(values: Any) -> np.ndarray:
    a = np.asarray(values)
    if a.dtype.kind == "f" and not np.all(np.isfinite(a) & (a == np.round(a))):
        raise _keyword_error("submaps", "expected integer submap ids")
    if a.dtype.kind not in "iuf" and a.size:
        raise _keyword_error("submaps", f"expected integer submap ids, found {a.dtype}")
    return np.ascontiguousarray(a, dtype=np.int64)


def _count(value: Any, what: str, minimum: int = 0) -> int:
    """A whole number >= minimum, or a SubmergeError naming the keyword."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise _keyword_error(what, f"expected a whole number >= {minimum}, found {value!r}")
    return int(value)


def _threads(value: Any) -> Optional[int]:
    return None if value is None else _count(value, "threads", 1)


def _show(progress: Any) -> bool:
    """Whether to draw the progress line: asked for, and stderr is a terminal or a notebook."""
    if not progress:
        return False
    import sys

    try:
        return sys.stderr.isatty() or "ipykernel" in sys.modules
    except (AttributeError, ValueError):
        return False


def _source(value: Any, what: str) -> Any:
    """A path as ``str``, a Trajectory as its columns."""
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    if isinstance(value, Trajectory):
        return value._native()
    raise _keyword_error(what, f"expected a path or a submerge.Trajectory, found {type(value).__name__}")


def _descriptor(value: Any, name: str) -> Any:
    """A path as ``str``, bags of words as CSR, anything array-like as a float array."""
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    if isinstance(value, BowDescriptors):
        return value._native()
    try:
        a = np.asarray(value)
    except (TypeError, ValueError, RuntimeError) as e:
        raise SubmergeError(
            f"`descriptors` {name}: cannot read it as an N x D array ({e}); "
            "a PyTorch tensor goes as tensor.detach().cpu().numpy()"
        ) from None
    if a.dtype.byteorder == ">":
        a = a.astype(a.dtype.newbyteorder("="))
    if a.dtype in (np.float16, np.float32, np.float64):
        return a
    if a.dtype.kind in "iub":
        return a.astype(np.float64)
    raise SubmergeError(f"`descriptors` {name}: expected float16, float32 or float64 values, found {a.dtype}")


def _named(values: Any, what: str, default_name: str) -> List[Tuple[str, Any]]:
    """``{name: value}``, a list of pairs, or one value (named ``default_name``)."""
    if values is None:
        return []
    if isinstance(values, Mapping):
        items = list(values.items())
    elif isinstance(values, (list, tuple)) and values and all(
        isinstance(v, tuple) and len(v) == 2 and isinstance(v[0], str) for v in values
    ):
        items = list(values)
    elif isinstance(values, (str, os.PathLike)):
        # named by the file's stem, as the command line names a bare path
        items = [(os.path.splitext(os.path.basename(os.fspath(values)))[0], values)]
    else:
        items = [(default_name, values)]
    return [(str(n), _descriptor(v, str(n))) for n, v in items]


def _optional_path(value: Any) -> Optional[str]:
    return None if value is None else os.fspath(value)


def _frame_times(value: Any) -> Any:
    if value is None or isinstance(value, (str, os.PathLike)):
        return _optional_path(value)
    return _time_array(value, "frame_times")


def _merges(value: Any) -> Any:
    if value is None or isinstance(value, (str, os.PathLike)):
        return _optional_path(value)
    if isinstance(value, Mapping):
        try:  # integers only (NumPy's too): 1.7 is not a submap id
            return {operator.index(k): operator.index(v) for k, v in value.items()}
        except TypeError:
            pass
    raise SubmergeError(
        f"`slam_merges`: expected a path or a dict {{submap id: map id}} of integers, "
        f"found {type(value).__name__}"
    )


def _warn(messages: Sequence[str]) -> None:
    for m in messages:
        _warnings.warn(m, SubmergeWarning, stacklevel=3)


class RuleResult:
    """One rule with one descriptor: its precision-coverage curve and AUC.

    ``threshold``, ``coverage`` and ``precision`` are arrays over the curve's points in
    ascending threshold; a threshold of ``-inf`` is the always-present state (``null`` in
    JSON). ``coverage_at_precision`` and ``threshold_at_precision`` are the operating points
    (C@100P is ``coverage_at_precision["1"]``), as in the JSON."""

    def __init__(
        self,
        rule: str,
        descriptor: Optional[str],
        auc: float,
        points: np.ndarray,
        operating: Sequence[Tuple[str, float, Optional[float]]] = (),
    ):
        self.rule = rule
        self.descriptor = descriptor
        self.auc = auc
        self.threshold = points[:, 0].copy()
        self.coverage = points[:, 1].copy()
        self.precision = points[:, 2].copy()
        #: The largest coverage at precision >= 1, 0.95 and 0.9: ``{"1": c, "0.95": c, "0.9": c}``.
        self.coverage_at_precision: Dict[str, float] = {k: c for k, c, _ in operating}
        #: The thresholds of those points (None: the always-present state, or none reached).
        self.threshold_at_precision: Dict[str, Optional[float]] = {k: t for k, _, t in operating}

    @property
    def label(self) -> str:
        """``rule`` or ``rule (descriptor)``."""
        return self.rule if self.descriptor is None else f"{self.rule} ({self.descriptor})"

    def __repr__(self) -> str:
        return f"RuleResult({self.label}, auc={self.auc:.4f}, {len(self.threshold)} points)"


class Evaluation:
    """What :func:`evaluate` computed.

    ``results``: one :class:`RuleResult` per rule and descriptor, in the JSON's order.
    ``s_time`` (seconds), ``s_vpr[name]``, ``a_gt``: M x M arrays over the submaps in the
    order of ``submap_ids``; ``submap_frames``: the frames of each submap (``w_j``).
    ``slam_merging`` and ``slam_log``: what the SLAM system itself merged and logged, when
    given (else None). ``to_dict()`` is exactly the document ``evaluate --json`` writes."""

    def __init__(self, native: Any):
        self._native = native
        self.results: List[RuleResult] = [
            RuleResult(*c, operating=o) for c, o in zip(native.curves(), native.operating_points())
        ]
        self.s_time: np.ndarray = native.s_time()
        self.s_vpr: Dict[str, np.ndarray] = {n: native.s_vpr(n) for n in native.descriptor_names()}
        self.a_gt: np.ndarray = native.a_gt()
        self.submap_ids: np.ndarray = native.submap_ids()
        self.submap_frames: np.ndarray = native.submap_frames()
        self.warnings: List[str] = native.warnings()
        slam = json.loads(native.slam_json())
        #: The SLAM system's own merging, ``{"coverage", "precision", "maps"}``, or None.
        self.slam_merging: Optional[Dict[str, Any]] = slam["slam_merging"]
        #: The counts of the SLAM system's log (``maps_created``, ``merges``, ...), or None.
        self.slam_log: Optional[Dict[str, int]] = slam["slam_log"]

    def to_dict(self) -> Dict[str, Any]:
        """The ``evaluate --json`` document, field for field."""
        return json.loads(self._native.json())

    def to_json(self) -> str:
        """The ``evaluate --json`` document as the command writes it (byte for byte)."""
        return self._native.json()

    def table(self) -> str:
        """The table ``evaluate`` prints."""
        return self._native.table()

    def s_vpr_frames(self, name: str) -> np.ndarray:
        """The timestamps (s) of the frame pair behind each ``s_vpr[name]`` entry
        (M x M x 2; NaN on the diagonal)."""
        return self._native.s_vpr_frames(name)

    def result(self, rule: str, descriptor: Optional[str] = None) -> RuleResult:
        """The result of ``rule`` (with ``descriptor``, for rules that use one)."""
        for r in self.results:
            if r.rule == rule and (descriptor is None or r.descriptor == descriptor):
                return r
        raise KeyError((rule, descriptor))

    def write(self, out: PathLike) -> None:
        """Writes ``results.json`` and one CSV per curve into ``out``, as ``evaluate --out``."""
        self._native.write_dir(os.fspath(out))

    def __repr__(self) -> str:
        aucs = ", ".join(f"{r.label}: {r.auc:.3f}" for r in self.results)
        return f"Evaluation({len(self.submap_ids)} submaps; AUC {aucs})"


def evaluate(
    slam: Union[PathLike, Trajectory],
    gt: Union[PathLike, Trajectory],
    descriptors: Optional[Mapping[str, Any]] = None,
    *,
    rules: Optional[Sequence[str]] = None,
    metric: str = "cosine",
    eps_dist: float = 10.0,
    eps_rot: float = 20.0,
    gt_format: Optional[str] = None,
    gt_times: Optional[PathLike] = None,
    t_max_diff: float = 0.02,
    gt_max_gap: float = 0.1,
    frame_times: Any = None,
    slam_time_unit: Optional[str] = None,
    screening: str = "auto",
    threads: Optional[int] = None,
    progress: bool = True,
    slam_merges: Union[PathLike, Mapping[int, int], None] = None,
    slam_log: Optional[PathLike] = None,
    executor: Any = None,
    shards: Optional[int] = None,
    scratch_dir: Optional[PathLike] = None,
) -> Evaluation:
    """Evaluates joining a multimap SLAM run by the Time, VPR and combined rules
    (``submerge evaluate``).

    ``slam``: a ``tum-submap`` file, a folder of per-submap trajectories, or a
    :class:`Trajectory` with submap ids. ``gt``: the ground truth (TUM, EuRoC, KITTI with
    ``gt_times``, NCLT, Newer College; ``gt_format`` names it when detection fails) or a
    :class:`Trajectory`. ``descriptors``: ``{name: array or path}``, N x D float16/32/64
    rows in the frame order of the trajectory sorted by time (a float32 C-contiguous array
    is read in place), ``.npy``/``.npz`` paths, or :class:`BowDescriptors`.

    ``rules``: ``time``, ``vpr``, ``comb1``, ``comb2``, ``comb:TAU,F_TIME,F_VPR``
    (default: all four, or ``time`` alone without descriptors). ``metric``: ``cosine`` or
    ``euclidean``. ``eps_dist`` (m) and ``eps_rot`` (degrees): the ground-truth adjacency.
    ``t_max_diff`` and ``gt_max_gap`` (s): how frames meet the ground truth.
    ``frame_times``: every image's timestamp (path or array), for the tracked fraction.
    ``slam_time_unit``: ``s`` or ``ns`` to override the detection. ``screening``:
    ``auto`` (bf16 on Intel AMX, else 16-bit integers where they are faster than f32 on
    this CPU, else f32), ``bf16``, ``int8``, ``int16``, ``f32`` or ``f64`` (the same
    results). ``threads``: worker threads (default: all cores).
    ``progress``: draw a progress line on ``sys.stderr`` (in a terminal or a notebook).
    ``slam_merges``: the SLAM system's own merging, a file of ``SUBMAP MAP`` lines or a
    dict ``{submap: map}`` (unlisted submaps: the map of their own id); it gives
    ``Evaluation.slam_merging`` and the marker of :func:`submerge.plot.curves`.
    ``slam_log``: ORB-SLAM3's console output, counted into ``Evaluation.slam_log``.
    Arrays are read in place while the call runs: do not write to them from another
    thread meanwhile.

    ``executor``: any ``concurrent.futures.Executor`` (a ``dask.distributed.Client``,
    ``submitit.AutoExecutor``, a ``ProcessPoolExecutor``) that computes ``S_vpr`` in
    ``shards`` tasks (default: its workers x 4), merged here into the same result byte for
    byte. Paths go to the workers as they are (made absolute: the files must be on a
    filesystem the workers share); descriptor arrays are written once to ``scratch_dir``
    (default: a temporary folder under the current directory). ``slam`` and ``gt`` are paths
    then.
    """
    if executor is not None:
        return _evaluate_sharded(
            executor, shards, scratch_dir, slam=slam, gt=gt, descriptors=descriptors,
            rules=rules, metric=metric, eps_dist=eps_dist, eps_rot=eps_rot,
            gt_format=gt_format, gt_times=gt_times, t_max_diff=t_max_diff,
            gt_max_gap=gt_max_gap, frame_times=frame_times, slam_time_unit=slam_time_unit,
            screening=screening, threads=threads, progress=progress,
            slam_merges=slam_merges, slam_log=slam_log,
        )
    native = _native.evaluate(
        _source(slam, "slam"),
        _source(gt, "gt"),
        _named(descriptors, "descriptors", "descriptors"),
        None if rules is None else [rules] if isinstance(rules, str) else list(rules),
        metric,
        float(eps_dist),
        float(eps_rot),
        gt_format,
        _optional_path(gt_times),
        float(t_max_diff),
        float(gt_max_gap),
        _frame_times(frame_times),
        slam_time_unit,
        screening,
        _threads(threads),
        _show(progress),
        _merges(slam_merges),
        _optional_path(slam_log),
    )
    _warn(native.warnings())
    return Evaluation(native)


def _file(value: Any, what: str, scratch: Any) -> Optional[str]:
    """A path (absolute) or an array (written to the scratch folder) for a shard's request."""
    if value is not None and not isinstance(value, (str, os.PathLike, np.ndarray)):
        raise SubmergeError(
            f"`{what}`: with `executor`, expected a path or a NumPy array, found {type(value).__name__}"
        )
    return _shards.as_path(value, scratch, what)


def _files(values: Any, what: str, scratch: Any) -> List[Tuple[str, Optional[str]]]:
    """Named descriptors (as :func:`_named` takes them) as paths for a shard's request."""
    items = _named(values, what, what)
    if any(not isinstance(v, (str, np.ndarray)) for _, v in items):
        raise SubmergeError(f"`{what}`: with `executor`, expected dense descriptors (paths or arrays), not bags of words")
    return [(n, _file(v, f"{what} {n}", scratch)) for n, v in items]


def _evaluate_sharded(executor: Any, shards: Optional[int], scratch_dir: Any, **kw: Any) -> Evaluation:
    """:func:`evaluate` with ``S_vpr`` in shards on ``executor``."""
    for what in ("slam", "gt"):
        if not isinstance(kw[what], (str, os.PathLike)):
            raise SubmergeError(f"`{what}`: with `executor`, expected a path (the workers read the file)")
    if kw["slam_merges"] is not None and not isinstance(kw["slam_merges"], (str, os.PathLike)):
        raise SubmergeError("`slam_merges`: with `executor`, expected a path")

    def request_of(scratch: Any) -> str:
        descriptors = _files(kw["descriptors"], "descriptors", scratch)
        rules = kw["rules"]
        return _native.evaluate_request(
            _file(kw["slam"], "slam", scratch), _file(kw["gt"], "gt", scratch), descriptors,
            None if rules is None else [rules] if isinstance(rules, str) else list(rules),
            kw["metric"], float(kw["eps_dist"]), float(kw["eps_rot"]), kw["gt_format"],
            _file(kw["gt_times"], "gt_times", scratch), float(kw["t_max_diff"]),
            float(kw["gt_max_gap"]), _file(kw["frame_times"], "frame_times", scratch),
            kw["slam_time_unit"], kw["screening"], _file(kw["slam_merges"], "slam_merges", scratch),
            _file(kw["slam_log"], "slam_log", scratch),
        )

    native = _on_executor((executor, shards, scratch_dir), kw, request_of, _native.merge_evaluate)
    return Evaluation(native)


def _on_executor(on: Tuple[Any, Optional[int], Any], kw: Mapping[str, Any], request_of: Any, merge: Any) -> Any:
    """The request that ``request_of(scratch)`` builds, run in shards on the executor of
    ``on`` (executor, shards, scratch_dir) and merged by ``merge``; its warnings shown."""
    executor, shards, scratch_dir = on
    scratch = _shards.Scratch(scratch_dir)
    try:
        threads, show = _threads(kw["threads"]), _show(kw["progress"])
        native = _shards.run(
            executor, request_of(scratch), shards, scratch, threads,
            lambda parts: merge(parts, threads, show),
        )
    finally:
        scratch.close()
    _warn(native.warnings())
    return native


class VprEvaluation(dict):
    """The ``vpr-eval --json`` document (this ``dict`` is exactly it), with each method's
    precision-recall curve as arrays in ``curves[name]`` (columns threshold, precision,
    recall), ``warnings``, ``table()`` and, for the benchmark form, ``predictions[name]``."""

    def __init__(self, native: Any):
        super().__init__(json.loads(native.json()))
        self._native = native
        self.curves: Dict[str, np.ndarray] = dict(native.curves())
        self.warnings: List[str] = native.warnings()
        #: The benchmark form's predictions per method: ``predictions`` (queries x K
        #: database indices, best first), ``distances`` (queries x K), ``positives`` (per
        #: query) and ``first_positive_rank`` (from 1; 0 without a positive).
        self.predictions: Dict[str, Dict[str, np.ndarray]] = {
            name: {
                "predictions": p,
                "distances": d,
                "positives": n,
                "first_positive_rank": r,
            }
            for name, p, d, n, r in native.predictions()
        }

    def table(self) -> str:
        """The table ``vpr-eval`` prints."""
        return self._native.table()

    def to_json(self) -> str:
        """The document exactly as ``vpr-eval --json`` writes it."""
        return self._native.json()

    def write_plot(self, path: PathLike, dpi: int = 300) -> None:
        """Writes the precision-recall figure (``.svg``, ``.png`` at ``dpi``, or ``.pdf``
        with its font embedded), as ``--plot``."""
        self._native.write_plot(os.fspath(path), dpi)

    def write_predictions(self, path: PathLike) -> None:
        """Writes each query's first predictions as ``vpr-eval --predictions`` does (the
        benchmark form: database and queries with positions)."""
        self._native.write_predictions(os.fspath(path))


def _bool_or_path(value: Any) -> Any:
    if value is None or isinstance(value, (str, os.PathLike)):
        return _optional_path(value)
    if isinstance(value, Trajectory):
        return value._native()
    a = np.asarray(value)
    if a.dtype.kind == "f" and np.isnan(a).any():
        raise SubmergeError("`gt`: expected a boolean (or 0/1) matrix, found NaN")
    return a if a.dtype == np.bool_ else a != 0


def _positions(value: Any, what: str) -> Any:
    """A path as ``str``; anything array-like as an N x D float64 array (a vector as N x 1)."""
    if value is None or isinstance(value, (str, os.PathLike)):
        return _optional_path(value)
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise SubmergeError(f"`{what}`: expected a path or an N x 2 array of positions ({e})") from None
    if a.ndim == 1:
        a = a[:, None]
    return np.ascontiguousarray(a)


def vpr_eval(
    similarity: Any = None,
    gt: Any = None,
    *,
    gt_soft: Any = None,
    layout: str = "query-by-db",
    distance: bool = False,
    database: Any = None,
    queries: Any = None,
    slam: Union[PathLike, Trajectory, None] = None,
    descriptors: Optional[Mapping[str, Any]] = None,
    gt_format: Optional[str] = None,
    gt_times: Optional[PathLike] = None,
    slam_time_unit: Optional[str] = None,
    query_slam: Union[PathLike, Trajectory, None] = None,
    query_gt: Union[PathLike, Trajectory, None] = None,
    query_descriptors: Any = None,
    positions: Optional[PathLike] = None,
    db_positions: Any = None,
    query_positions: Any = None,
    radius: Optional[float] = None,
    recall_values: Sequence[int] = (1, 5, 10, 20),
    mode: str = "multi",
    thresholds: Union[str, int] = "exact",
    k: Sequence[int] = (1, 5, 10),
    at: Optional[float] = None,
    exclude_window: float = 30.0,
    eps_dist: float = 10.0,
    eps_rot: float = 20.0,
    metric: str = "cosine",
    threads: Optional[int] = None,
    progress: bool = True,
    executor: Any = None,
    shards: Optional[int] = None,
    scratch_dir: Optional[PathLike] = None,
) -> VprEvaluation:
    """Frame-level precision-recall of VPR (``submerge vpr-eval``), in one of three forms:

    - ``similarity`` (a matrix, path, or ``{name: matrix}``; rows queries unless
      ``layout="db-by-query"``; ``distance=True`` for distances) with ``gt`` (VPR-Bench
      CSV or boolean ``.npy`` path, or a boolean matrix in the same layout) and ``gt_soft``;
    - ``database`` (``{name: descriptors}``) and ``queries`` (one descriptor set each), with
      ``gt`` as above (cosine similarities);
    - ``slam`` with its ``gt`` (ground truth) and ``descriptors``, matched against itself
      (pairs closer in time than ``exclude_window`` s left out) or against ``query_slam``
      with ``query_gt`` and ``query_descriptors``; true matches lie within ``eps_dist`` m
      and ``eps_rot`` degrees;
    - the VPR benchmarks: ``database`` and ``queries`` with ``db_positions`` and
      ``query_positions`` (N x 2 or N x 3 arrays, or paths: ``.npy``, text, or a list of
      image paths named ``path/@utm_east@utm_north@...``) or ``positions`` (an ``.npz``
      with ``utmDb``, ``utmQ`` and optionally ``posDistThr``). A database image within
      ``radius`` (default ``posDistThr``, else 25 m) of a query is a positive; the document
      adds ``recall_at_n`` (R@N over all queries, for ``recall_values``),
      ``queries_without_positive`` and ``radius``, beside the exact curve of every pair;
      ``predictions`` holds each query's first predictions. Streamed over the database
      file: no database x query matrix is held.

    ``mode``: ``multi`` (every entry a decision) or ``single`` (each query's best).
    ``thresholds``: ``"exact"`` or N linearly spaced. ``k``: the K of Recall@K. ``at``:
    precision and recall at this threshold too. Returns the ``--json`` document.

    ``executor`` (``database`` and ``queries``, or ``slam`` against itself): any
    ``concurrent.futures.Executor`` (a ``dask.distributed.Client``,
    ``submitit.AutoExecutor``, a ``ProcessPoolExecutor``) that runs the heavy stage in
    ``shards`` tasks (database rows, or tile pairs of the sequence; default: its workers x
    4), merged here into the same document byte for byte. Paths go to the workers
    (made absolute: on a filesystem they share); arrays are written once to
    ``scratch_dir`` (default: a temporary folder under the current directory).
    """
    if executor is not None:
        others = [n for n, v in (("similarity", similarity), ("query_slam", query_slam)) if v is not None]
        if others or (database is None and slam is None):
            raise SubmergeError(
                "`executor`: shards split database and query descriptors (with positions, or "
                "with a ground-truth matrix gt) and a sequence against itself (slam, gt, "
                "descriptors)" + (f"; give it without {', '.join(others)}" if others else "")
            )
        for what, v in (("slam", slam), ("gt", gt if slam is not None else None)):
            if v is not None and not isinstance(v, (str, os.PathLike)):
                raise SubmergeError(f"`{what}`: with `executor`, expected a path (the workers read the file)")
        return _vpr_eval_sharded(
            executor, shards, scratch_dir, database=database, queries=queries,
            positions=positions, db_positions=db_positions, query_positions=query_positions,
            radius=radius, recall_values=recall_values, slam=slam, gt=gt, gt_soft=gt_soft, layout=layout,
            descriptors=descriptors, gt_format=gt_format, gt_times=gt_times,
            slam_time_unit=slam_time_unit, mode=mode, thresholds=thresholds, k=k, at=at,
            exclude_window=exclude_window, eps_dist=eps_dist, eps_rot=eps_rot,
            metric=metric, threads=threads, progress=progress,
        )
    if queries is None:
        query_list: List[Any] = []
    elif isinstance(queries, (list, tuple)):
        query_list = list(queries)
    else:
        query_list = [queries]
    q = query_descriptors
    qd = [] if q is None else (list(q.values()) if isinstance(q, Mapping) else list(q) if isinstance(q, (list, tuple)) else [q])
    native = _native.vpr_eval(
        _named(similarity, "similarity", "similarity"),
        _bool_or_path(gt),
        _bool_or_path(gt_soft),
        layout,
        bool(distance),
        _named(database, "database", "database"),
        [_descriptor(v, "queries") for v in query_list],
        None if slam is None else _source(slam, "slam"),
        _named(descriptors, "descriptors", "descriptors"),
        gt_format,
        _optional_path(gt_times),
        slam_time_unit,
        None if query_slam is None else _source(query_slam, "query_slam"),
        None if query_gt is None else _source(query_gt, "query_gt"),
        [_descriptor(v, "query_descriptors") for v in qd],
        _optional_path(positions),
        _positions(db_positions, "db_positions"),
        _positions(query_positions, "query_positions"),
        None if radius is None else float(radius),
        [_count(x, "recall_values", 1) for x in recall_values],
        mode,
        str(thresholds),
        [_count(x, "k", 1) for x in k],
        None if at is None else float(at),
        float(exclude_window),
        float(eps_dist),
        float(eps_rot),
        metric,
        _threads(threads),
        _show(progress),
    )
    _warn(native.warnings())
    return VprEvaluation(native)


def _gt_file(value: Any) -> Any:
    """A ground truth for a shard's request: a path as it is, a matrix as a boolean array."""
    if value is None or isinstance(value, (str, os.PathLike)):
        return value
    return _bool_or_path(value)


def _vpr_eval_sharded(executor: Any, shards: Optional[int], scratch_dir: Any, **kw: Any) -> VprEvaluation:
    """:func:`vpr_eval` with the pass over the database rows (benchmark form) or over the
    tile pairs (a sequence against itself) in shards."""
    def request_of(scratch: Any) -> str:
        queries = kw["queries"]
        qs = [] if queries is None else list(queries) if isinstance(queries, (list, tuple)) else [queries]
        return _native.vpr_eval_request(
            _files(kw["database"], "database", scratch),
            [_file(_descriptor(q, "queries"), "queries", scratch) for q in qs],
            _file(kw["positions"], "positions", scratch),
            _file(_positions(kw["db_positions"], "db_positions"), "db_positions", scratch),
            _file(_positions(kw["query_positions"], "query_positions"), "query_positions", scratch),
            None if kw["radius"] is None else float(kw["radius"]),
            [_count(x, "recall_values", 1) for x in kw["recall_values"]],
            _file(kw["slam"], "slam", scratch), _file(_gt_file(kw["gt"]), "gt", scratch),
            _file(_gt_file(kw["gt_soft"]), "gt_soft", scratch), kw["layout"],
            _files(kw["descriptors"], "descriptors", scratch),
            kw["gt_format"], _file(kw["gt_times"], "gt_times", scratch), kw["slam_time_unit"],
            kw["mode"], str(kw["thresholds"]), [_count(x, "k", 1) for x in kw["k"]],
            None if kw["at"] is None else float(kw["at"]), float(kw["exclude_window"]),
            float(kw["eps_dist"]), float(kw["eps_rot"]), kw["metric"],
        )

    native = _on_executor((executor, shards, scratch_dir), kw, request_of, _native.merge_vpr_eval)
    return VprEvaluation(native)


class JoinResult(dict):
    """The ``join --json`` document (this ``dict`` is exactly it), with each component's
    joined trajectory as arrays in ``trajectories`` (``(timestamps s, positions N x 3,
    quaternions N x 4 as qx qy qz qw)``, in the order of ``components``), ``warnings``,
    ``summary()`` and ``write(out)``."""

    def __init__(self, native: Any):
        super().__init__(json.loads(native.json()))
        self._native = native
        self.trajectories: List[Tuple[np.ndarray, np.ndarray, np.ndarray]] = native.trajectories()
        self.warnings: List[str] = native.warnings()

    def summary(self) -> str:
        """The lines ``join`` prints."""
        return self._native.summary()

    def write(self, out: PathLike, dpi: int = 300) -> None:
        """Writes ``joined_<k>.tum``, ``join.json``, ``tradeoff.csv`` and the figures (SVG,
        PDF, and PNG at ``dpi``) into ``out``, as ``join --out``."""
        self._native.write_dir(os.fspath(out), dpi)


def report(
    config: PathLike,
    out: PathLike = "submerge-report",
    *,
    title: str = "submerge report",
    dpi: int = 300,
    threads: Optional[int] = None,
    progress: bool = True,
    executor: Any = None,
    shards: Optional[int] = None,
    scratch_dir: Optional[PathLike] = None,
) -> Dict[str, Any]:
    """Evaluates every dataset of an ``experiments.toml`` and writes the report into
    ``out`` (``submerge report``): ``summary.json``, ``summary.md``, ``summary.csv``,
    ``results/<dataset>.json``, the figures (SVG, PDF, PNG at ``dpi``) and ``report.html``.
    Returns the ``summary.json`` document.

    ``executor``: any ``concurrent.futures.Executor`` (a ``dask.distributed.Client``,
    ``submitit.AutoExecutor``, a ``ProcessPoolExecutor``) that evaluates the datasets in
    ``shards`` tasks (consecutive datasets each; default: its workers x 4), merged here
    into the same folder byte for byte; the dataset files must be on a filesystem the
    workers share. ``scratch_dir`` holds the partials (default: a temporary folder under the
    current directory).
    """
    config, out = os.path.abspath(os.fspath(config)), os.fspath(out)
    if executor is None:
        messages = _native.report(config, out, title, int(dpi), _threads(threads), _show(progress))
    else:
        scratch = _shards.Scratch(scratch_dir)
        try:
            request = _native.report_request(config, title)
            t, show = _threads(threads), _show(progress)
            messages = _shards.run(
                executor, request, shards, scratch, t,
                lambda parts: _native.merge_report(parts, out, int(dpi), t, show),
            )
        finally:
            scratch.close()
    _warn(messages)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def transferred_threshold(
    summary: PathLike,
    rule: str,
    descriptor: Optional[str] = None,
    held_out: Optional[str] = None,
) -> Dict[str, Any]:
    """The threshold a report's ``summary.json`` transfers to ``rule`` and ``descriptor``:
    to its dataset ``held_out`` (chosen by the other datasets), or with none to a new run
    (chosen by all of them). Returns ``{"threshold": tau* (None for -inf), "join_threshold":
    the threshold to pass to ``join(threshold=...)`` (just above tau*; None for -inf, where
    it depends on the run: pass ``threshold_from`` to ``join`` instead), "origin": where it
    came from}``."""
    tau, join_at, origin = _native.transferred_threshold(
        os.fspath(summary), rule, descriptor, held_out
    )
    return {"threshold": tau, "join_threshold": join_at, "origin": origin}


def join(
    slam: Union[PathLike, Trajectory],
    gt: Union[PathLike, Trajectory, None] = None,
    descriptors: Optional[Mapping[str, Any]] = None,
    *,
    rule: str,
    threshold: Optional[float] = None,
    threshold_from: Optional[PathLike] = None,
    held_out: Optional[str] = None,
    relative_pose: str = "same-place",
    out: Optional[PathLike] = None,
    metric: str = "cosine",
    eps_dist: float = 10.0,
    eps_rot: float = 20.0,
    gt_format: Optional[str] = None,
    gt_times: Optional[PathLike] = None,
    t_max_diff: float = 0.02,
    gt_max_gap: float = 0.1,
    slam_time_unit: Optional[str] = None,
    tradeoff_points: int = 24,
    screening: str = "auto",
    threads: Optional[int] = None,
    progress: bool = True,
) -> JoinResult:
    """Joins the submaps by ``rule`` at ``threshold`` (``submerge join``): one descriptor
    method at most (``{name: array or path}``), the ground truth optional (it confirms
    edges and gives the ATE). ``relative_pose``: ``same-place`` or ``gt``. ``out``: a
    folder to write as ``join --out`` does (or call ``write`` later). ``screening``: the
    precision of the products that screen the matched frame pairs (as for ``evaluate``;
    the same results). ``threshold_from``: a report's ``summary.json`` to take the threshold
    from instead (see :func:`transferred_threshold`; ``held_out`` names the report's dataset
    it is transferred to). Returns the ``--json`` document with the joined trajectories as
    arrays."""
    native = _native.join(
        _source(slam, "slam"),
        None if gt is None else _source(gt, "gt"),
        _named(descriptors, "descriptors", "descriptors"),
        rule,
        None if threshold is None else float(threshold),
        None if threshold_from is None else os.fspath(threshold_from),
        held_out,
        relative_pose,
        metric,
        float(eps_dist),
        float(eps_rot),
        gt_format,
        _optional_path(gt_times),
        float(t_max_diff),
        float(gt_max_gap),
        slam_time_unit,
        _count(tradeoff_points, "tradeoff_points"),
        screening,
        _threads(threads),
        _show(progress),
    )
    _warn(native.warnings())
    result = JoinResult(native)
    if out is not None:
        result.write(out)
    return result


from . import describe  # noqa: E402  (uses the names above)
