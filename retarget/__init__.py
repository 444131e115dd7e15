"""humanoid-retarget: human motion capture -> balanced, limit-safe humanoid joint trajectories.

Library entry points::

    import retarget
    motion = retarget.load_motion("clip.bvh")          # any supported capture -> HumanMotion
    traj = retarget.convert(motion, robot="talos")     # map, smooth, limit, balance -> Trajectory
    traj.save("clip_talos.npz")
    traj = retarget.load_trajectory("clip_talos.npz")

The data flows one way: ``retarget`` (input, mapping, smoothing, limiting) -> ``stabiliser`` +
``ik`` (balance, inverse kinematics) -> the trajectory file.
"""

from retarget.errors import InputError, OptionError, ProfileError, RetargetError
from retarget.motion import CANONICAL_SEGMENTS, HumanMotion
from retarget.pipeline import ConvertOptions, convert
from retarget.readers import load_motion
from retarget.trajectory import Trajectory, load_trajectory

__version__ = "0.1.0"

__all__ = [
    "CANONICAL_SEGMENTS", "ConvertOptions", "HumanMotion", "InputError", "OptionError", "ProfileError",
    "RetargetError", "Trajectory", "convert", "load_motion", "load_trajectory",
]
