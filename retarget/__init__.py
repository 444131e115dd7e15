"""humanoid-retarget: human motion capture -> balanced, limit-safe humanoid joint trajectories.

Library entry points::

    import retarget
    motion = retarget.load_motion("clip.bvh")          # any supported capture -> HumanMotion
    traj = retarget.convert(motion, robot="talos")     # map, smooth, limit, balance -> Trajectory
    traj.save("clip_talos.npz")
    traj = retarget.load_trajectory("clip_talos.npz")

The data flows one way: ``retarget`` (input, mapping, smoothing, limiting) -> ``stabiliser`` +
``ik`` (balance, inverse kinematics) -> the trajectory file. The entry points are imported on first
use, so ``ik`` and ``stabiliser`` can use :mod:`retarget.errors` without import cycles.
"""

from importlib import import_module

from retarget.errors import InputError, OptionError, ProfileError, RetargetError

__version__ = "0.1.0"

_LAZY = {
    "CANONICAL_SEGMENTS": "retarget.motion",
    "HumanMotion": "retarget.motion",
    "ConvertOptions": "retarget.pipeline",
    "convert": "retarget.pipeline",
    "load_motion": "retarget.readers",
    "Trajectory": "retarget.trajectory",
    "load_trajectory": "retarget.trajectory",
    "preview": "viz.viewer",
    "write_report": "viz.report",
}

__all__ = ["InputError", "OptionError", "ProfileError", "RetargetError", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'retarget' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
