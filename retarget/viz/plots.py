"""Report figures (matplotlib, Agg; no pyplot state): one function per figure, each returns a Figure.

Every figure has a fixed size in pixels (``figsize * DPI``), titles, and axis labels with units.
Times are seconds on the trajectory's clock (t_k = k / fps); the lead-in (the blend from the
standing posture into the first captured one) is shaded grey.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Polygon as PolygonPatch
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from retarget.contacts import runs
from retarget.files import atomic_write_bytes
from stabiliser.support import signed_distance

DPI = 100
ZMP_COLOUR = "#d62728"
COM_COLOUR = "#2ca02c"
POLYGON_COLOUR = "#1f5fbf"
HUMAN_COLOUR = "#6a3fb5"
ROBOT_COLOUR = "#1f77b4"
LEAD_IN_COLOUR = "#cccccc"
#: Left / right foot colours (footsteps, gait and foot drift).
SIDE_COLOURS = {"left": "#1f77b4", "right": "#ff7f0e"}
BASE_COLOUR = "#333333"


def new_figure(width_px: int, height_px: int) -> Figure:
    """A figure of exactly ``width_px`` x ``height_px`` pixels when saved at :data:`DPI`."""
    return Figure(figsize=(width_px / DPI, height_px / DPI), dpi=DPI, layout="constrained")


def save_png(fig: Figure, path: str | Path) -> Path:
    """Render the figure to PNG (its own size, :data:`DPI`) and write it atomically."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    atomic_write_bytes(Path(path), buf.getvalue())
    return Path(path)


def _lead_in(ax, trajectory) -> None:
    lead = int(trajectory.metadata.get("lead_in_frames", 0))
    tail = int(trajectory.metadata.get("lead_out_frames", 0))
    if lead > 0:
        ax.axvspan(0.0, lead / trajectory.fps, color=LEAD_IN_COLOUR, alpha=0.5, lw=0, label="lead-in")
    if tail > 0:
        end = trajectory.n_frames / trajectory.fps
        ax.axvspan(end - tail / trajectory.fps, end, color=LEAD_IN_COLOUR, alpha=0.5, lw=0)


def _clip_name(trajectory) -> str:
    source = trajectory.metadata.get("source")
    return Path(str(source)).name if source else "trajectory"


# -- balance ------------------------------------------------------------------------------------
def zmp_polygon(trajectory, soles: dict[str, np.ndarray], centre: np.ndarray,
                margin_polygon: np.ndarray | None = None, margin_m: float | None = None) -> Figure:
    """Top view: the soles, the support polygon and its centre, the ZMP path and the CoM projection.

    Args:
        trajectory: the trajectory.
        soles: side -> (4, 3) or (4, 2) sole corners, world, m.
        centre: (2,) the polygon centre the balance controller aims at, m.
        margin_polygon: (K, 2) the polygon shrunk by the solver's ZMP margin, drawn dotted.
        margin_m: that margin, m (for the legend).
    """
    fig = new_figure(800, 720)
    ax = fig.add_subplot()
    for i, (side, corners) in enumerate(sorted(soles.items())):
        ax.add_patch(PolygonPatch(np.asarray(corners)[:, :2], closed=True, facecolor="#e6e6e6",
                                  edgecolor="#555555",
                                  lw=1.2, label="soles" if i == 0 else None, zorder=1))
        c = np.asarray(corners)[:, :2].mean(axis=0)
        ax.annotate(f"{side} sole", c, ha="center", va="center", fontsize=9, color="#555555", zorder=2)
    polygon = np.asarray(trajectory.support_polygon)
    ax.add_patch(PolygonPatch(polygon, closed=True, fill=False, edgecolor=POLYGON_COLOUR, lw=2.0,
                              label="support polygon", zorder=3))
    if margin_polygon is not None:
        label = f"{1e3 * margin_m:.0f} mm margin" if margin_m else "margin"
        ax.add_patch(PolygonPatch(margin_polygon, closed=True, fill=False, edgecolor=POLYGON_COLOUR, lw=1.0,
                                  ls=":", label=label, zorder=3))
    com, zmp = trajectory.com[:, :2], trajectory.zmp
    ax.plot(zmp[:, 0], zmp[:, 1], color=ZMP_COLOUR, lw=1.0, alpha=0.85, label="ZMP (multibody)", zorder=4)
    ax.plot(com[:, 0], com[:, 1], color=COM_COLOUR, lw=2.2, label="CoM ground projection", zorder=5)
    ax.plot(*zmp[0], "o", color=ZMP_COLOUR, ms=6, zorder=6, label="ZMP start")
    ax.plot(*zmp[-1], "s", color=ZMP_COLOUR, ms=6, mfc="white", zorder=6, label="ZMP end")
    ax.plot(*centre, "+", color="black", ms=14, mew=2, zorder=7, label="polygon centre")
    margin = signed_distance(zmp, polygon)
    k = int(np.argmin(margin))
    ax.annotate(f"min margin {1e3 * margin[k]:.1f} mm\n(t = {k / trajectory.fps:.2f} s)", zmp[k],
                xytext=(12, -28), textcoords="offset points", fontsize=9,
                arrowprops={"arrowstyle": "->", "color": "#333333"}, zorder=8)
    pts = np.vstack([polygon, zmp, com] + [np.asarray(c)[:, :2] for c in soles.values()])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.08 * max(hi - lo)
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")
    ax.xaxis.set_major_locator(MaxNLocator(nbins=5))
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.set_xlabel("x, forward (m)")
    ax.set_ylabel("y, left (m)")
    fig.suptitle(f"ZMP in the support polygon ({trajectory.robot}, {_clip_name(trajectory)})")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False)
    return fig


