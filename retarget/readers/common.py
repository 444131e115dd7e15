"""What every reader shares: the raw capture it delivers, its option checks, quaternion helpers.

A reader turns its file into a :class:`RawCapture` (canonical segments in the source's own axes
and unit) and hands it to :func:`retarget.readers.normalise.finish_motion`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.errors import OptionError

#: Metres per unit of each length unit a capture may use.
UNIT_SCALES: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "cmu": 0.056444}


@dataclass
class RawCapture:
    """Canonical segment data as a source gives it: its own axes and length unit.

    Attributes:
        fps: frames per second.
        segments: canonical segment names, S of them, in CANONICAL_SEGMENTS order.
        positions: (N, S, 3) proximal-joint positions, source axes and unit.
        orientations: (N, S, 4) segment orientations in the source world, quaternions x, y, z, w.
        valid: (N, S) bool, True where the source measured the segment.
        head_top: (N, 3) top of the head where the source has it (BVH head End Site, Xsens
            pTopOfHead), else ``None``; only used to measure height.
        info: reader facts, merged into ``HumanMotion.info``.
    """

    fps: float
    segments: tuple[str, ...]
    positions: np.ndarray
    orientations: np.ndarray
    valid: np.ndarray
    head_top: np.ndarray | None = None
    info: dict[str, Any] = field(default_factory=dict)


# --- options ------------------------------------------------------------------------------------

def parse_unit(unit: str | float) -> tuple[str, float]:
    """(name, metres per unit) for a unit name in :data:`UNIT_SCALES` or a positive number."""
    if isinstance(unit, str):
        key = unit.strip().lower()
        aliases = {"in": "inch", "inches": "inch", "meter": "m", "metre": "m", "cmu_units": "cmu"}
        key = aliases.get(key, key)
        if key in UNIT_SCALES:
            return key, UNIT_SCALES[key]
        try:
            unit = float(key)
        except ValueError:
            raise OptionError(f"unknown unit {unit!r}: use one of {', '.join(UNIT_SCALES)} "
                              "or metres per unit") from None
    if isinstance(unit, bool) or not isinstance(unit, (int, float)):
        raise OptionError(f"unit must be a name or a number, got {unit!r}")
    scale = float(unit)
    if not math.isfinite(scale) or scale <= 0:
        raise OptionError(f"unit scale must be a positive number of metres per unit, got {unit!r}")
    return f"{scale:g} m", scale


def parse_up(up: str) -> str:
    """Validate an up-axis option: ``"y"`` or ``"z"``."""
    key = str(up).strip().lower()
    if key not in ("y", "z"):
        raise OptionError(f"up axis must be 'y' or 'z', got {up!r}")
    return key


def check_fps(fps: float) -> float:
    """Validate an fps option: a positive finite number."""
    try:
        rate = float(fps)
    except (TypeError, ValueError):
        raise OptionError(f"fps must be a number, got {fps!r}") from None
    if not math.isfinite(rate) or rate <= 0:
        raise OptionError(f"fps must be a positive number, got {fps!r}")
    return rate


# --- quaternions --------------------------------------------------------------------------------

def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions x, y, z, w (broadcasting, sign kept)."""
    ax, ay, az, aw = np.moveaxis(np.asarray(a, dtype=float), -1, 0)
    bx, by, bz, bw = np.moveaxis(np.asarray(b, dtype=float), -1, 0)
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def matrix_to_quat(matrix: np.ndarray) -> np.ndarray:
    """Quaternion x, y, z, w (w >= 0) of one proper rotation matrix (3, 3)."""
    return Rotation.from_matrix(matrix).as_quat(canonical=True)


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion x, y, z, w of a rotation by ``yaw`` rad about z."""
    return np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])


def normalize_quats(q: np.ndarray) -> np.ndarray:
    """Unit quaternions along the last axis."""
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    return q / np.where(n > 0, n, 1.0)


# --- gaps ---------------------------------------------------------------------------------------

def hold_invalid(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Replace invalid samples by the last valid one (the first valid one before any).

    Args:
        values: (N, J, D) samples; valid: (N, J) bool. A column with no valid sample is left as is.
    Returns:
        (N, J, D) copy with the invalid samples held.
    """
    n = values.shape[0]
    idx = np.where(valid, np.arange(n)[:, None], -1)
    last = np.maximum.accumulate(idx, axis=0)
    first = np.argmax(valid, axis=0)  # first valid frame per column (0 if none)
    last = np.where(last < 0, first[None, :], last)
    cols = np.arange(values.shape[1])[None, :]
    return values[last, cols]
