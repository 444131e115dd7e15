"""Figures of a learning run (paper figures 5 and 6) and of a weight sweep (figure 11), as PNG files.

Every function takes plain data (a :class:`retarget.learn.pibb.History` whose ``mean_info`` holds the figures
of :func:`retarget.learn.evaluation.figures`, or sweep rows), draws with matplotlib's non-interactive
Agg backend and writes the file atomically.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from retarget.files import atomic_write_bytes
from retarget.learn.cost import TERMS

_LABELS = {"stab": "stability", "pos": "position", "ori": "orientation", "traj": "trajectory (DTW)",
           "acc": "acceleration", "limit": "joint limits"}


def _figure(rows: int, cols: int, size: tuple[float, float]):
    # matplotlib takes about 0.4 s to import: loaded when a figure is drawn, not with the command line
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, constrained_layout=True)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def _save(fig, path: str | Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    atomic_write_bytes(Path(path), buf.getvalue())
    return Path(path)


def _series(infos: Sequence[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([i.get(key, np.nan) for i in infos], dtype=float)


def plot_learning(history, path: str | Path, title: str = "") -> Path:
    """Figure 5: per update, (a) the cost of the mean and each weighted term, (b) the mean ZMP distance
    from the support polygon centre, (c) the position error, (d) the orientation error."""
    infos = history.mean_info
    updates = np.arange(len(infos))
    fig, ax = _figure(2, 2, (11.0, 7.5))
    a = ax[0, 0]
    a.plot(updates, _series(infos, "cost"), color="black", lw=2, label="total")
    for term in TERMS:
        values = np.array([i.get("weighted", {}).get(term, 0.0) for i in infos])
        if np.any(values != 0):
            a.plot(updates, values, lw=1.2, label=f"w x {_LABELS[term]}")
    if np.all(_series(infos, "cost") > 0):
        a.set_yscale("log")
    a.set(xlabel="update", ylabel="cost of the mean (weighted, -)", title="(a) learning curve")
    a.legend(fontsize=8)
    ax[0, 1].plot(updates, _series(infos, "zmp_centre_distance_mm"), color="tab:blue",
                  label="mean over the motion")
    ax[0, 1].plot(updates, _series(infos, "zmp_margin_min_mm"), color="tab:red", ls="--",
                  label="min margin to the border")
    ax[0, 1].axhline(0.0, color="grey", lw=0.8)
    ax[0, 1].set(xlabel="update", ylabel="ZMP distance (mm)",
                 title="(b) ZMP: distance from the polygon centre")
    ax[0, 1].legend(fontsize=8)
    ax[1, 0].plot(updates, _series(infos, "position_error_mm"), color="tab:green")
    ax[1, 0].set(xlabel="update", ylabel="position error (mm)", title="(c) final effector position error")
    ax[1, 0].set_yscale("log")
    ax[1, 1].plot(updates, _series(infos, "orientation_error_rad"), color="tab:purple")
    ax[1, 1].set(xlabel="update", ylabel="orientation error (rad)",
                 title="(d) final effector orientation error")
    ax[1, 1].set_yscale("log")
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_motion(polygon: np.ndarray, centre: np.ndarray, zmps: dict[str, np.ndarray],
                paths: dict[str, np.ndarray], goal: np.ndarray, path: str | Path, title: str = "") -> Path:
    """Figure 6: (a) ZMP paths (N, 2) in the support polygon (top view), (b) effector paths (N, 3) with the
    goal.

    Args:
        polygon: (K, 2) m; centre: (2,) m; zmps, paths: label -> path; goal: (3,) m.
    """
    fig, ax = _figure(1, 2, (12.0, 5.0))
    a = ax[0, 0]
    closed = np.vstack([polygon, polygon[:1]])
    a.plot(1e3 * closed[:, 0], 1e3 * closed[:, 1], color="black", label="support polygon")
    a.plot(1e3 * centre[0], 1e3 * centre[1], "k+", ms=12, label="centre")
    for label, z in zmps.items():
        a.plot(1e3 * z[:, 0], 1e3 * z[:, 1], lw=1.2, label=label)
    a.set(xlabel="x (mm)", ylabel="y (mm)", title="(a) multibody ZMP", aspect="equal")
    a.legend(fontsize=8)
    b = ax[0, 1]
    for label, p in paths.items():
        b.plot(1e3 * p[:, 0], 1e3 * p[:, 2], lw=1.2, label=label)
        b.plot(1e3 * p[-1, 0], 1e3 * p[-1, 2], "o", ms=4)
    b.plot(1e3 * goal[0], 1e3 * goal[2], "r*", ms=12, label="goal")
    b.set(xlabel="x (mm)", ylabel="z (mm)", title="(b) effector path (side view)", aspect="equal")
    b.legend(fontsize=8)
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_sweep(rows: Sequence[dict[str, Any]], weight: str, path: str | Path, title: str = "") -> Path:
    """Figure 11: per value of the swept weight, the mean over the last updates of (a) the total cost and
    each weighted term, (b) the ZMP distance from the polygon centre, (c) position and (d) orientation error.

    Args:
        rows: one dict per run with ``weights`` (dict) and ``tail`` (dict of mean figures), as
            :func:`retarget.learn.sweep.run_sweep` returns them; runs with the same weight value are averaged.
        weight: the swept term (``stab``, ``traj``, ``acc``...).
    """
    values = sorted({float(r["weights"][weight]) for r in rows})

    def mean_of(key: str, sub: str | None = None) -> np.ndarray:
        out = []
        for v in values:
            picked = [r["tail"][key] if sub is None else r["tail"][key].get(sub, 0.0)
                      for r in rows if float(r["weights"][weight]) == v]
            out.append(float(np.mean(picked)))
        return np.array(out)

    fig, ax = _figure(2, 2, (11.0, 7.5))
    a = ax[0, 0]
    a.plot(values, mean_of("cost"), "o-", color="black", lw=2, label="total")
    for term in TERMS:
        curve = mean_of("weighted", term)
        if np.any(curve != 0):
            a.plot(values, curve, ".-", label=f"w x {_LABELS[term]}")
    a.set(xlabel=f"w_{weight}", ylabel="mean cost, last updates (-)", title="(a) cost")
    a.legend(fontsize=8)
    ax[0, 1].plot(values, mean_of("zmp_centre_distance_mm"), "o-", label="mean distance from the centre")
    ax[0, 1].plot(values, mean_of("zmp_margin_min_mm"), "s--", label="min margin to the border")
    ax[0, 1].set(xlabel=f"w_{weight}", ylabel="ZMP distance (mm)", title="(b) stability")
    ax[0, 1].legend(fontsize=8)
    ax[1, 0].plot(values, mean_of("position_error_mm"), "o-", color="tab:green")
    ax[1, 0].set(xlabel=f"w_{weight}", ylabel="position error (mm)", title="(c) reaching position")
    ax[1, 1].plot(values, mean_of("orientation_error_rad"), "o-", color="tab:purple")
    ax[1, 1].set(xlabel=f"w_{weight}", ylabel="orientation error (rad)", title="(d) reaching orientation")
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return _save(fig, path)