def zmp_over_time(trajectory, centre: np.ndarray) -> Figure:
    """ZMP and CoM projection, x and y against time, with the support polygon's extent shaded."""
    fig = new_figure(1000, 620)
    axes = fig.subplots(2, 1, sharex=True)
    t = trajectory.times
    polygon = np.asarray(trajectory.support_polygon)
    for i, (ax, axis) in enumerate(zip(axes, ("x", "y"), strict=True)):
        _lead_in(ax, trajectory)
        lo, hi = polygon[:, i].min(), polygon[:, i].max()
        ax.axhspan(lo, hi, color=POLYGON_COLOUR, alpha=0.08, lw=0, label="support polygon bounds")
        ax.axhline(lo, color=POLYGON_COLOUR, lw=1.0)
        ax.axhline(hi, color=POLYGON_COLOUR, lw=1.0)
        ax.axhline(centre[i], color="black", lw=0.8, ls="--", label="polygon centre")
        ax.plot(t, trajectory.com[:, i], color=COM_COLOUR, lw=1.4, label="CoM projection")
        ax.plot(t, trajectory.zmp[:, i], color=ZMP_COLOUR, lw=1.2, label="ZMP")
        span = hi - lo
        ax.set_ylim(lo - 0.15 * span, hi + 0.15 * span)
        ax.set_ylabel(f"{axis} (m)")
        ax.grid(True, lw=0.4, alpha=0.5)
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False)
    axes[-1].set_xlabel("time (s)")
    axes[-1].set_xlim(0.0, trajectory.n_frames / trajectory.fps)
    fig.suptitle(f"ZMP and CoM projection against the support polygon bounds ({trajectory.robot}, "
                 f"{_clip_name(trajectory)})")
    return fig


def com_over_time(trajectory) -> Figure:
    """CoM position x, y, z against time (world, m)."""
    fig = new_figure(1000, 680)
    axes = fig.subplots(3, 1, sharex=True)
    t = trajectory.times
    for i, (ax, axis) in enumerate(zip(axes, ("x", "y", "z"), strict=True)):
        _lead_in(ax, trajectory)
        ax.plot(t, trajectory.com[:, i], color=COM_COLOUR, lw=1.4, label="CoM")
        ax.set_ylabel(f"{axis} (m)")
        ax.grid(True, lw=0.4, alpha=0.5)
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False)
    axes[-1].set_xlabel("time (s)")
    axes[-1].set_xlim(0.0, trajectory.n_frames / trajectory.fps)
    fig.suptitle(f"Centre of mass, world frame ({trajectory.robot}, {_clip_name(trajectory)})")
    return fig


