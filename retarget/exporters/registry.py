"""The export formats by name, and the one entry point that writes any of them.

Each format module (``retarget.exporters.plain_csv``, ``retarget.exporters.isaaclab_amp``,
``retarget.exporters.beyondmimic``, ``retarget.exporters.gmr``) defines ``FORMAT``, a :class:`Format`;
the registry imports them on first use.
Writing is atomic (:func:`retarget.files.atomic_write_bytes`): a failed export leaves no file.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import import_module
from pathlib import Path

from retarget.errors import OptionError
from retarget.exporters.model import check_trajectory, joint_order, resolve_model
from retarget.files import atomic_write_bytes
from retarget.trajectory import Trajectory, load_trajectory

_MODULES = ("retarget.exporters.plain_csv", "retarget.exporters.isaaclab_amp",
            "retarget.exporters.beyondmimic", "retarget.exporters.gmr")


@dataclass(frozen=True)
class Format:
    """One export format.

    Attributes:
        name: the ``--format`` value.
        suffix: the usual file suffix (with the dot).
        summary: one line for ``--help``.
        uses_model: whether it needs the robot model (forward kinematics or the robot's joint order).
        encode: ``(trajectory, model or None) -> bytes``; the model is an
            :class:`retarget.exporters.model.ExportModel` when ``uses_model``.
        notes: ``(trajectory, model or None) -> lines`` the command line prints after writing
            (e.g. what the file does not carry).
    """

    name: str
    suffix: str
    summary: str
    uses_model: bool
    encode: Callable
    notes: Callable = field(default=lambda traj, model: [])


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export` wrote."""

    path: Path
    format: str
    robot: str
    frames: int
    fps: float
    joints: int
    notes: list[str]


_REGISTRY: dict[str, Format] = {}


def register(fmt: Format) -> Format:
    """Add a format (a later one with the same name replaces the earlier)."""
    _REGISTRY[fmt.name] = fmt
    return fmt


def _load_builtin() -> None:
    for module in _MODULES:
        fmt = import_module(module).FORMAT
        _REGISTRY.setdefault(fmt.name, fmt)


def formats() -> dict[str, Format]:
    """Every registered format by name, in registration order."""
    _load_builtin()
    return dict(_REGISTRY)


def format_names() -> list[str]:
    """The ``--format`` choices."""
    return list(formats())


def get_format(name: str) -> Format:
    """The format called ``name``.

    Raises:
        OptionError: no such format (the message lists the choices).
    """
    known = formats()
    if name not in known:
        raise OptionError(f"unknown export format {name!r}; choose one of: {', '.join(known)}")
    return known[name]


def export(traj: Trajectory, path: str | Path, format: str, *, robot: str | None = None,
           urdf: str | Path | None = None, profile: str | Path | None = None,
           source: str | Path | None = None) -> ExportResult:
    """Write ``traj`` to ``path`` in ``format``.

    Args:
        traj: the trajectory.
        path: output file (written atomically).
        format: a name of :func:`format_names`.
        robot, urdf, profile: the model (see :func:`retarget.exporters.model.resolve_model`); ignored by
            formats that do not use one. Default: the trajectory's ``robot`` field.
        source: the trajectory's file, named in error messages.

    Raises:
        OptionError: unknown format, or ``path`` cannot be written.
        InputError: the trajectory cannot be exported (non-finite, joints that do not match the robot).
        ProfileError: unknown robot or unusable URDF.
    """
    fmt = get_format(format)
    check_trajectory(traj, source)
    model = None
    if fmt.uses_model:
        model = resolve_model(traj, robot=robot, urdf=urdf, profile=profile)
        joint_order(model, traj, source)  # reject a mismatch before any work
    data = fmt.encode(traj, model)
    path = Path(path)
    try:
        atomic_write_bytes(path, data)
    except OSError as exc:
        raise OptionError(f"cannot write {path} ({exc.strerror or type(exc).__name__})") from None
    return ExportResult(path=path, format=fmt.name, robot=model.name if model else traj.robot,
                        frames=traj.n_frames, fps=float(traj.fps), joints=len(traj.joint_names),
                        notes=list(fmt.notes(traj, model)))


def export_file(trajectory: str | Path, path: str | Path, format: str, *, robot: str | None = None,
                urdf: str | Path | None = None, profile: str | Path | None = None) -> ExportResult:
    """Read a trajectory file (NPZ or CSV, :func:`retarget.load_trajectory`) and export it.

    Raises:
        InputError: missing or malformed trajectory file.
        OptionError: unknown format, or an output path that is the input file.
        ProfileError: see :func:`export`.
    """
    fmt = get_format(format)  # a bad format is reported before the file is read
    trajectory, path = Path(trajectory), Path(path)
    if path.resolve() == trajectory.resolve():
        raise OptionError(f"output {path} is the input trajectory; choose another output file")
    traj = load_trajectory(trajectory)
    return export(traj, path, fmt.name, robot=robot, urdf=urdf, profile=profile, source=trajectory)
