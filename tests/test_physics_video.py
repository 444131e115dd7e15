"""retarget.physics.video: ``retarget simulate --video`` renders offscreen and writes an MP4, or says
in one line why not.

MuJoCo picks its OpenGL backend when first imported, so each case runs the command in a fresh
process with ``MUJOCO_GL`` set. The rendering case needs EGL (Debian: libegl1, libegl-mesa0) and
is skipped, naming what is missing, where it has none.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from ik.robot import load_robot
from retarget.physics import synthetic
from tests.conftest import REPO


@pytest.fixture(scope="module")
def trajectory(tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "standing.npz"
    return synthetic.standing(load_robot("talos"), seconds=0.5).save(path)


def _simulate(args, backend):
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env["MUJOCO_GL"] = backend
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "retarget.physics.cli", *args], capture_output=True,
                          text=True, env=env, cwd=REPO, timeout=300)


def _egl_available() -> bool:
    probe = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); mujoco.Renderer(m, 8, 8)")
    env = {**os.environ, "MUJOCO_GL": "egl"}
    return subprocess.run([sys.executable, "-c", probe], capture_output=True, env=env,
                          timeout=120).returncode == 0


def test_video_is_rendered_and_written(trajectory, tmp_path):
    if not _egl_available():
        pytest.skip("no EGL for offscreen rendering (install libegl1 libegl-mesa0)")
    import cv2

    out = tmp_path / "run.mp4"
    result = _simulate([str(trajectory), "--video", str(out), "--settle", "0.1", "--hold", "0.1"], "egl")
    assert result.returncode == 0, result.stderr
    assert out.is_file() and not list(tmp_path.glob(".run.*"))  # renamed into place, no leftovers
    capture = cv2.VideoCapture(str(out))
    frames = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
    assert frames == pytest.approx(30 * 0.7, abs=2)
    capture.set(cv2.CAP_PROP_POS_FRAMES, frames // 2)
    ok, image = capture.read()
    assert ok and image.shape == (480, 640, 3)
    assert np.std(image) > 10  # a robot on a floor, not a blank frame


def test_no_opengl_backend_is_one_line_and_exit_2(trajectory, tmp_path):
    out = tmp_path / "run.mp4"
    result = _simulate([str(trajectory), "--video", str(out)], "glfw")  # glfw without a display
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "OpenGL" in lines[0] and "MUJOCO_GL=egl" in lines[0]
    assert not out.exists() and not list(tmp_path.glob(".run.*"))
