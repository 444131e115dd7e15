"""``csv``: base pose and joint angles, one row per frame, with a header (no robot model needed).

Header and columns (N rows after the header; J joints in the trajectory's joint order):

============================== ======= ==========================================================
column                         units   meaning
============================== ======= ==========================================================
time                           s       t_k = k / fps
base_x, base_y, base_z         m       floating-base position, world (z up)
base_qx, base_qy, base_qz,     --      floating-base orientation, unit quaternion in the order
base_qw                                **x, y, z, w** (world from base)
<joint name> (J columns)       rad     joint angle, one column per joint, named as in the URDF
<joint name>_torque (J)        N m     the joint torque of the motion (trajectory format 2 only:
                                       inverse dynamics with the soles' contact wrenches, a
                                       controller's feed-forward)
left_contact, right_contact    0 or 1  the sole is on the ground (stance) at the frame: the
                                       trajectory's ``contacts`` (only when it has them; a
                                       fixed-feet conversion has 1 throughout)
============================== ======= ==========================================================

Numbers are written with 12 significant digits, comma separated, ``\\n`` line ends, no comment
lines; the fps is ``1 / (time[1] - time[0])``. Read with ``numpy.genfromtxt(path, delimiter=",",
names=True)`` or any CSV reader.
"""

from __future__ import annotations

import io

import numpy as np

from retarget.exporters.registry import Format
from retarget.trajectory import Trajectory

BASE_COLUMNS = ("base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw")
CONTACT_COLUMNS = ("left_contact", "right_contact")


def header(traj: Trajectory) -> list[str]:
    """Column names: ``time``, :data:`BASE_COLUMNS`, the joint names, then (when the trajectory has
    joint torques) ``<joint>_torque`` per joint and (when it has contacts) :data:`CONTACT_COLUMNS`."""
    torques = [f"{name}_torque" for name in traj.joint_names] if traj.joint_torques is not None else []
    contacts = list(CONTACT_COLUMNS) if traj.contacts is not None else []
    return ["time", *BASE_COLUMNS, *traj.joint_names, *torques, *contacts]


def table(traj: Trajectory) -> np.ndarray:
    """(N, 8 + J) values in :func:`header` order; J more columns with the joint torques, 2 more with
    the contacts (0 or 1)."""
    parts = [traj.times[:, None], traj.base_position, traj.base_orientation, traj.joint_positions]
    if traj.joint_torques is not None:
        parts.append(traj.joint_torques)
    if traj.contacts is not None:
        parts.append(np.asarray(traj.contacts, dtype=bool).astype(float))
    return np.hstack(parts)


def encode(traj: Trajectory, model=None) -> bytes:
    """The CSV file's bytes (``model`` is unused)."""
    out = io.StringIO()
    out.write(",".join(header(traj)) + "\n")
    np.savetxt(out, table(traj), fmt="%.12g", delimiter=",")
    return out.getvalue().encode()


FORMAT = Format(name="csv", suffix=".csv", uses_model=False, encode=encode,
                summary="time, base position, base quaternion x,y,z,w, one column per joint, joint torques, "
                        "sole contacts (header row)")
