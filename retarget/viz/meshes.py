"""Meshcat geometry for a robot's visual model (URDF meshes and primitives).

A robot is drawn as one *part* per Pinocchio visual geometry object. A part hangs under the joint
that carries it: its static placement ``joint_T_part`` (4, 4) is the geometry placement in the
parent-joint frame, times the mesh scale, times the axis change some primitives need (coal
cylinders run along z, meshcat/three.js cylinders along y). Only the joint frames move; the per-frame
pose of a joint is ``data.oMi[joint]`` after forward kinematics (world frame, metres).

Mesh files (STL, Collada, OBJ) are embedded as they are (their bytes travel inside the meshcat
command), so an exported HTML page needs nothing from disk or network.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

with warnings.catch_warnings():  # meshcat imports pyzmq's deprecated ioloop shim on the way
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat.geometry as mg
import umsgpack

from ik.models import package_dirs
from retarget.errors import ProfileError

#: (4, 4) rotation taking the meshcat cylinder axis (y) onto the coal cylinder axis (z).
Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])


@dataclass(frozen=True)
class Part:
    """One visual element of the robot.

    Attributes:
        name: the geometry object's name (unique in the visual model).
        joint: index of the parent joint in the Pinocchio model.
        joint_T_part: (4, 4) static placement in the parent-joint frame, scale included.
        geometry: the meshcat geometry.
        rgba: (4,) colour, components in [0, 1].
    """

    name: str
    joint: int
    joint_T_part: np.ndarray
    geometry: mg.Geometry
    rgba: tuple[float, float, float, float]

    def material(self) -> mg.Material:
        r, g, b, a = self.rgba
        colour = (int(round(255 * r)) << 16) | (int(round(255 * g)) << 8) | int(round(255 * b))
        return mg.MeshPhongMaterial(color=colour, opacity=float(a), shininess=30.0)


def visual_model(urdf: str | Path) -> tuple[pin.Model, pin.GeometryModel]:
    """The floating-base model and its visual geometry, meshes resolved through example-robot-data.

    Raises:
        ProfileError: when the URDF cannot be read or its meshes cannot be found.
    """
    urdf = str(urdf)
    try:
        model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
        dirs = package_dirs()
        dirs.append(str(Path(urdf).resolve().parent.parent))
        visuals = pin.buildGeomFromUrdf(model, urdf, pin.GeometryType.VISUAL, package_dirs=dirs)
    except Exception as exc:  # pinocchio raises ValueError/RuntimeError with multi-line text
        raise ProfileError(f"{urdf}: cannot build the visual model ({str(exc).splitlines()[0]})") from None
    return model, visuals


class MeshFile(mg.Geometry):
    """A mesh file embedded as it is; the viewer's three.js loaders parse it in the browser.

    Args:
        contents: the file's bytes.
        mesh_format: ``stl`` (binary or text), ``obj`` or ``dae`` (text).
    """

    def __init__(self, contents: bytes, mesh_format: str):
        super().__init__()
        self.contents = contents
        self.mesh_format = mesh_format

    def lower(self, object_data):
        data = (umsgpack.Ext(0x12, self.contents) if self.mesh_format == "stl"  # 0x12: a Uint8Array
                else self.contents.decode("utf-8", errors="replace"))
        return {"type": "_meshfile_geometry", "uuid": self.uuid, "format": self.mesh_format, "data": data}


MESH_FORMATS = {".stl": "stl", ".obj": "obj", ".dae": "dae"}


def _mesh_geometry(path: str) -> mg.Geometry | None:
    fmt = MESH_FORMATS.get(Path(path).suffix.lower())
    if fmt is None or not Path(path).is_file():
        return None
    return MeshFile(Path(path).read_bytes(), fmt)


def part_of(obj: pin.GeometryObject) -> Part | None:
    """The :class:`Part` for one geometry object, or ``None`` for a shape meshcat cannot draw."""
    shape = obj.geometry
    kind = type(shape).__name__
    transform = obj.placement.homogeneous.copy()
    if kind == "Box":
        geometry: mg.Geometry | None = mg.Box((2.0 * np.asarray(shape.halfSide)).tolist())
    elif kind == "Sphere":
        geometry = mg.Sphere(float(shape.radius))
    elif kind in ("Cylinder", "Capsule"):
        length = 2.0 * float(shape.halfLength) + (2.0 * float(shape.radius) if kind == "Capsule" else 0.0)
        geometry = mg.Cylinder(length, float(shape.radius))
        transform = transform @ Y_TO_Z
    else:
        geometry = _mesh_geometry(obj.meshPath)
        transform = transform @ np.diag([*np.asarray(obj.meshScale, dtype=float), 1.0])
    if geometry is None:
        return None
    rgba = tuple(float(c) for c in np.clip(np.asarray(obj.meshColor, dtype=float), 0.0, 1.0))
    return Part(name=obj.name, joint=int(obj.parentJoint), joint_T_part=transform, geometry=geometry,
                rgba=rgba)


def robot_parts(visuals: pin.GeometryModel) -> tuple[list[Part], list[str]]:
    """Parts of every drawable geometry object, and the names of those skipped (unknown shapes)."""
    parts, skipped = [], []
    for obj in visuals.geometryObjects:
        part = part_of(obj)
        if part is None:
            skipped.append(obj.name)
        else:
            parts.append(part)
    return parts, skipped
