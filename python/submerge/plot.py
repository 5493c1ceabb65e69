"""Figures on matplotlib ``Axes``, in the style of the paper's figures: precision-coverage
curves (Fig. 5), frame-level precision-recall curves, the distance matrices (Fig. 4) and
trajectories coloured by submap. matplotlib is an optional dependency
(``pip install 'submerge[plot]'``).

>>> fig, ax = plt.subplots(figsize=(3.5, 2.6))
>>> submerge.plot.curves(ax, ev)
"""

from __future__ import annotations

from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence

import numpy as np

try:
    import matplotlib
    import matplotlib.pyplot as plt  # noqa: F401  (users expect it importable with this module)
    from matplotlib.axes import Axes
except ImportError as e:  # pragma: no cover - tested by a subprocess without matplotlib
    raise ImportError(
        "submerge.plot needs matplotlib: pip install matplotlib (or pip install 'submerge[plot]')"
    ) from e

from . import Evaluation, JoinResult, Trajectory, VprEvaluation

__all__ = ["curves", "pr_curves", "matrices", "trajectory", "joined", "RULE_STYLES", "submap_colours"]

#: Line style of each rule, as in the paper's Fig. 5 (solid VPR, dashed time, dotted
#: combinations).
RULE_STYLES: Dict[str, Dict[str, Any]] = {
    "time": {"linestyle": (0, (5, 2)), "color": "0.35"},
    "vpr": {"linestyle": "-"},
    "comb1": {"linestyle": (0, (1, 1.5))},
    "comb2": {"linestyle": (0, (4, 1.5, 1, 1.5))},
}


def submap_colours(count: int) -> List[Any]:
    """``count`` distinguishable colours for submaps (tab20, then tab20b and tab20c)."""
    cmaps = [matplotlib.colormaps[n] for n in ("tab20", "tab20b", "tab20c")]
    palette = [c(k) for c in cmaps for k in range(20)]
    # Even entries first: neighbours in tab20 are the light and dark of one hue.
    palette = palette[0::2] + palette[1::2]
    return [palette[k % len(palette)] for k in range(count)]


def _style(ax: Axes, xlabel: str, ylabel: str) -> None:
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(0.0, 1.02)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, color="0.9", linewidth=0.6)
    ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)


def _results(evaluation: Any) -> List[Dict[str, Any]]:
    """Each result as ``{rule, descriptor, auc, coverage, precision}`` from an
    :class:`Evaluation` or its ``to_dict()``."""
    if isinstance(evaluation, Evaluation):
        return [
            {"rule": r.rule, "descriptor": r.descriptor, "auc": r.auc, "coverage": r.coverage, "precision": r.precision}
            for r in evaluation.results
        ]
    out = []
    for r in evaluation["results"]:
        c = np.array([p["coverage"] for p in r["curve"]], dtype=float)
        p = np.array([p["precision"] for p in r["curve"]], dtype=float)
        out.append({"rule": r["rule"], "descriptor": r["descriptor"], "auc": r["auc"], "coverage": c, "precision": p})
    return out


