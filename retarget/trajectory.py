"""Trajectory: the project's one exchange format (NPZ, also CSV).

NPZ keys (N frames at constant ``fps``, J actuated joints, K polygon vertices):

============== ========= =====================================================================
key            shape     meaning
============== ========= =====================================================================
fps            ()        frames per second; t_k = k / fps
robot          ()        robot name (str)
joint_names    (J,)      actuated joints, in the model's order (str)
base_position  (N, 3)    floating-base position, world, m
base_orientation (N, 4)  floating-base orientation, quaternion x, y, z, w, world
joint_positions (N, J)   rad
joint_velocities (N, J)  rad/s
com            (N, 3)    centre of mass, world, m
zmp            (N, 2)    multibody ZMP on the ground, world, m
support_polygon (K, 2)   support polygon vertices (counter-clockwise), world, m
contact_wrenches (N, S, 6) per sole (S = 2: left, right) the ground's wrench on it: force (N) then
                         moment (N m) at the sole frame's origin, in the sole frame (z up, x forward)
joint_torques  (N, J)    joint torques of the motion with those wrenches, N m (inverse dynamics)
contacts       (N, S)    bool, the sole is on the ground (stance) at the frame (left, right)
human_contacts (N, S)    bool, the person's foot is on the ground (their contact phases), where
                         the capture has feet; the lead-in and held end repeat the first and last
footsteps      (K, 9)    the robot's footsteps of a stepping conversion, one row per stance: side
                         (0 left, 1 right), x, y (m, world, sole frame origin on z = 0), yaw (rad),
                         first and last frame (inclusive), and the person's footprint it comes
                         from, scaled and placed in the robot's world: x, y (m), yaw (rad)
metadata       ()        JSON text: source, tool version, options, summary figures
format_version ()        2 (files of version 1 have no contact_wrenches and joint_torques; contacts,
                         human_contacts and footsteps are optional: a fixed-feet conversion has
                         contacts all True and no footsteps)
============== ========= =====================================================================

The velocities, accelerations, ZMP, wrenches and torques of frame k come from central differences
of the configurations (one-sided at the ends): v_k = (q_{k+1} - q_{k-1}) / 2dt,
a_k = (q_{k+1} - 2 q_k + q_{k-1}) / dt^2 (on the configuration manifold). The wrenches are the
split of the ground wrench between the soles that keeps each sole's centre of pressure inside it
and needs the least torque (:mod:`ik.contact_wrenches`); controllers can use wrenches and torques
as feed-forward.

CSV: one row per frame, header ``time,base_x,base_y,base_z,base_qx,base_qy,base_qz,base_qw,
<joint names...>,<joint names with _vel...>,com_x,com_y,com_z,zmp_x,zmp_y`` and, where the
trajectory has contacts, ``left_contact,right_contact`` (0 or 1); the lines before the header start
with ``#`` and carry ``fps``, ``robot``, ``support_polygon``, ``footsteps`` (when there are) and
``metadata`` as JSON.

Files are written to a temporary file and renamed, so a failed write leaves no partial output.
"""

from __future__ import annotations

import csv
import io
import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from retarget.errors import InputError
from retarget.files import AtomicFile, SpooledArray, atomic_write_bytes, json_default

FORMAT_VERSION = 2


