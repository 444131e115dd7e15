"""DMPs: fit and reproduce a trajectory, exact integration, goal change, parameter vector, JSON."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from retarget.errors import InputError, OptionError
from retarget.learn.dmp import (
    FORMULATIONS,
    IJSPEERT_2013,
    KULVICIUS_2012,
    dmp_from_dict,
    fit,
    formulation,
    load_dmp,
)


def demo_trajectory(n: int = 91, duration: float = 3.0):
    """Three joints: a minimum-jerk reach, a bump that returns near its start, a slow drift (rad)."""
    t = np.linspace(0.0, duration, n)
    s = t / duration
    reach = 0.2 + 0.8 * (10 * s**3 - 15 * s**4 + 6 * s**5)
    bump = 0.5 * np.sin(np.pi * s) ** 2 + 0.05 * s
    drift = -0.3 + 0.1 * s
    return t, np.stack([reach, bump, drift], axis=1)


@pytest.mark.parametrize("name", list(FORMULATIONS))
@pytest.mark.parametrize("method", ["batch", "lwr"])
def test_fit_reproduces_the_demonstration(name, method):
    t, y = demo_trajectory()
    dmp = fit(y, t, ["a", "b", "c"], n_basis=20, form=name, method=method)
    roll = dmp.integrate(t)
    err = np.abs(roll.positions - y)
    span = np.ptp(y, axis=0)
    limit = 0.01 if method == "batch" else 0.03           # LWR fits each basis on its own: looser
    assert np.all(err.max(axis=0) < limit * span + 1e-3), err.max(axis=0)
    assert np.all(np.abs(roll.positions[-1] - y[-1]) < 0.01 * span + 1e-3)
    np.testing.assert_allclose(roll.positions[0], y[0])


@pytest.mark.parametrize("name", list(FORMULATIONS))
def test_integration_matches_an_ode_solver(name):
    t, y = demo_trajectory()
    dmp = fit(y, t, n_basis=20, form=name)
    form = dmp.formulation
    centres, widths = form.basis(dmp.n_basis)

    def rhs(time, x):
        s = time / dmp.tau
        psi = np.exp(-widths * (form.phase_of(s) - centres) ** 2)
        f = form.gate_of(s) * dmp.forcing_scale(dmp.goal) * (dmp.weights @ (psi / psi.sum()))
        attractor = dmp.goal + (dmp.y0 - dmp.goal) * form.goal_decay(s)
        pos, z = x[:3], x[3:]
        return np.concatenate([z / dmp.tau,
                               (form.stiffness * (attractor - pos) - form.damping * z + f) / dmp.tau])

    times = dmp.times(100.0)
    roll = dmp.integrate(times)
    ref = solve_ivp(rhs, (0.0, dmp.tau), np.concatenate([dmp.y0, dmp.tau * dmp.yd0]), t_eval=times,
                    rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(roll.positions, ref.y[:3].T, atol=1e-4)
    np.testing.assert_allclose(roll.velocities, ref.y[3:].T / dmp.tau, atol=2e-3)
    # accelerations: finite differences of the velocities agree inside
    fd = np.gradient(roll.velocities, times, axis=0)
    np.testing.assert_allclose(roll.accelerations[2:-2], fd[2:-2], atol=0.05)


def test_rates_agree_and_batches_equal_single_rollouts():
    t, y = demo_trajectory()
    dmp = fit(y, t)
    slow, fast, finest = dmp.rollout(30.0), dmp.rollout(100.0), dmp.rollout(1200.0)
    np.testing.assert_allclose(finest.positions[::40], slow.positions, atol=1e-3)
    np.testing.assert_allclose(finest.positions[::12], fast.positions, atol=5e-5)
    rng = np.random.default_rng(0)
    thetas = dmp.parameters() + 0.01 * rng.standard_normal((5, dmp.n_parameters))
    batch = dmp.integrate(slow.times, thetas)
    assert batch.positions.shape == (5, len(slow.times), 3)
    for k in range(5):
        single = dmp.integrate(slow.times, thetas[k])
        np.testing.assert_allclose(batch.positions[k], single.positions, atol=1e-12)
        np.testing.assert_allclose(batch.accelerations[k], single.accelerations, atol=1e-9)


def test_goal_change_ijspeert_scales_the_shape_and_ends_on_the_new_goal():
    t, y = demo_trajectory()
    dmp = fit(y, t, form="ijspeert2013")
    assert np.isnan(dmp.scale[0])                          # the reach joint moves: goal scaling
    dmp.yd0[:] = 0.0                                       # from rest, y - y0 is linear in g - y0
    times = dmp.times(100.0, duration=1.5 * dmp.tau)       # run on so the system settles
    old = dmp.integrate(times).positions
    goal = dmp.goal.copy()
    goal[0] = 1.4                                          # amplitude 0.8 -> 1.2
    new = dmp.with_parameters(np.hstack([dmp.weights, goal[:, None]]).ravel()).integrate(times).positions
    ratio = (goal[0] - dmp.y0[0]) / (dmp.goal[0] - dmp.y0[0])
    np.testing.assert_allclose(new[:, 0] - dmp.y0[0], ratio * (old[:, 0] - dmp.y0[0]), atol=1e-9)
    assert abs(new[-1, 0] - 1.4) < 2e-3
    np.testing.assert_allclose(new[:, 1:], old[:, 1:], atol=1e-12)   # the other joints do not change


def test_goal_change_variant_moves_the_end():
    t, y = demo_trajectory()
    dmp = fit(y, t, form="kulvicius2012")
    theta = dmp.parameters()
    _, goals = dmp.split(theta)
    shifted = theta.copy()
    shifted[dmp.goal_mask()] = goals + np.array([0.2, -0.1, 0.05])
    times = dmp.times(100.0, duration=2.0 * dmp.tau)
    end_old = dmp.integrate(times, theta).positions[-1]
    end_new = dmp.integrate(times, shifted).positions[-1]
    np.testing.assert_allclose(end_new - end_old, [0.2, -0.1, 0.05], atol=2e-3)


def test_the_variant_keeps_its_forcing_term_on_at_the_end():
    assert KULVICIUS_2012.gate_of(np.array([1.0]))[0] == pytest.approx(1 / (1 + np.exp(15 * 0.15)))
    assert KULVICIUS_2012.gate_of(np.array([1.0]))[0] > 0.09
    assert IJSPEERT_2013.gate_of(np.array([1.0]))[0] < 1e-3
    assert ((KULVICIUS_2012.stiffness, KULVICIUS_2012.damping, KULVICIUS_2012.goal_alpha)
            == (100.0, 20.0, 15.0))
    np.testing.assert_allclose(KULVICIUS_2012.phase_of(np.array([0.0, 0.5, 1.0])), [0.0, 0.5, 1.0])


def test_a_still_joint_gets_a_fixed_scale():
    t, y = demo_trajectory()
    y[:, 1] = 0.3 + 0.02 * np.sin(2 * np.pi * t / t[-1])  # starts and ends at 0.3: g - y0 = 0
    dmp = fit(y, t)
    assert dmp.scale[1] == pytest.approx(np.ptp(y[:, 1]))
    err = np.abs(dmp.integrate(t).positions[:, 1] - y[:, 1]).max()
    assert err < 2e-3


def test_parameter_vector_round_trip_and_upper_body_size():
    from ik.robot import load_robot
    from retarget.learn.reach import select_joints

    robot = load_robot("talos")
    names = select_joints(robot, "upper-body")
    assert len(names) == 18
    t = np.linspace(0, 2, 61)
    y = np.outer(np.sin(t), np.linspace(0.1, 1.0, 18))
    dmp = fit(y, t, names)
    theta = dmp.parameters()
    assert theta.shape == (378,)
    weights, goals = dmp.split(theta)
    np.testing.assert_array_equal(weights, dmp.weights)
    np.testing.assert_array_equal(goals, dmp.goal)
    np.testing.assert_array_equal(theta[20::21], dmp.goal)
    other = dmp.with_parameters(theta * 1.1)
    np.testing.assert_allclose(other.parameters(), theta * 1.1)
    assert dmp.goal_mask().sum() == 18


def test_json_round_trip(tmp_path):
    t, y = demo_trajectory()
    for name in FORMULATIONS:
        dmp = fit(y, t, ["a", "b", "c"], form=name)
        path = dmp.save(tmp_path / f"{name}.json", extra={"note": "test"})
        doc = json.loads(path.read_text())
        assert doc["format"] == "humanoid-retarget/dmp" and doc["metadata"]["note"] == "test"
        back = load_dmp(path)
        assert back.formulation == dmp.formulation and back.joint_names == ["a", "b", "c"]
        np.testing.assert_array_equal(back.parameters(), dmp.parameters())
        np.testing.assert_allclose(back.rollout(50.0).positions, dmp.rollout(50.0).positions, atol=1e-12)


def test_bad_inputs_raise_one_line_errors(tmp_path):
    t, y = demo_trajectory()
    with pytest.raises(OptionError):
        fit(y[:3], t[:3])
    with pytest.raises(OptionError):
        fit(y, t, method="magic")
    with pytest.raises(OptionError):
        formulation("nope")
    dmp = fit(y, t)
    with pytest.raises(OptionError):
        dmp.split(np.zeros(5))
    with pytest.raises(OptionError):
        dmp.integrate(np.array([0.0, 0.1, 0.3]))
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something else"}')
    with pytest.raises(InputError, match="not a DMP file"):
        load_dmp(bad)
    with pytest.raises(InputError):
        dmp_from_dict({"format": "humanoid-retarget/dmp"}, "x.json")