# -- joints ---------------------------------------------------------------------------------------
def joint_group(trajectory, group: str, indices: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                columns: int = 4) -> Figure:
    """Small multiples: each joint of a group against time (deg), the range beyond its limits shaded.

    Args:
        indices: (G,) joint indices into ``trajectory.joint_names``.
        lower, upper: (J,) position limits of every joint, rad.
    """
    n = len(indices)
    cols = min(columns, n)
    rows = int(np.ceil(n / cols))
    fig = new_figure(max(300 * cols, 800), 190 * rows + 80)
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, squeeze=False)).ravel()
    t = trajectory.times
    for ax, j in zip(axes, indices, strict=False):  # spare axes stay empty
        q = np.degrees(trajectory.joint_positions[:, j])
        lo, hi = np.degrees(lower[j]), np.degrees(upper[j])
        finite = np.isfinite(lo) and np.isfinite(hi) and hi - lo < 1e4
        if finite:
            span = hi - lo
            y0, y1 = lo - 0.12 * span, hi + 0.12 * span
            ax.axhspan(y0, lo, color="#d62728", alpha=0.15, lw=0)
            ax.axhspan(hi, y1, color="#d62728", alpha=0.15, lw=0)
            ax.axhline(lo, color="#d62728", lw=0.8)
            ax.axhline(hi, color="#d62728", lw=0.8)
            ax.set_ylim(y0, y1)
        _lead_in(ax, trajectory)
        ax.plot(t, q, color=ROBOT_COLOUR, lw=1.2)
        ax.set_title(trajectory.joint_names[j], fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(True, lw=0.3, alpha=0.5)
    for ax in axes[n:]:
        ax.set_visible(False)
    for r in range(rows):
        axes[r * cols].set_ylabel("angle (deg)", fontsize=9)
    for ax in axes[max(0, n - cols):n]:
        ax.set_xlabel("time (s)", fontsize=9)
        ax.tick_params(labelbottom=True)
    fig.suptitle(f"Joint positions, {group} ({trajectory.robot}, {_clip_name(trajectory)})\n"
                 "beyond the position limits shaded red, lead-in grey", fontsize=11)
    return fig


def velocity_usage(trajectory, usage: np.ndarray, limiter_fraction: float | None = None) -> Figure:
    """Joint speed as a fraction of the URDF velocity limit: over time (heat map) and the peak per joint.

    Args:
        usage: (N, J) |velocity| / limit.
        limiter_fraction: the retargeter's speed limit (fraction), drawn on the bar chart.
    """
    line = (limiter_fraction, f"limiter ({limiter_fraction:g})") if limiter_fraction else None
    return limit_usage(trajectory, usage, "|joint velocity| / velocity limit", "URDF limit", line,
                       f"Velocity usage ({trajectory.robot}, {_clip_name(trajectory)})")


def torque_usage(trajectory, usage: np.ndarray, bound: float | None = None) -> Figure:
    """Joint torque as a fraction of the motor's limit (the trajectory's ``joint_torques``), over time
    and the peak per joint; ``bound``: the fraction the balance QP keeps the bounded joints within."""
    line = (bound, f"QP bound ({bound:g})") if bound else None
    return limit_usage(trajectory, usage, "|joint torque| / torque limit", "motor limit", line,
                       f"Torque usage ({trajectory.robot}, {_clip_name(trajectory)})")


def limit_usage(trajectory, usage: np.ndarray, quantity: str, limit_label: str,
                line: tuple[float, str] | None, title: str) -> Figure:
    """A joint quantity as a fraction of its limit: heat map over time, and the peak per joint.

    Args:
        usage: (N, J) |quantity| / limit. line: (fraction, label) drawn on the bar chart, or None.
    """
    names = list(trajectory.joint_names)
    j = len(names)
    fig = new_figure(1200, max(520, 16 * j + 160))
    grid = fig.add_gridspec(1, 2, width_ratios=(3, 1))
    heat = fig.add_subplot(grid[0, 0])
    bars = fig.add_subplot(grid[0, 1], sharey=heat)
    t = trajectory.times
    image = heat.imshow(np.nan_to_num(usage.T), aspect="auto", origin="upper", cmap="magma", vmin=0.0,
                        vmax=1.0,
                        extent=(t[0], t[-1] + 1 / trajectory.fps, j - 0.5, -0.5), interpolation="nearest")
    heat.set_yticks(range(j), names, fontsize=7)
    heat.set_xlabel("time (s)")
    heat.set_title(quantity)
    fig.colorbar(image, ax=heat, label="fraction of the limit", pad=0.01)
    peak = np.nan_to_num(np.nanmax(usage, axis=0)) if len(usage) else np.zeros(j)
    colours = [ZMP_COLOUR if p > 1.0 + 1e-9 else ROBOT_COLOUR for p in peak]
    bars.barh(range(j), peak, color=colours, height=0.7)
    bars.axvline(1.0, color="#d62728", lw=1.2, label=limit_label)
    if line is not None:
        bars.axvline(line[0], color="#555555", lw=1.0, ls="--", label=line[1])
    bars.set_xlim(0.0, max(1.1, float(peak.max()) * 1.05 if j else 1.1))
    bars.set_xlabel("peak fraction of the limit")
    bars.set_title("peak per joint")
    bars.tick_params(labelleft=False)
    bars.legend(loc="lower right", fontsize=8)
    bars.grid(True, axis="x", lw=0.4, alpha=0.5)
    fig.suptitle(title)
    return fig


def sole_pressure(trajectory, soles: dict[str, tuple[tuple[float, float], tuple[float, float]]],
                  margin: float | None = None) -> Figure:
    """Each sole's centre of pressure in its own sole (the trajectory's ``contact_wrenches``): the
    rectangle (sole frame, mm, x forward, y left), the margin the balance keeps, the CoP path
    coloured by time.

    Args:
        soles: side -> (x range, y range) of the sole rectangle, m, in ``retarget.trajectory.SOLES`` order.
        margin: the CoP margin (m), drawn as the inner dashed rectangle; None for none.
    """
    sides = list(soles)
    fig = new_figure(1100, 620)
    axes = fig.subplots(1, len(sides))
    w = np.asarray(trajectory.contact_wrenches)
    t = trajectory.times
    for i, (ax, side) in enumerate(zip(np.atleast_1d(axes), sides, strict=True)):
        (x0, x1), (y0, y1) = soles[side]
        ax.add_patch(Rectangle((1e3 * y0, 1e3 * x0), 1e3 * (y1 - y0), 1e3 * (x1 - x0), fill=False,
                               color="#333333", lw=1.5))
        if margin:
            ax.add_patch(Rectangle((1e3 * (y0 + margin), 1e3 * (x0 + margin)), 1e3 * (y1 - y0 - 2 * margin),
                                   1e3 * (x1 - x0 - 2 * margin), fill=False, color="#333333", lw=1.0,
                                   ls="--"))
        loaded = w[:, i, 2] > 1.0
        cop_x = -w[loaded, i, 4] / w[loaded, i, 2]
        cop_y = w[loaded, i, 3] / w[loaded, i, 2]
        points = ax.scatter(1e3 * cop_y, 1e3 * cop_x, c=t[loaded], s=6, cmap="viridis")
        ax.set_aspect("equal")
        ax.set_xlim(1e3 * y0 - 15, 1e3 * y1 + 15)
        ax.set_ylim(1e3 * x0 - 15, 1e3 * x1 + 15)
        ax.invert_xaxis()                        # seen from above, the robot's left on the left
        ax.set_xlabel("y (mm, left)")
        ax.set_ylabel("x (mm, forward)")
        ax.set_title(f"{side} sole ({int(loaded.sum())} loaded frames)")
        ax.grid(True, lw=0.4, alpha=0.5)
    fig.colorbar(points, ax=np.atleast_1d(axes).tolist(), label="time (s)", pad=0.02)
    fig.suptitle(f"Centre of pressure in each sole ({trajectory.robot}, {_clip_name(trajectory)})"
                 + ("; dashed: the balance's CoP margin" if margin else ""))
    return fig


def foot_drift(trajectory, drift: dict[str, dict[str, np.ndarray]]) -> Figure:
    """Sole position (mm) and orientation (deg) drift from the first frame, against time."""
    fig = new_figure(1000, 560)
    axes = fig.subplots(2, 1, sharex=True)
    t = trajectory.times
    styles = {"left": {"color": SIDE_COLOURS["left"]}, "right": {"color": SIDE_COLOURS["right"], "ls": "--"}}
    rows = (("position_mm", "position drift (mm)"), ("rotation_deg", "rotation drift (deg)"))
    for ax, (key, label) in zip(axes, rows, strict=True):
        _lead_in(ax, trajectory)
        for side, series in sorted(drift.items()):
            ax.plot(t, series[key], lw=1.4, label=f"{side} sole (max {series[key].max():.3g})",
                    **styles.get(side, {}))
        ax.set_ylabel(label)
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(loc="upper left", fontsize=9)
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 4), useOffset=False)
    axes[-1].set_xlabel("time (s)")
    axes[-1].set_xlim(0.0, trajectory.n_frames / trajectory.fps)
    fig.suptitle(f"Foot drift from the first frame ({trajectory.robot}, {_clip_name(trajectory)})")
    return fig