@dataclass
class Trajectory:
    """A robot trajectory sampled at a constant rate (see the module docstring for the fields)."""

    fps: float
    robot: str
    joint_names: list[str]
    base_position: np.ndarray
    base_orientation: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    com: np.ndarray
    zmp: np.ndarray
    support_polygon: np.ndarray
    metadata: dict[str, Any] = field(default_factory=dict)
    contact_wrenches: np.ndarray | None = None
    joint_torques: np.ndarray | None = None
    contacts: np.ndarray | None = None
    human_contacts: np.ndarray | None = None
    footsteps: np.ndarray | None = None

    @property
    def n_frames(self) -> int:
        return int(self.joint_positions.shape[0])

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.n_frames) / self.fps

    def configurations(self) -> np.ndarray:
        """(N, 7 + J) Pinocchio configurations [base position, quaternion x,y,z,w, joints]."""
        return np.hstack([self.base_position, self.base_orientation, self.joint_positions])

    # ------------------------------------------------------------------------------------------
    def save(self, path: str | Path, format: str | None = None) -> Path:
        """Write the trajectory (``format``: ``"npz"`` or ``"csv"``; default from the suffix)."""
        path = Path(path)
        fmt = format or ("csv" if path.suffix.lower() == ".csv" else "npz")
        if fmt == "npz":
            frames = {name: getattr(self, name) for name in FRAME_ARRAYS if getattr(self, name) is not None}
            _write_npz(path, _npz_entries(self.fps, self.robot, self.joint_names, frames,
                                          self.support_polygon, self.metadata, self.footsteps), self.n_frames)
            return path
        if fmt == "csv":
            data = self._csv_text().encode()
        else:
            raise ValueError(f"unknown trajectory format {fmt!r} (npz or csv)")
        atomic_write_bytes(path, data)
        return path

    def _csv_text(self) -> str:
        out = io.StringIO()
        out.write(f"# fps: {json.dumps(self.fps)}\n# robot: {json.dumps(self.robot)}\n")
        out.write(f"# support_polygon: {json.dumps(self.support_polygon.tolist())}\n")
        if self.footsteps is not None:
            out.write(f"# footsteps: {json.dumps(np.asarray(self.footsteps).tolist())}\n")
        out.write(f"# metadata: {json.dumps(self.metadata, default=json_default)}\n")
        writer = csv.writer(out, lineterminator="\n")
        header = ["time", "base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw"]
        header += list(self.joint_names) + [f"{n}_vel" for n in self.joint_names]
        header += ["com_x", "com_y", "com_z", "zmp_x", "zmp_y"]
        columns = [self.times[:, None], self.base_position, self.base_orientation,
                   self.joint_positions, self.joint_velocities, self.com, self.zmp]
        if self.contacts is not None:
            header += [f"{side}_contact" for side in SOLES]
            columns.append(np.asarray(self.contacts, dtype=float))
        writer.writerow(header)
        table = np.hstack(columns)
        for row in table:
            writer.writerow([f"{v:.9g}" for v in row])
        return out.getvalue()


def _npz_entries(fps: float, robot: str, joint_names: list[str], frames: dict[str, Any],
                 support_polygon: np.ndarray, metadata: dict[str, Any],
                 footsteps: np.ndarray | None = None) -> dict[str, Any]:
    """The entries of a trajectory NPZ, in the file's order; ``frames``: the per-frame arrays
    (:data:`FRAME_ARRAYS`), each an array or a :class:`retarget.files.SpooledArray`."""
    entries: dict[str, Any] = {"fps": np.float64(fps), "robot": np.str_(robot),
                               "joint_names": np.array(joint_names)}
    entries.update({name: frames[name] for name in FRAME_ARRAYS[:6]})
    entries["support_polygon"] = np.asarray(support_polygon)
    entries.update({name: frames[name] for name in FRAME_ARRAYS[6:] if name in frames})
    if footsteps is not None:
        entries["footsteps"] = np.asarray(footsteps, dtype=float).reshape(-1, 9)
    entries.update({
                    "metadata": np.str_(json.dumps(metadata, default=json_default)),
                    "format_version": np.int64(FORMAT_VERSION)})
    return entries


def _write_npz(path: Path, entries: dict[str, Any], n_frames: int) -> None:
    """The entries as a compressed NPZ (what ``np.savez_compressed`` writes, at zlib level 1: faster,
    slightly larger), streamed entry by entry into an :class:`retarget.files.AtomicFile` (no
    whole-file buffer; a failed write leaves nothing behind). A spooled entry is copied piece by
    piece (``n_frames`` rows)."""
    with AtomicFile(path) as out, out.open("wb") as fh, \
            zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as archive:
        for name, value in entries.items():
            with archive.open(f"{name}.npy", "w", force_zip64=True) as entry:
                if isinstance(value, SpooledArray):
                    header = {"descr": np.lib.format.dtype_to_descr(value.dtype), "fortran_order": False,
                              "shape": (n_frames, *value.row_shape)}
                    np.lib.format.write_array_header_1_0(entry, header)
                    value.copy_to(entry)
                else:
                    np.lib.format.write_array(entry, np.asanyarray(value), allow_pickle=False)


