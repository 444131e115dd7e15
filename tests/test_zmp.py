"""stabiliser.zmp: LIPM and multibody ZMP, the linearised wrench and the ZMP constraint on it."""

import numpy as np
import pinocchio as pin
import pytest

from ik.dynamics import finite_difference_motion, trajectory_zmp
from ik.limits import ZmpLimit
from ik.robot import load_robot
from stabiliser.support import halfplanes
from stabiliser.zmp import contact_wrench, linearised_wrench, lipm_zmp, multibody_zmp


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos")


def test_static_zmp_is_com_projection(talos):
    m = talos.model
    data = m.createData()
    for q in (talos.q_standing, talos.q_neutral):
        zmp = multibody_zmp(m, data, q, np.zeros(m.nv), np.zeros(m.nv))
        assert zmp == pytest.approx(pin.centerOfMass(m, m.createData(), q)[:2], abs=1e-9)


def test_lipm_relation():
    com = np.array([[0.1, 0.0, 0.9]])
    acc = np.array([[1.0, -0.5, 0.0]])
    assert lipm_zmp(com, acc)[0] == pytest.approx([0.1 - 0.9 / 9.81, 0.5 * 0.9 / 9.81])
    assert (lipm_zmp(com, np.array([[1.0, 0.0, 1.0]]), variable_height=True)[0, 0]
            == pytest.approx(0.1 - 0.9 / 10.81))


def test_multibody_matches_lipm_for_a_translating_robot(talos):
    """Translating the whole robot horizontally: no angular momentum, so both ZMPs agree."""
    m = talos.model
    fps = 100.0
    t = np.arange(60) / fps
    qs = np.tile(talos.q_standing, (len(t), 1))
    qs[:, 0] += 0.02 * np.sin(2 * np.pi * t)
    zmp = trajectory_zmp(m, qs, fps)
    com = np.array([pin.centerOfMass(m, m.createData(), q) for q in qs])
    _, a = finite_difference_motion(m, qs, fps)
    lipm = lipm_zmp(com, a[:, :3])
    assert np.abs(zmp[1:-1] - lipm[1:-1]).max() < 1e-6


def test_constraint_exact_at_its_linearisation_point(talos):
    m = talos.model
    data = m.createData()
    rng = np.random.default_rng(0)
    q = talos.q_standing
    v_prev = rng.normal(0, 0.3, m.nv)
    v = v_prev + rng.normal(0, 0.3, m.nv)
    poly = np.array([[-0.11, -0.15], [0.1, -0.15], [0.1, 0.15], [-0.11, 0.15]])
    normals, offsets = halfplanes(poly)
    limit = ZmpLimit(normals, offsets, np.zeros((0, 2)), np.zeros(0))
    wrench = linearised_wrench(m, data, q, v_prev, 0.01, v_guess=v)
    constraint = limit.compute_constraint(wrench, np.zeros(m.nv), margin=0.02)
    g, h = constraint.G, constraint.h
    # the linearisation is exact at its point
    exact = contact_wrench(m, data, q, 0.5 * (v_prev + v), (v - v_prev) / 0.01)
    assert wrench.slope @ v + wrench.constant == pytest.approx(exact, rel=1e-8, abs=1e-6)
    zmp = multibody_zmp(m, data, q, 0.5 * (v_prev + v), (v - v_prev) / 0.01)
    # g v - h = for each edge (n . p - (d - margin)) * f_z : its sign says inside / outside
    fz = pin.rnea(m, data, q, 0.5 * (v_prev + v), (v - v_prev) / 0.01)[:6]
    fz = (data.liMi[1].act(pin.Force(fz))).linear[2]
    expected = (normals @ zmp - (offsets - 0.02)) * fz
    assert g @ v - h == pytest.approx(expected, rel=1e-6, abs=1e-6)
