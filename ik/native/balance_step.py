"""The compiled balance step behind the interface of the Python one
(:class:`ik.balance_step.PythonBalanceStep`): :class:`NativeBalanceStep`.

The C++ core (``BalanceCore`` in ik/native/balance_core.cpp) runs the same algorithm; this class
copies the :class:`~ik.balance_parameters.BalanceParameters` into its struct field by field and
names what it returns (:class:`~ik.balance_step.TrackedFrames`).
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

import numpy as np
import pinocchio as pin

from ik.balance_parameters import FIELD_NAMES, BalanceParameters
from ik.balance_step import TrackedFrames

#: frames per call into C++ when progress is reported (between reports)
PROGRESS_BLOCK = 256


def compiled_parameters(module: ModuleType, params: BalanceParameters):
    """The compiled module's ``BalanceParameters`` struct holding ``params``, every field set."""
    compiled = module.BalanceParameters()
    for name in FIELD_NAMES:
        setattr(compiled, name, getattr(params, name))
    return compiled


class NativeBalanceStep:
    """The balanced two-task IK, one frame at a time, compiled (same arguments as the Python step).

    Args:
        module: the compiled module (:func:`ik.native.balance_module`).
        model: the Pinocchio model (free-flyer root).
        params: the fixed numbers of the tracking.
        q_start: (nq,) initial configuration, both soles flat on the ground.
        base_orientation: (3, 3) initial base orientation reference (world).
    """

    def __init__(self, module: ModuleType, model: pin.Model, params: BalanceParameters, q_start: np.ndarray,
                 base_orientation: np.ndarray):
        self.model = model
        self._core = module.BalanceCore(model, compiled_parameters(module, params),
                                        np.array(q_start, dtype=float),
                                        np.asarray(base_orientation, dtype=float))

    @property
    def q(self) -> np.ndarray:
        """(nq,) the current configuration."""
        return self._core.q

    @property
    def com(self) -> np.ndarray:
        """(3,) its centre of mass, m (world)."""
        return self._core.com

    @property
    def zmp_ref(self) -> np.ndarray:
        """(2,) the stabiliser's reference ZMP of the latest step, m (world)."""
        return self._core.zmp_ref

    @property
    def history(self) -> list[np.ndarray]:
        """The last (up to three) configurations (nq,), oldest first."""
        return list(self._core.history)

    @property
    def relaxed_frames(self) -> int:
        return self._core.relaxed_frames

    @property
    def margin_shortfalls(self) -> int:
        return self._core.margin_shortfalls

    @property
    def loaded_frames(self) -> int:
        return self._core.loaded_frames

    def step(self, joint_target: np.ndarray, joint_velocity: np.ndarray,
             base_orientation: np.ndarray | None = None) -> np.ndarray:
        """One frame (:meth:`ik.balance_step.PythonBalanceStep.step`); returns the next q (nq,)."""
        target = np.asarray(joint_target, dtype=float)
        velocity = np.asarray(joint_velocity, dtype=float)
        if base_orientation is None:
            return self._core.step(target, velocity)
        return self._core.step(target, velocity, np.asarray(base_orientation, dtype=float))

    def run(self, targets: np.ndarray, velocities: np.ndarray, orientations: np.ndarray | None = None,
            progress: Callable[[int], None] | None = None) -> TrackedFrames:
        """Frames 1 .. n-1 of a block (:meth:`ik.balance_step.PythonBalanceStep.run`); with ``progress``
        the block goes to C++ in pieces of :data:`PROGRESS_BLOCK` frames, reported after each."""
        n = len(targets)
        qs, coms, zmp_ref = np.empty((n, self.model.nq)), np.empty((n, 3)), np.empty((n, 2))
        qs[0], coms[0], zmp_ref[0] = self.q, self.com, self.zmp_ref
        targets = np.ascontiguousarray(targets, dtype=float)
        velocities = np.ascontiguousarray(velocities, dtype=float)
        # the core takes the orientations stacked, (3n, 3), or (0, 3) for none
        rots = (np.zeros((0, 3)) if orientations is None
                else np.ascontiguousarray(np.asarray(orientations, dtype=float).reshape(-1, 3)))
        block = PROGRESS_BLOCK if progress is not None else max(n, 1)
        for start in range(0, max(n - 1, 0), block):
            stop = min(start + block, n - 1)       # frames start+1 .. stop
            rows = slice(start + 1, stop + 1)
            out_q, out_c, out_z = self._core.run(targets[start:stop + 1], velocities[start:stop + 1],
                                                 rots[3 * start:3 * (stop + 1)] if len(rots) else rots)
            qs[rows], coms[rows], zmp_ref[rows] = out_q[1:], out_c[1:], out_z[1:]
            if progress is not None:
                progress(stop + 1)
        return TrackedFrames(qs, coms, zmp_ref)
