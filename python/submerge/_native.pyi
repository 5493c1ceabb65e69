"""Type stubs of the native module (the Rust library through PyO3). Users call the
functions of ``submerge`` and ``submerge.describe``, which document the keywords."""

from typing import Any, List, Optional, Sequence, Tuple

import numpy as np

__version__: str
HAS_ONNX: bool

class SubmergeError(ValueError): ...

class SubmergeFileNotFoundError(SubmergeError, FileNotFoundError):
    path: Optional[str]
    line: Optional[int]

class SubmergeOSError(SubmergeError, OSError):
    path: Optional[str]
    line: Optional[int]

class SubmergeParameterError(SubmergeError):
    keyword: Optional[str]
    keywords: Optional[Tuple[str, ...]]

class SubmergeInternalError(SubmergeError, RuntimeError): ...

class NativeEvaluation:
    def json(self) -> str: ...
    def table(self) -> str: ...
    def slam_json(self) -> str: ...
    def warnings(self) -> List[str]: ...
    def s_time(self) -> np.ndarray: ...
    def descriptor_names(self) -> List[str]: ...
    def s_vpr(self, name: str) -> np.ndarray: ...
    def s_vpr_frames(self, name: str) -> np.ndarray: ...
    def a_gt(self) -> np.ndarray: ...
    def submap_ids(self) -> np.ndarray: ...
    def submap_frames(self) -> np.ndarray: ...
    def curves(self) -> List[Tuple[str, Optional[str], float, np.ndarray]]: ...
    def operating_points(self) -> List[List[Tuple[str, float, Optional[float]]]]: ...
    def write_dir(self, dir: str) -> None: ...

class NativeJoin:
    def json(self) -> str: ...
    def summary(self) -> str: ...
    def warnings(self) -> List[str]: ...
    def trajectories(self) -> List[Tuple[np.ndarray, np.ndarray, np.ndarray]]: ...
    def write_dir(self, dir: str, dpi: int = 300) -> None: ...

class NativeVprEval:
    def json(self) -> str: ...
    def table(self) -> str: ...
    def warnings(self) -> List[str]: ...
    def curves(self) -> List[Tuple[str, np.ndarray]]: ...
    def predictions(
        self,
    ) -> List[Tuple[str, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]: ...
    def write_predictions(self, path: str) -> None: ...
    def write_plot(self, path: str, dpi: int = 300) -> None: ...

def evaluate(
    slam: Any,
    gt: Any,
    descriptors: List[Tuple[str, Any]],
    rules: Optional[List[str]],
    metric: str,
    eps_dist: float,
    eps_rot: float,
    gt_format: Optional[str],
    gt_times: Optional[str],
    t_max_diff: float,
    gt_max_gap: float,
    frame_times: Any,
    slam_time_unit: Optional[str],
    screening: str,
    threads: Optional[int],
    progress: bool,
    slam_merges: Any,
    slam_log: Optional[str],
) -> NativeEvaluation: ...
def transferred_threshold(
    summary: str, rule: str, descriptor: Optional[str], held_out: Optional[str]
) -> Tuple[Optional[float], Optional[float], str]: ...

def join(
    slam: Any,
    gt: Any,
    descriptors: List[Tuple[str, Any]],
    rule: str,
    threshold: Optional[float],
    threshold_from: Optional[str],
    held_out: Optional[str],
    relative_pose: str,
    metric: str,
    eps_dist: float,
    eps_rot: float,
    gt_format: Optional[str],
    gt_times: Optional[str],
    t_max_diff: float,
    gt_max_gap: float,
    slam_time_unit: Optional[str],
    tradeoff_points: int,
    screening: str,
    threads: Optional[int],
    progress: bool,
) -> NativeJoin: ...
def vpr_eval(
    similarity: List[Tuple[str, Any]],
    gt: Any,
    gt_soft: Any,
    layout: str,
    distance: bool,
    database: List[Tuple[str, Any]],
    queries: List[Any],
    slam: Any,
    descriptors: List[Tuple[str, Any]],
    gt_format: Optional[str],
    gt_times: Optional[str],
    slam_time_unit: Optional[str],
    query_slam: Any,
    query_gt: Any,
    query_descriptors: List[Any],
    positions: Optional[str],
    db_positions: Any,
    query_positions: Any,
    radius: Optional[float],
    recall_values: Sequence[int],
    mode: str,
    thresholds: str,
    k: Sequence[int],
    at: Optional[float],
    exclude_window: float,
    eps_dist: float,
    eps_rot: float,
    metric: str,
    threads: Optional[int],
    progress: bool,
) -> NativeVprEval: ...
def vpr_eval_request(
    database: List[Tuple[str, Optional[str]]],
    queries: List[Optional[str]],
    positions: Optional[str],
    db_positions: Optional[str],
    query_positions: Optional[str],
    radius: Optional[float],
    recall_values: Sequence[int],
    slam: Optional[str],
    gt: Optional[str],
    gt_soft: Optional[str],
    layout: str,
    descriptors: List[Tuple[str, Optional[str]]],
    gt_format: Optional[str],
    gt_times: Optional[str],
    slam_time_unit: Optional[str],
    mode: str,
    thresholds: str,
    k: Sequence[int],
    at: Optional[float],
    exclude_window: float,
    eps_dist: float,
    eps_rot: float,
    metric: str,
) -> str: ...
def evaluate_request(
    slam: Optional[str],
    gt: Optional[str],
    descriptors: List[Tuple[str, Optional[str]]],
    rules: Optional[List[str]],
    metric: str,
    eps_dist: float,
    eps_rot: float,
    gt_format: Optional[str],
    gt_times: Optional[str],
    t_max_diff: float,
    gt_max_gap: float,
    frame_times: Optional[str],
    slam_time_unit: Optional[str],
    screening: str,
    slam_merges: Optional[str],
    slam_log: Optional[str],
) -> str: ...
def run_shard(request: str, index: int, count: int, partial: str, threads: Optional[int]) -> None: ...
def merge_vpr_eval(partials: List[str], threads: Optional[int], progress: bool) -> NativeVprEval: ...
def merge_evaluate(partials: List[str], threads: Optional[int], progress: bool) -> NativeEvaluation: ...
def report(config: str, out: str, title: str, dpi: int, threads: Optional[int], progress: bool) -> List[str]: ...
def report_request(config: str, title: str) -> str: ...
def merge_report(partials: List[str], out: str, dpi: int, threads: Optional[int], progress: bool) -> List[str]: ...
def orb_bow(
    images: Any, vocabulary: str, features: int, threads: Optional[int], progress: bool
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, int, Optional[np.ndarray]]: ...
def hdc(
    images: Any,
    local_features: Optional[str],
    dims: int,
    grid_x: int,
    grid_y: int,
    seed: int,
    features: int,
    basis: Optional[str],
    save_basis: Optional[str],
    threads: Optional[int],
    progress: bool,
) -> np.ndarray: ...
def onnx(
    images: Any,
    model: str,
    size: Optional[Tuple[int, int]],
    mean: Optional[List[float]],
    std: Optional[List[float]],
    batch: int,
    threads: Optional[int],
    progress: bool,
) -> np.ndarray: ...
def train_vocabulary(
    images: Any, out: str, k: int, levels: int, seed: int, features: int, threads: Optional[int], progress: bool
) -> str: ...