#: The per-frame arrays of a trajectory NPZ (:func:`frame_shapes` gives their row shapes).
FRAME_ARRAYS = ("base_position", "base_orientation", "joint_positions", "joint_velocities", "com", "zmp",
                "contact_wrenches", "joint_torques", "contacts", "human_contacts")

#: The per-frame arrays stored as bool (the others are float64).
BOOL_ARRAYS = ("contacts", "human_contacts")

#: Soles a trajectory's contact wrenches are given for, in order.
SOLES = ("left", "right")


def frame_shapes(n_joints: int) -> dict[str, tuple[int, ...]]:
    """The row shape of each per-frame array for J = ``n_joints`` joints."""
    return {"base_position": (3,), "base_orientation": (4,), "joint_positions": (n_joints,),
            "joint_velocities": (n_joints,), "com": (3,), "zmp": (2,), "contact_wrenches": (len(SOLES), 6),
            "joint_torques": (n_joints,), "contacts": (len(SOLES),), "human_contacts": (len(SOLES),)}


class TrajectoryWriter:
    """A trajectory NPZ written chunk by chunk, in bounded memory, for long clips.

    Each per-frame array (:data:`FRAME_ARRAYS`) is appended to its own temporary spool file as its
    rows come (:meth:`append`); :meth:`finish` then writes the NPZ that :meth:`Trajectory.save`
    writes (same keys, order, dtypes and compression), copying each spool into its ``.npy`` entry
    piece by piece, and renames it into place. So the result is never in memory whole; a failed
    or abandoned write leaves no output (:meth:`close`).

    Args:
        path: the NPZ to write.
        fps: frames per second; robot: its name; joint_names: the J actuated joints.
    """

    def __init__(self, path: str | Path, fps: float, robot: str, joint_names: list[str]):
        self.path = Path(path)
        self.fps, self.robot, self.joint_names = float(fps), str(robot), list(joint_names)
        folder = self.path.parent if self.path.parent.exists() else None
        self.spools = {name: SpooledArray(shape, bool if name in BOOL_ARRAYS else float, folder=folder)
                       for name, shape in frame_shapes(len(self.joint_names)).items()}

    def append(self, name: str, rows: np.ndarray) -> None:
        """Append frames (M, *row shape) of the per-frame array ``name``."""
        self.spools[name].append(rows)

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        """Frames [start, stop) of a per-frame array written so far."""
        return self.spools[name].read(start, stop)

    @property
    def n_frames(self) -> int:
        return self.spools["joint_positions"].n

    def finish(self, support_polygon: np.ndarray, metadata: dict[str, Any],
               footsteps: np.ndarray | None = None) -> Path:
        """Write the NPZ (every per-frame array written must have the same number of frames; the
        optional ones, contact wrenches, joint torques and contacts, are left out when none were
        appended); ``footsteps`` (K, 9) of a stepping conversion."""
        written = {name: s for name, s in self.spools.items() if s.n or name in FRAME_ARRAYS[:6]}
        counts = {name: s.n for name, s in written.items()}
        if len(set(counts.values())) != 1:
            raise ValueError(f"per-frame arrays of different lengths: {counts}")
        try:
            _write_npz(self.path, _npz_entries(self.fps, self.robot, self.joint_names, written,
                                               support_polygon, metadata, footsteps), self.n_frames)
        finally:
            self.close()
        return self.path

    def close(self) -> None:
        """Delete the spools (nothing is written)."""
        for s in self.spools.values():
            s.close()


_NPZ_KEYS = ("fps", "robot", "joint_names", "base_position", "base_orientation", "joint_positions",
             "joint_velocities", "com", "zmp", "support_polygon", "metadata")


