"""Video of a simulated run: MuJoCo's offscreen renderer, frames written as MP4 by OpenCV.

Offscreen rendering needs an OpenGL backend, chosen by the ``MUJOCO_GL`` environment variable
before MuJoCo is first imported: ``egl`` (GPU or Mesa's EGL; Debian: ``libegl1`` and
``libegl-mesa0``) or ``osmesa`` (software; Debian: ``libosmesa6``). ``retarget simulate --video``
picks ``egl`` when ``MUJOCO_GL`` is unset and there is no display. Where no backend works,
:class:`VideoRecorder` raises a one-line :class:`retarget.errors.RetargetError` saying so.

The camera follows the floating base from the front-left, at a distance scaled to the robot's
standing height. The file is written to a temporary name beside the target and renamed when done,
so a failed run leaves no partial video.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import mujoco
import numpy as np

from retarget.errors import RetargetError
from retarget.files import AtomicFile
from retarget.physics import BACKEND_HINT


class VideoRecorder:
    """Renders frames of a run and writes them as an MP4 (MPEG-4 part 2; H.264 where that is missing).

    Args:
        physics_model: the :class:`retarget.physics.model.PhysicsModel` being simulated.
        path: output file (``.mp4``).
        fps: frames per second of the video.
        width, height: pixels.

    Raises:
        RetargetError: no offscreen OpenGL backend, or the output cannot be opened.
    """

    def __init__(self, physics_model, path: str | Path, fps: float = 30.0, width: int = 640,
                 height: int = 480):
        self.pm = physics_model
        self.path = Path(path)
        self.fps = float(fps)
        model = physics_model.model
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # glfw warns before failing without a display
                self.renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:  # FatalError, ImportError, RuntimeError, depending on the backend
            backend = os.environ.get("MUJOCO_GL", "") or "default (glfw, needs a display)"
            raise RetargetError(f"cannot render video: no usable OpenGL backend (MUJOCO_GL={backend}: "
                                f"{_first_line(exc)}); {BACKEND_HINT}") from None
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth = 150.0
        self.camera.elevation = -12.0
        stand = physics_model.robot.q_standing[2]
        self.camera.distance = 2.6 * float(stand)
        self.height_offset = -0.25 * float(stand)
        self.option = mujoco.MjvOption()
        for group in range(6):
            self.option.geomgroup[group] = 1 if group in (0, 1, 2) else 0
        self._file = AtomicFile(self.path, suffix=".mp4")
        self._tmp = self._file.tmp
        self._writer = None
        self._size = (width, height)
        self.frames = 0

    def _open(self):
        import cv2  # OpenCV takes about 0.1 s to import and only video needs it

        for codec in ("mp4v", "avc1"):
            writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*codec), self.fps, self._size)
            if writer.isOpened():
                return writer
            writer.release()
        self._discard()
        raise RetargetError(f"{self.path}: OpenCV cannot open an MP4 writer here")

    def capture(self, data: mujoco.MjData) -> None:
        """Render the current state and append it to the video."""
        if self._writer is None:
            self._writer = self._open()
        base = data.xpos[self.pm.base_body]
        self.camera.lookat[:] = [base[0], base[1], base[2] + self.height_offset]
        self.renderer.update_scene(data, camera=self.camera, scene_option=self.option)
        rgb = self.renderer.render()
        self._writer.write(np.ascontiguousarray(rgb[:, :, ::-1]))
        self.frames += 1

    def close(self) -> Path:
        """Finish the file (renamed into place) and free the renderer."""
        if self._writer is not None:
            self._writer.release()
        self.renderer.close()
        if self.frames == 0:
            self._discard()
            raise RetargetError(f"{self.path}: no frame was rendered")
        return self._file.commit()

    def abort(self) -> None:
        """Drop the partial video (after a failed run)."""
        if self._writer is not None:
            self._writer.release()
        self.renderer.close()
        self._discard()

    def _discard(self) -> None:
        self._file.discard()


def _first_line(exc: Exception) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__