# -- stepping -------------------------------------------------------------------------------------
def _placed(corners: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """(4, 2) sole-frame corners (4, 2 or 3) turned by ``yaw`` and moved to (x, y), world."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.asarray(corners, dtype=float)[:, :2] @ np.array([[c, s], [-s, c]]) + [x, y]


def footstep_order(footsteps: np.ndarray) -> np.ndarray:
    """Row indices of a (K, 9) footstep table in time order (first frame, then side)."""
    steps = np.asarray(footsteps, dtype=float)
    return np.lexsort((steps[:, 0], steps[:, 4]))


def footsteps(trajectory, soles: dict[str, np.ndarray], sides: tuple[str, ...] = ("left", "right")) -> Figure:
    """Top view of a stepping trajectory: the robot's footsteps (filled sole rectangles, numbered in
    time order), the person's footprints they come from (scaled, placed in the robot's world; the
    same rectangle, dashed) and the base path.

    Args:
        trajectory: a trajectory with ``footsteps`` (K, 9), columns
            :data:`retarget.footsteps.FOOTSTEP_COLUMNS`.
        soles: side -> (4, 3) or (4, 2) sole rectangle corners in the sole frame, m.
        sides: the side names of the table's side column (0, 1).
    """
    steps = np.asarray(trajectory.footsteps, dtype=float)
    base = np.asarray(trajectory.base_position, dtype=float)[:, :2]
    robot = {i: _placed(soles[sides[int(r[0])]], r[1], r[2], r[3]) for i, r in enumerate(steps)}
    person = {i: _placed(soles[sides[int(r[0])]], r[6], r[7], r[8]) for i, r in enumerate(steps)}
    pts = np.vstack([base, *robot.values(), *person.values()])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.05 * max(float(max(hi - lo)), 0.5)
    lo, hi = lo - pad, hi + pad
    width = 1400
    height = int(np.clip(width * (hi[1] - lo[1]) / (hi[0] - lo[0]) + 190, 360, 1100))
    fig = new_figure(width, height)
    ax = fig.add_subplot()
    labelled: set[str] = set()
    for number, i in enumerate(footstep_order(steps), start=1):
        side = sides[int(steps[i, 0])]
        colour = SIDE_COLOURS.get(side, ROBOT_COLOUR)
        first = side not in labelled
        labelled.add(side)
        ax.add_patch(PolygonPatch(person[i], closed=True, fill=False, edgecolor=colour, lw=1.0, ls="--",
                                  label=f"person {side} footprint (scaled)" if first else None, zorder=2))
        ax.add_patch(PolygonPatch(robot[i], closed=True, facecolor=colour, edgecolor=colour, alpha=0.45,
                                  lw=1.0, label=f"robot {side} footstep" if first else None, zorder=3))
        ax.annotate(str(number), robot[i].mean(axis=0), ha="center", va="center", fontsize=7, zorder=5)
    ax.plot(base[:, 0], base[:, 1], color=BASE_COLOUR, lw=1.4, label="base path", zorder=4)
    ax.plot(*base[0], "o", color=BASE_COLOUR, ms=5, zorder=4, label="base start")
    ax.plot(*base[-1], "s", color=BASE_COLOUR, ms=5, mfc="white", zorder=4, label="base end")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.set_xlabel("x, forward (m)")
    ax.set_ylabel("y, left (m)")
    fig.legend(loc="outside lower center", ncol=4, fontsize=9, frameon=False)
    fig.suptitle(f"Footsteps, top view ({trajectory.robot}, {_clip_name(trajectory)}): robot footsteps "
                 f"filled and numbered in time order, the person's scaled footprints dashed")
    return fig


def gait(trajectory, sides: tuple[str, ...] = ("left", "right")) -> Figure:
    """Gait diagram: per foot, the frames the person's foot (``human_contacts``) and the robot's sole
    (``contacts``) are on the ground, as bars against time; robot stances carry the number of their
    footstep (the order of :func:`footsteps`). A row without its flags says so."""
    fig = new_figure(1200, 420)
    ax = fig.add_subplot()
    dt = 1.0 / trajectory.fps
    rows = [(who, i, side) for i, side in enumerate(sides) for who in ("person", "robot")]
    flags = {"person": trajectory.human_contacts, "robot": trajectory.contacts}
    _lead_in(ax, trajectory)
    for r, (who, i, side) in enumerate(rows):
        y = len(rows) - 1 - r
        contact = flags[who]
        if contact is None:
            ax.text(0.5 * trajectory.n_frames * dt, y, "not recorded", ha="center", va="center", fontsize=9,
                    color="#555555")
            continue
        bars = [(a * dt, (b - a + 1) * dt) for a, b, on in runs(np.asarray(contact)[:, i]) if on]
        colour = SIDE_COLOURS.get(side, ROBOT_COLOUR)
        ax.broken_barh(bars, (y - 0.35, 0.7), facecolors=colour, alpha=0.45 if who == "person" else 0.9,
                       edgecolor=colour, lw=0.8)
    if trajectory.footsteps is not None:
        steps = np.asarray(trajectory.footsteps, dtype=float)
        for number, k in enumerate(footstep_order(steps), start=1):
            side = int(steps[k, 0])
            r = rows.index(("robot", side, sides[side]))
            mid = 0.5 * (steps[k, 4] + steps[k, 5] + 1) * dt
            ax.text(mid, len(rows) - 1 - r, str(number), ha="center", va="center", fontsize=7, color="white",
                    zorder=5)
    ax.set_yticks(range(len(rows)), [f"{who} {side}" for who, _, side in reversed(rows)])
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.set_xlim(0.0, trajectory.n_frames * dt)
    ax.set_xlabel("time (s)")
    ax.grid(True, axis="x", lw=0.4, alpha=0.5)
    if int(trajectory.metadata.get("lead_in_frames", 0)) > 0:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9, frameon=False)
    fig.suptitle(f"Gait: feet on the ground, person against robot ({trajectory.robot}, "
                 f"{_clip_name(trajectory)}); robot stances numbered by footstep")
    return fig


# -- imitation ------------------------------------------------------------------------------------
def _break_wraps(values: np.ndarray) -> np.ndarray:
    """The series with a gap (NaN) where it jumps by more than 180 deg (an azimuth wrapping round)."""
    out = np.asarray(values, dtype=float).copy()
    jump = np.abs(np.diff(out)) > 180.0
    out[1:][jump] = np.nan
    return out


def fidelity(trajectory, series: dict, columns: int = 2) -> Figure:
    """Each posture descriptor over time, person against robot (deg), with the mean error."""
    names = list(series)
    n = max(1, len(names))
    cols = min(columns, n)
    rows = int(np.ceil(n / cols))
    fig = new_figure(600 * cols, 200 * rows + 70)
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, squeeze=False)).ravel()
    for ax, name in zip(axes, names, strict=False):  # spare axes stay empty
        s = series[name]
        _lead_in(ax, trajectory)
        ax.plot(s.time, _break_wraps(s.human), color=HUMAN_COLOUR, lw=1.4, label="person")
        ax.plot(s.time, _break_wraps(s.robot), color=ROBOT_COLOUR, lw=1.4, ls="--", label="robot")
        err = s.error()
        if np.isfinite(err).any():
            ax.set_title(f"{name.replace('_', ' ')}: mean error {float(np.nanmean(err)):.1f} deg",
                         fontsize=10)
        else:
            ax.set_title(f"{name.replace('_', ' ')}: not compared", fontsize=10)
            ax.text(0.5, 0.5, "undefined on every frame (arm elevation below 30 deg)", transform=ax.transAxes,
                    ha="center", va="center", fontsize=9, color="#555555")
        ax.set_ylabel("deg", fontsize=9)
        ax.tick_params(labelsize=8)
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.set_xlim(0.0, trajectory.n_frames / trajectory.fps)
    for ax in axes[len(names):]:
        ax.set_visible(False)
    for ax in axes[max(0, len(names) - cols):len(names)]:
        ax.set_xlabel("time (s)", fontsize=9)
        ax.tick_params(labelbottom=True)
    if names:
        axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(f"Imitation fidelity per descriptor, person vs {trajectory.robot} "
                 f"({_clip_name(trajectory)})")
    return fig
