"""stabiliser.lipm: the balance controller on an ideal LIPM plant."""

import numpy as np
import pytest

from stabiliser.errors import OptionError
from stabiliser.lipm import LipmController, LipmGains
from stabiliser.zmp import GRAVITY


def simulate(controller, x0, disturbance=(0.0, 0.0), steps=600):
    """Ideal plant: the CoM follows the reference velocity; measured ZMP = LIPM ZMP + disturbance."""
    dt = controller.dt
    com = np.array([x0[0], x0[1], controller.com_height])
    vel = np.zeros(3)
    zmp = None
    history = []
    for _ in range(steps):
        v_ref, acc = controller.step(com, vel, zmp)
        zmp = com[:2] - acc * controller.com_height / GRAVITY + np.asarray(disturbance)
        vel = np.array([v_ref[0], v_ref[1], 0.0])
        com = com + vel * dt
        history.append((com.copy(), zmp.copy()))
    return history


def test_converges_to_polygon_centre():
    ctrl = LipmController(centre=np.array([0.01, -0.02]), com_height=0.87, dt=0.01)
    hist = simulate(ctrl, x0=(0.05, 0.03), steps=3000)
    com, zmp = hist[-1]
    assert com[:2] == pytest.approx([0.01, -0.02], abs=1e-4)
    assert zmp == pytest.approx([0.01, -0.02], abs=1e-4)


def test_integral_removes_a_constant_zmp_offset():
    ctrl = LipmController(centre=np.zeros(2), com_height=0.87, dt=0.01, gains=LipmGains(gamma=1.0))
    hist = simulate(ctrl, x0=(0.0, 0.0), disturbance=np.array([0.02, 0.0]), steps=3000)
    _, zmp = hist[-1]
    assert abs(zmp[0]) < 1e-3


def test_without_integral_the_offset_stays():
    ctrl = LipmController(centre=np.zeros(2), com_height=0.87, dt=0.01, gains=LipmGains(gamma=0.0))
    _, zmp = simulate(ctrl, x0=(0.0, 0.0), disturbance=np.array([0.02, 0.0]), steps=3000)[-1]
    assert zmp[0] == pytest.approx(0.02, abs=1e-3)


def test_bad_gains():
    with pytest.raises(OptionError):
        LipmGains(gamma=-1.0)
    with pytest.raises(OptionError):
        LipmController(centre=np.zeros(2), com_height=0.0, dt=0.01)