def curves(
    ax: Axes,
    evaluation: Any,
    *,
    rules: Optional[Iterable[str]] = None,
    descriptors: Optional[Iterable[str]] = None,
    auc_in_legend: bool = True,
    legend: bool = True,
    slam_merging: bool = True,
    **line_kwargs: Any,
) -> List[Any]:
    """Draws the precision-coverage curve of every result (or those of ``rules`` and
    ``descriptors``) of an :class:`Evaluation` (or its ``to_dict()``), each from
    (coverage 0, precision 1) as its AUC is computed: a line style per rule, and a colour
    per rule (one descriptor) or per descriptor (several). With ``slam_merging`` (and the
    evaluation's ``slam_merges``), the SLAM system's own merging is a marker, as in the
    paper's Fig. 5. Returns the lines (and the marker)."""
    rules = None if rules is None else set(rules)
    descriptors = None if descriptors is None else set(descriptors)
    chosen = [
        r
        for r in _results(evaluation)
        if (rules is None or r["rule"] in rules)
        and (descriptors is None or r["descriptor"] is None or r["descriptor"] in descriptors)
    ]
    names = list(dict.fromkeys(r["descriptor"] for r in chosen if r["descriptor"] is not None))
    tab10 = matplotlib.colormaps["tab10"].colors
    # one descriptor: a colour per rule; several: a colour per descriptor, a style per rule
    by_rule = len(names) <= 1
    colours = dict(zip(names, tab10))
    rule_colours = {"vpr": tab10[0], "comb1": tab10[1], "comb2": tab10[2]}
    lines = []
    for r in chosen:
        kind = r["rule"].split(":")[0]
        style = dict(RULE_STYLES.get(kind, {"linestyle": "-"}))
        if by_rule and kind in rule_colours:
            style["color"] = rule_colours[kind]
        elif by_rule and kind == "comb":
            style["color"] = tab10[3 + len(lines) % 6]
        elif r["descriptor"] is not None:
            style["color"] = colours[r["descriptor"]]
        style.update(line_kwargs)
        label = r["rule"] if r["descriptor"] is None else f"{r['rule']} ({r['descriptor']})"
        if auc_in_legend:
            label += f", AUC {r['auc']:.3f}"
        x = np.concatenate([[0.0], r["coverage"]])
        y = np.concatenate([[1.0], r["precision"]])
        (line,) = ax.plot(x, y, label=label, linewidth=1.2, **style)
        lines.append(line)
    point = _slam_merging(evaluation) if slam_merging else None
    if point is not None:
        (marker,) = ax.plot(
            [point["coverage"]], [point["precision"]], linestyle="none", marker="^",
            markersize=7, markerfacecolor="gold", markeredgecolor="black", clip_on=False,
            label=f"SLAM's own merging (c {point['coverage']:.3f}, p {point['precision']:.3f})",
        )
        lines.append(marker)
    _style(ax, "coverage", "precision")
    if legend and lines:
        _legend(ax, len(lines))
    return lines


def _slam_merging(evaluation: Any) -> Optional[Dict[str, Any]]:
    if isinstance(evaluation, Mapping):
        return evaluation.get("slam_merging")
    return getattr(evaluation, "slam_merging", None)


def _legend(ax: Axes, entries: int) -> None:
    """Inside where it covers the least (a few entries), else outside on the right."""
    if entries <= 4:
        ax.legend(loc="best", fontsize="x-small", framealpha=0.7, handlelength=2.5)
    else:
        ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize="x-small", frameon=False, handlelength=2.5)


def pr_curves(ax: Axes, result: VprEvaluation, *, legend: bool = True, **line_kwargs: Any) -> List[Any]:
    """Draws the precision-recall curve of every method of :func:`submerge.vpr_eval`'s
    result, from (recall 0, precision 1) as its AUC is computed. Returns the lines."""
    lines = []
    methods = result.get("methods") or [dict(result, name=next(iter(result.curves), ""))]
    aucs = {m.get("name", ""): m["auc"] for m in methods}
    for (name, points), colour in zip(result.curves.items(), matplotlib.colormaps["tab10"].colors):
        x = np.concatenate([[0.0], points[:, 2]])
        y = np.concatenate([[1.0], points[:, 1]])
        auc = aucs.get(name, result.get("auc"))
        label = f"{name}, AUC {auc:.3f}" if auc is not None else name
        (line,) = ax.plot(x, y, label=label, color=colour, linewidth=1.2, **line_kwargs)
        lines.append(line)
    _style(ax, "recall", "precision")
    if legend and lines:
        _legend(ax, len(lines))
    return lines


