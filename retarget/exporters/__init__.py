"""Trajectory exporters: the project's trajectory in the formats of other learning and playback stacks.

Formats (``--format``), one module each:

* ``csv`` (:mod:`retarget.exporters.plain_csv`): time, base position, base quaternion x,y,z,w, joints,
  and where the trajectory has them joint torques and sole contacts (``left_contact``,
  ``right_contact``); header row.
* ``isaaclab-amp`` (:mod:`retarget.exporters.isaaclab_amp`): Isaac Lab AMP NPZ: dofs, every link's pose
  (quaternion w,x,y,z) and velocity, world frame.
* ``beyondmimic`` (:mod:`retarget.exporters.beyondmimic`): headerless CSV: base x,y,z, quaternion x,y,z,w,
  joints in the robot's order; no fps in the file.
* ``gmr`` (:mod:`retarget.exporters.gmr`): GMR pickle: root pose (quaternion x,y,z,w), dofs, link positions
  in the root frame.

Library use::

    import retarget.exporters
    retarget.exporters.export_file("clip_g1.npz", "clip_g1_amp.npz", "isaaclab-amp")
    retarget.exporters.export(traj, "clip.pkl", "gmr", robot="g1")       # from a Trajectory in memory

The supporting modules: :mod:`retarget.exporters.registry` (formats by name, atomic writing),
:mod:`retarget.exporters.model` (which robot model, joint order, configurations),
:mod:`retarget.exporters.bodies` (link poses and velocities by Pinocchio forward kinematics),
:mod:`retarget.exporters.quaternions`
(x,y,z,w / w,x,y,z conventions, pure numpy), :mod:`retarget.exporters.cli` (``retarget export``).
"""

from retarget.exporters.registry import (
    ExportResult,
    Format,
    export,
    export_file,
    format_names,
    formats,
    get_format,
    register,
)

__all__ = ["ExportResult", "Format", "export", "export_file", "format_names", "formats", "get_format",
           "register"]
