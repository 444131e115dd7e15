"""The robot model an export is computed with, and the trajectory's configurations on it.

An export that needs bodies (forward kinematics) or the robot's joint order resolves a model:

* ``--urdf URDF`` (optionally with ``--profile``): that URDF, floating base (Pinocchio free flyer);
* ``--profile PROFILE.yaml``: the profile's URDF;
* otherwise the bundled profile named by ``--robot`` or, by default, by the trajectory's ``robot``
  field (``talos``, ``g1``).

The *robot's joint order* is the model's order of its 1-DoF joints (Pinocchio's depth-first order of
the URDF tree), the order of :attr:`ik.robot.Robot.joint_names`; trajectories written by
``retarget convert`` already use it. Joints are matched **by name**, so a trajectory whose columns
are a permutation of the model's joints is reordered, and one whose joints differ is rejected.

Configurations follow Pinocchio: ``q`` (nq,) = [base position (3) world m, base quaternion
x, y, z, w (4), joint angles rad]; joints of the model that are not 1-DoF stay at ``pin.neutral``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from ik.robot import load_robot
from retarget.errors import InputError, OptionError, ProfileError
from retarget.trajectory import Trajectory

#: Largest accepted deviation of a base quaternion's norm from 1 (the quaternion is normalised).
QUATERNION_NORM_TOLERANCE = 1e-4


@dataclass(frozen=True)
class ExportModel:
    """A floating-base robot model for exports.

    Attributes:
        name: robot name (the profile name, or the URDF's stem).
        model: Pinocchio model, root joint a free flyer (joint 1).
        joint_names: (J,) the robot's 1-DoF joints in model order.
        idx_q: (J,) their indices in ``q``.
        urdf: the URDF the model was built from.
    """

    name: str
    model: pin.Model
    joint_names: tuple[str, ...]
    idx_q: np.ndarray
    urdf: Path


def _from_pinocchio(name: str, model: pin.Model, urdf: Path) -> ExportModel:
    ids = [j for j in range(2, model.njoints) if model.joints[j].nq == 1]
    return ExportModel(name=name, model=model, joint_names=tuple(model.names[j] for j in ids),
                       idx_q=np.array([model.joints[j].idx_q for j in ids], dtype=int), urdf=Path(urdf))


@lru_cache(maxsize=8)
def _bundled(name: str) -> ExportModel:
    robot = load_robot(name)
    return _from_pinocchio(robot.name, robot.model, robot.profile.urdf)


def _from_urdf(urdf: Path, name: str) -> ExportModel:
    if not urdf.is_file():
        raise ProfileError(f"URDF not found: {urdf}")
    try:
        model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError with multi-line text
        text = str(exc).strip().splitlines()
        raise ProfileError(
            f"{urdf}: cannot build a model ({text[0] if text else type(exc).__name__})") from None
    return _from_pinocchio(name, model, urdf)


def resolve_model(traj: Trajectory, robot: str | None = None, urdf: str | Path | None = None,
                  profile: str | Path | None = None) -> ExportModel:
    """The model to export ``traj`` with (see the module docstring for the precedence).

    Raises:
        ProfileError: unknown bundled robot, missing or unusable URDF/profile.
        OptionError: neither the options nor the trajectory name a robot.
    """
    if profile is not None:
        r = load_robot(profile=profile, urdf=urdf)
        return _from_pinocchio(robot or r.name, r.model, r.profile.urdf)
    if urdf is not None:
        urdf = Path(urdf)
        return _from_urdf(urdf, robot or urdf.stem)
    name = robot or traj.robot
    if not name:
        raise OptionError("the trajectory names no robot; give --robot NAME or --urdf URDF")
    return _bundled(str(name))


def check_trajectory(traj: Trajectory, source: str | Path | None = None) -> None:
    """Reject trajectories an exporter cannot write faithfully.

    Raises:
        InputError: no frames, non-finite base or joint values, or base quaternions that are not
            unit (norm off by more than :data:`QUATERNION_NORM_TOLERANCE`), naming the first bad frame.
    """
    if traj.n_frames == 0:
        raise InputError(source, None, "the trajectory has no frames")
    arrays = {"base_position": traj.base_position, "base_orientation": traj.base_orientation,
              "joint_positions": traj.joint_positions, "joint_velocities": traj.joint_velocities}
    for key, values in arrays.items():
        bad = ~np.all(np.isfinite(values), axis=1)
        if bad.any():
            raise InputError(source, f"frame {int(np.argmax(bad))}", f"{key} is not finite")
    norm_error = np.abs(np.linalg.norm(traj.base_orientation, axis=1) - 1.0)
    if np.any(norm_error > QUATERNION_NORM_TOLERANCE):
        k = int(np.argmax(norm_error > QUATERNION_NORM_TOLERANCE))
        raise InputError(source, f"frame {k}", f"base_orientation is not a unit quaternion (norm "
                         f"{np.linalg.norm(traj.base_orientation[k]):.6g}; expected x, y, z, w of norm 1)")


def joint_order(em: ExportModel, traj: Trajectory, source: str | Path | None = None) -> np.ndarray:
    """(J,) column indices into ``traj.joint_positions`` that give the robot's joint order.

    Raises:
        InputError: the trajectory's joints are not exactly the model's (names listed, up to 5).
    """
    names = list(traj.joint_names)
    missing = [n for n in em.joint_names if n not in names]
    extra = [n for n in names if n not in em.joint_names]
    if missing or extra or len(set(names)) != len(names):
        parts = []
        if missing:
            parts.append(f"lacks {len(missing)} joints of {em.name} ({_few(missing)})")
        if extra:
            parts.append(f"has {len(extra)} joints {em.name} lacks ({_few(extra)})")
        if not parts:
            parts.append("names a joint twice")
        raise InputError(source, None, f"trajectory of robot {traj.robot!r} {' and '.join(parts)}; "
                         "choose the robot with --robot or --urdf")
    return np.array([names.index(n) for n in em.joint_names], dtype=int)


def _few(names: list[str], limit: int = 5) -> str:
    shown = ", ".join(names[:limit])
    return shown + (", ..." if len(names) > limit else "")


def configurations(em: ExportModel, traj: Trajectory, source: str | Path | None = None) -> np.ndarray:
    """(N, nq) Pinocchio configurations of ``traj`` on ``em`` (base quaternions normalised)."""
    order = joint_order(em, traj, source)
    q = np.tile(pin.neutral(em.model), (traj.n_frames, 1))
    q[:, :3] = traj.base_position
    q[:, 3:7] = traj.base_orientation / np.linalg.norm(traj.base_orientation, axis=1, keepdims=True)
    q[:, em.idx_q] = traj.joint_positions[:, order]
    return q