def matrices(axes: Sequence[Axes], evaluation: Evaluation, descriptor: Optional[str] = None) -> List[Any]:
    """Draws ``S_time`` (s), ``S_vpr`` of ``descriptor`` (the first by default) and
    ``A_gt`` (black: adjacent) on three axes, as in the paper's Fig. 4, the distances with
    colour bars, the submap ids on the ticks. Returns the images."""
    if len(axes) != 3:
        raise ValueError("matrices needs three axes: S_time, S_vpr, A_gt")
    if descriptor is None and evaluation.s_vpr:
        descriptor = next(iter(evaluation.s_vpr))
    panels = [("$S_{time}$ (s)", evaluation.s_time, "viridis")]
    if descriptor is not None:
        panels.append((f"$S_{{vpr}}$ ({descriptor})", evaluation.s_vpr[descriptor], "viridis"))
    panels.append(("$A_{gt}$", evaluation.a_gt.astype(float), "Greys"))
    ids = [str(i) for i in evaluation.submap_ids]
    images = []
    for ax, (title, m, cmap) in zip(axes, panels):
        im = ax.imshow(m, cmap=cmap, interpolation="nearest")
        ax.set_title(title)
        step = max(1, -(-len(ids) // 8))  # at most 8 labelled ticks
        ticks = list(range(0, len(ids), step))
        ax.set_xticks(ticks, [ids[t] for t in ticks])
        ax.set_yticks(ticks, [ids[t] for t in ticks])
        ax.set_xlabel("submap")
        if cmap != "Greys":  # A_gt is boolean: black is adjacent
            ax.figure.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
        images.append(im)
    return images


def trajectory(
    ax: Axes,
    gt: Trajectory,
    submaps: Optional[np.ndarray] = None,
    *,
    plane: str = "xy",
    legend: bool = True,
) -> List[Any]:
    """Draws ground-truth positions coloured by submap (``submaps``: the submap id of each
    row of ``gt``, or ``gt.submaps``), on the ``plane`` (``xy``, ``xz`` or ``yz``), with
    equal axes in metres. Returns the lines."""
    labels = gt.submaps if submaps is None else np.asarray(submaps)
    axes = {"x": 0, "y": 1, "z": 2}
    i, j = axes[plane[0]], axes[plane[1]]
    lines = []
    if labels is None:
        (line,) = ax.plot(gt.positions[:, i], gt.positions[:, j], color="0.3", linewidth=1.0)
        lines.append(line)
    else:
        ids = list(dict.fromkeys(labels.tolist()))
        for sid, colour in zip(ids, submap_colours(len(ids))):
            p = np.where(labels[:, None] == sid, gt.positions, np.nan)
            (line,) = ax.plot(p[:, i], p[:, j], color=colour, linewidth=1.2, label=f"#{sid}")
            lines.append(line)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{plane[0]} (m)")
    ax.set_ylabel(f"{plane[1]} (m)")
    ax.grid(True, color="0.9", linewidth=0.6)
    if legend and len(lines) > 1:
        ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize="x-small", title="submap", frameon=False)
    return lines


def joined(ax: Axes, result: JoinResult, *, plane: str = "xy", legend: bool = True) -> List[Any]:
    """Draws each joined component of :func:`submerge.join`'s result (its joined poses, each
    in the frame of its own first submap, as SLAM gives them: components are not aligned
    with each other), one colour per component. Returns the lines."""
    axes = {"x": 0, "y": 1, "z": 2}
    i, j = axes[plane[0]], axes[plane[1]]
    lines = []
    comps = result["components"]
    for (t, p, _), c, colour in zip(result.trajectories, comps, submap_colours(len(comps))):
        ids = [str(s) for s in c["submaps"]]
        label = ("submap " if len(ids) == 1 else "submaps ") + ", ".join(ids)
        (line,) = ax.plot(p[:, i], p[:, j], color=colour, linewidth=1.2, label=label)
        lines.append(line)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"{plane[0]} (m)")
    ax.set_ylabel(f"{plane[1]} (m)")
    ax.grid(True, color="0.9", linewidth=0.6)
    if legend and lines:
        ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize="x-small", frameon=False)
    return lines
