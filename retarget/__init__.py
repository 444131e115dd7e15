"""humanoid-retarget: human motion capture -> balanced, limit-safe humanoid joint trajectories.

Library entry points::

    import retarget
    motion = retarget.load_motion("clip.bvh")          # any supported capture -> HumanMotion
    traj = retarget.convert(motion, robot="talos")     # map, smooth, limit, balance -> Trajectory
    traj.save("clip_talos.npz")
    traj = retarget.load_trajectory("clip_talos.npz")
    retarget.convert_file("long.bvh", "long_talos.npz", robot="talos")   # file to file, bounded memory

The layers import one way: :mod:`stabiliser` (balance geometry and dynamics) <- :mod:`ik` (robot
model, inverse kinematics, the balance step) <- the retargeting core here (motion, readers,
mapping, smoothing, limiter, trajectory) <- :mod:`retarget.conversion` <- the later stages
(:mod:`retarget.viz`, :mod:`retarget.physics`, :mod:`retarget.learn`, :mod:`retarget.stream`,
:mod:`retarget.exporters`, :mod:`retarget.bench`) <- :mod:`retarget.cli`. Every error a caller
can cause is a :class:`RetargetError`.
"""

from importlib import import_module

from retarget.conversion import ConvertOptions, convert, convert_file
from retarget.errors import InputError, OptionError, ProfileError, RetargetError
from retarget.motion import CANONICAL_SEGMENTS, HumanMotion
from retarget.readers import load_motion
from retarget.trajectory import Trajectory, load_trajectory
from retarget.version import __version__

# the viewer and the report import meshcat and matplotlib: loaded on first use
_LAZY = {"preview": "retarget.viz.viewer", "write_report": "retarget.viz.report"}

__all__ = ["CANONICAL_SEGMENTS", "ConvertOptions", "HumanMotion", "InputError", "OptionError", "ProfileError",
           "RetargetError", "Trajectory", "__version__", "convert", "convert_file", "load_motion",
           "load_trajectory", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'retarget' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
