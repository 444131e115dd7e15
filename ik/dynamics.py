"""Dynamics of a sampled configuration trajectory: finite differences on the configuration manifold,
the multibody ZMP and the centre of mass of every frame, computed in one compiled pass
(:mod:`ik.native`) when it is built, else with Pinocchio from Python (the same formulas).

World frame, z up; ZMPs (x, y) in metres on the ground plane ``z = z_ground``; velocities in the
local frame of the base, as Pinocchio expects.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ik.native import balance_module, unavailable_reason
from stabiliser.zmp import multibody_zmp

__all__ = ["FiniteDifferences", "TrajectoryDynamics", "finite_difference_motion", "trajectory_dynamics",
           "trajectory_zmp"]


class FiniteDifferences(NamedTuple):
    """Velocities and accelerations (N, nv) of a configuration trajectory (base: local frame)."""

    velocities: np.ndarray
    accelerations: np.ndarray


class TrajectoryDynamics(NamedTuple):
    """Per frame of a configuration trajectory: velocities, accelerations (N, nv), multibody ZMP
    (N, 2) m and centre of mass (N, 3) m (world)."""

    velocities: np.ndarray
    accelerations: np.ndarray
    zmp: np.ndarray
    com: np.ndarray


def finite_difference_motion(model: pin.Model, configurations: np.ndarray, fps: float,
                             engine: str = "auto") -> FiniteDifferences:
    """Velocities and accelerations (N, nv) of a configuration trajectory (N, nq) on the manifold.

    Central differences inside, one-sided at the ends: v_k = (q_{k+1} (-) q_{k-1}) / 2dt,
    a_k = ((q_{k+1} (-) q_k) - (q_k (-) q_{k-1})) / dt^2 (velocities in the local frame of the base,
    as Pinocchio expects). ``engine``: ``"auto"`` uses the compiled loop (``ik.native``) for more
    than three configurations when it is built; ``"python"`` never.
    """
    n = len(configurations)
    if n > 3 and engine != "python":
        module = balance_module()
        if module is not None:
            v, a = module.finite_difference_motion(model, np.ascontiguousarray(configurations, dtype=float),
                                                   float(fps))
            return FiniteDifferences(np.asarray(v), np.asarray(a))
    dt = 1.0 / fps
    steps = np.array([pin.difference(model, configurations[k], configurations[k + 1])
                      for k in range(n - 1)]) / dt
    if n == 1:
        zero = np.zeros((1, model.nv))
        return FiniteDifferences(zero, zero)
    v = np.empty((n, model.nv))
    v[0] = steps[0]
    v[-1] = steps[-1]
    v[1:-1] = 0.5 * (steps[:-1] + steps[1:])
    a = np.zeros((n, model.nv))
    a[1:-1] = (steps[1:] - steps[:-1]) / dt
    if n > 2:
        a[0] = a[1]
        a[-1] = a[-2]
    return FiniteDifferences(v, a)


def trajectory_dynamics(model: pin.Model, configurations: np.ndarray, fps: float, z_ground: float = 0.0,
                        engine: str = "auto") -> TrajectoryDynamics:
    """Velocities, accelerations (:func:`finite_difference_motion`), multibody ZMP and CoM of a whole
    configuration trajectory, in one pass.

    Args:
        configurations: (N, nq) sampled at ``fps`` (Hz).
        engine: ``"auto"`` (compiled, ``ik.native``, when available), ``"native"`` or ``"python"``.

    Returns:
        :class:`TrajectoryDynamics`.

    Raises:
        RuntimeError: ``engine="native"`` where the compiled module cannot be used.
    """
    configurations = np.ascontiguousarray(configurations, dtype=float)
    module = None if engine == "python" else balance_module()
    if engine == "native" and module is None:
        raise RuntimeError(f"native dynamics unavailable: {unavailable_reason()}")
    if module is not None and len(configurations):
        v, a, zmp, com = module.trajectory_dynamics(model, configurations, float(fps), float(z_ground))
        return TrajectoryDynamics(np.asarray(v), np.asarray(a), np.asarray(zmp), np.asarray(com))
    data = model.createData()
    v, a = finite_difference_motion(model, configurations, fps, engine="python")
    zmp = np.array([multibody_zmp(model, data, configurations[k], v[k], a[k], z_ground)
                    for k in range(len(configurations))]).reshape(-1, 2)
    com = np.array([pin.centerOfMass(model, data, q) for q in configurations]).reshape(-1, 3)
    return TrajectoryDynamics(v, a, zmp, com)


def trajectory_zmp(model: pin.Model, configurations: np.ndarray, fps: float,
                   z_ground: float = 0.0) -> np.ndarray:
    """Multibody ZMP (N, 2) of a whole configuration trajectory (N, nq) sampled at ``fps``."""
    return trajectory_dynamics(model, configurations, fps, z_ground).zmp
