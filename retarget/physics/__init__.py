"""Physics check: put a trajectory through MuJoCo and see whether the robot stays up on its own feet.

``retarget.physics.simulate(trajectory, robot=None, mjcf=None, ...) -> SimulationReport``; the command
line is ``retarget simulate`` (:mod:`retarget.physics.cli`); design notes: ``docs/physics.md``.
Modules: :mod:`retarget.physics.model` (the MuJoCo model from the URDF and profile, or a user's MJCF),
:mod:`retarget.physics.feedforward` (inverse dynamics with the contact forces shared by the soles),
:mod:`retarget.physics.controller` (joint servos), :mod:`retarget.physics.simulate` (the run),
:mod:`retarget.physics.metrics` (judging it), :mod:`retarget.physics.video` (offscreen rendering).

MuJoCo is imported on first use, so ``MUJOCO_GL`` can still be chosen before then.
"""

from __future__ import annotations

#: How to make offscreen rendering work (for error messages; kept here, away from any MuJoCo import).
BACKEND_HINT = ("install an OpenGL backend and select it: Debian packages libegl1 libegl-mesa0 with "
                "MUJOCO_GL=egl, or libosmesa6 with MUJOCO_GL=osmesa")

__all__ = ["SimulationOptions", "SimulationReport", "simulate", "simulate_recorded"]


def __getattr__(name: str):
    if name in __all__:
        # simulate imports MuJoCo, which reads MUJOCO_GL at import: loaded on first use, not with the package
        from retarget.physics import simulate as _simulate_module

        return getattr(_simulate_module, name)
    raise AttributeError(f"module 'retarget.physics' has no attribute {name!r}")
