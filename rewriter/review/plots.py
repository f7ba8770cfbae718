"""The review's plots, drawn with matplotlib's Agg/SVG backends (no display is ever opened).

Two plots, shared by the review page and ``simulate --plot``:

- the path over the workspace: the intended targets, and where the
  identified robot lands running the program as written and rewritten, with
  the landing errors multiplied by an exaggeration factor (stated on the plot);
- the landing error of each target, as written and rewritten, on a log scale.

Large programs are decimated (every k-th target on the path, the largest
error of each bin on the error plot) and the plot says so; an SVG of a
100k-target program stays a few hundred kilobytes.
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from rewriter.review.model import Geometry

#: At most this many targets drawn on the path plot, and bins on the error plot.
PATH_POINTS = 3000
ERROR_BINS = 1500

_WRITTEN, _REWRITTEN, _INTENDED = "#c0392b", "#1f6fb4", "#7f7f7f"


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # never a display: CI and servers have none
    matplotlib.rcParams["svg.fonttype"] = "none"  # text stays text: smaller and searchable
    matplotlib.rcParams["svg.hashsalt"] = "rewriter"  # the same input gives the same SVG
    import matplotlib.pyplot as plt

    return plt


def auto_exaggeration(geometry: Geometry) -> float:
    """A factor that draws the largest landing error as written at about a tenth of the workspace's span.

    Rounded down to 1, 2 or 5 times a power of ten, so the plot states a round number.
    """
    if geometry.plane is None or not len(geometry.intended):
        return 1.0
    xy = geometry.intended[:, list(geometry.plane)]
    span = float(np.ptp(xy, axis=0).max())
    error = float(np.linalg.norm(geometry.error_before[:, list(geometry.plane)], axis=1).max())
    if error <= 0 or span <= 0:  # one target (or one place): nothing to scale by
        return 1.0
    raw = 0.1 * span / error
    power = 10 ** math.floor(math.log10(raw))
    # Never below 1: the plot exaggerates or shows errors as they are, it never shrinks them.
    return float(max(1.0, max((m * power for m in (1, 2, 5) if m * power <= raw), default=power)))


def draw_path(ax, geometry: Geometry, exaggerate: float) -> None:
    """The intended path and the predicted landings as written and rewritten, errors times ``exaggerate``."""
    if geometry.plane is None or not len(geometry.intended):
        ax.text(0.5, 0.5, "no planar workspace to draw", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        return
    columns = list(geometry.plane)
    step = max(1, math.ceil(len(geometry.intended) / PATH_POINTS))
    picked = np.arange(0, len(geometry.intended), step)
    intended = geometry.intended[picked][:, columns]
    written = intended + exaggerate * geometry.error_before[picked][:, columns]
    rewritten = intended + exaggerate * geometry.error_after[picked][:, columns]
    ax.plot(*intended.T, color=_INTENDED, lw=0.8, label="intended")
    ax.plot(*written.T, color=_WRITTEN, lw=0.9, marker="o" if len(picked) <= 200 else None, ms=3,
            label="lands as written")
    ax.plot(*rewritten.T, color=_REWRITTEN, lw=0.9, marker="o" if len(picked) <= 200 else None, ms=3,
            label="lands rewritten")
    x_name, y_name = (geometry.pose_names[c] for c in columns)
    ax.set_xlabel(f"{x_name} [{geometry.units[columns[0]]}]")
    ax.set_ylabel(f"{y_name} [{geometry.units[columns[1]]}]")
    ax.set_aspect("equal", adjustable="datalim")
    note = f"landing errors exaggerated ×{exaggerate:g}"
    if step > 1:
        note += f"; one target in {step} of {len(geometry.intended)} drawn"
    ax.set_title(f"path over the workspace, target to target\n({note})", fontsize=9)
    ax.legend(fontsize=8, loc="best")
    ax.grid(True, lw=0.3)


def draw_errors(ax, geometry: Geometry, error_unit: str) -> None:
    """The landing error of each target, as written and rewritten (log scale; per-bin maxima when large)."""
    if not len(geometry.intended):
        ax.text(0.5, 0.5, "no targets", ha="center", va="center", transform=ax.transAxes)
        ax.set_axis_off()
        return
    lengths = [i for i, u in enumerate(geometry.units) if u == error_unit]
    before = np.linalg.norm(geometry.error_before[:, lengths], axis=1)
    after = np.linalg.norm(geometry.error_after[:, lengths], axis=1)
    index = np.arange(1, len(before) + 1)
    title = "landing error per target"
    if len(before) > ERROR_BINS:
        index, before, after = _binned_maxima(index, before, after, ERROR_BINS)
        title += f"\n(largest of each bin of {math.ceil(len(geometry.intended) / ERROR_BINS)} targets)"
    floor = 1e-9
    style = {"marker": "o", "ms": 3} if len(index) <= 200 else {}
    ax.semilogy(index, np.maximum(before, floor), color=_WRITTEN, lw=0.9, label="as written", **style)
    ax.semilogy(index, np.maximum(after, floor), color=_REWRITTEN, lw=0.9, label="rewritten", **style)
    ax.set_xlabel("target (in program order)")
    ax.set_ylabel(f"landing error [{error_unit}]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8, loc="best")
    ax.grid(True, which="both", lw=0.3)


def _binned_maxima(index: np.ndarray, before: np.ndarray, after: np.ndarray, bins: int):
    """Per bin of consecutive targets: its first index and the largest errors before and after."""
    size = math.ceil(len(index) / bins)
    padded = size * math.ceil(len(index) / size)

    def maxima(values: np.ndarray) -> np.ndarray:
        return np.pad(values, (0, padded - len(values)), constant_values=-np.inf).reshape(-1, size).max(axis=1)
    return index[::size], maxima(before), maxima(after)


def svg(draw, *args, size: tuple[float, float] = (6.4, 4.8)) -> str:
    """One plot as an SVG document (without the XML prolog, to inline in HTML)."""
    plt = _pyplot()
    figure, ax = plt.subplots(figsize=size)
    try:
        draw(ax, *args)
        figure.tight_layout()
        buffer = io.StringIO()
        figure.savefig(buffer, format="svg", metadata={"Date": None})
    finally:
        plt.close(figure)
    text = buffer.getvalue()
    return text[text.index("<svg"):]


def save_plots(path: Path, geometry: Geometry, exaggerate: float, error_unit: str) -> None:
    """Both plots side by side in one PNG or SVG file (``simulate --plot``)."""
    plt = _pyplot()
    figure, (left, right) = plt.subplots(1, 2, figsize=(12.8, 5.2))
    try:
        draw_path(left, geometry, exaggerate)
        draw_errors(right, geometry, error_unit)
        figure.tight_layout()
        fmt = path.suffix.lower().lstrip(".")
        buffer = io.BytesIO()
        figure.savefig(buffer, format=fmt, dpi=110, metadata={"Date": None} if fmt == "svg" else None)
    finally:
        plt.close(figure)
    from rewriter.text.files import write_atomically

    write_atomically(path, buffer.getvalue())