def load_trajectory(path: str | Path) -> Trajectory:
    """Read a trajectory written by :meth:`Trajectory.save` (NPZ or CSV)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, None, "no such file")
    if path.suffix.lower() == ".csv":
        return _load_csv(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in _NPZ_KEYS if k not in z.files]
            if missing:
                raise InputError(path, None, f"not a trajectory file: keys {missing} missing")
            traj = Trajectory(
                fps=float(z["fps"]), robot=str(z["robot"]), joint_names=[str(n) for n in z["joint_names"]],
                base_position=z["base_position"], base_orientation=z["base_orientation"],
                joint_positions=z["joint_positions"], joint_velocities=z["joint_velocities"], com=z["com"],
                zmp=z["zmp"], support_polygon=z["support_polygon"], metadata=json.loads(str(z["metadata"])),
                contact_wrenches=z["contact_wrenches"] if "contact_wrenches" in z.files else None,
                joint_torques=z["joint_torques"] if "joint_torques" in z.files else None,
                **{k: z[k] for k in ("contacts", "human_contacts", "footsteps") if k in z.files})
    except InputError:
        raise
    except Exception as exc:  # zipfile/numpy raise many types on a damaged file
        raise InputError(path, None, f"cannot read trajectory ({type(exc).__name__}: {exc})") from None
    _check(traj, path)
    return traj


def _load_csv(path: Path) -> Trajectory:
    meta: dict[str, Any] = {}
    try:
        lines = path.read_text().splitlines()
        body_start = 0
        for i, line in enumerate(lines):
            if line.startswith("#"):
                key, _, value = line[1:].partition(":")
                meta[key.strip()] = json.loads(value)
            else:
                body_start = i
                break
        header = next(csv.reader([lines[body_start]]))
        rows = np.array([[float(v) for v in r] for r in csv.reader(lines[body_start + 1:]) if r])
    except (OSError, ValueError, IndexError, StopIteration) as exc:
        raise InputError(path, None, f"cannot read trajectory CSV ({exc})") from None
    flags = [c for c in header if c.endswith("_contact")]
    j = (len(header) - 13 - len(flags)) // 2
    names = header[8:8 + j]
    traj = Trajectory(
        fps=float(meta.get("fps", 0)), robot=str(meta.get("robot", "")), joint_names=names,
        base_position=rows[:, 1:4], base_orientation=rows[:, 4:8], joint_positions=rows[:, 8:8 + j],
        joint_velocities=rows[:, 8 + j:8 + 2 * j], com=rows[:, 8 + 2 * j:11 + 2 * j],
        zmp=rows[:, 11 + 2 * j:13 + 2 * j],
        support_polygon=np.array(meta.get("support_polygon", np.zeros((0, 2)))),
        metadata=meta.get("metadata", {}),
        contacts=rows[:, 13 + 2 * j:15 + 2 * j] > 0.5 if len(flags) == len(SOLES) else None,
        footsteps=np.array(meta["footsteps"], dtype=float).reshape(-1, 9) if "footsteps" in meta else None)
    _check(traj, path)
    return traj


def _check(traj: Trajectory, path: Path) -> None:
    n, j = traj.joint_positions.shape
    shapes = {"base_position": (n, 3), "base_orientation": (n, 4), "joint_velocities": (n, j), "com": (n, 3),
              "zmp": (n, 2)}
    for key, shape in shapes.items():
        if getattr(traj, key).shape != shape:
            raise InputError(path, None, f"{key} has shape {getattr(traj, key).shape}, expected {shape}")
    for key, shape in (("contact_wrenches", (n, len(SOLES), 6)), ("joint_torques", (n, j)),
                       ("contacts", (n, len(SOLES))), ("human_contacts", (n, len(SOLES)))):
        value = getattr(traj, key)
        if value is not None and value.shape != shape:
            raise InputError(path, None, f"{key} has shape {value.shape}, expected {shape}")
    if traj.footsteps is not None and (traj.footsteps.ndim != 2 or traj.footsteps.shape[1] != 9):
        raise InputError(path, None, f"footsteps has shape {traj.footsteps.shape}, expected (K, 9)")
    if len(traj.joint_names) != j or traj.fps <= 0:
        raise InputError(path, None, "joint names or fps inconsistent with the data")
