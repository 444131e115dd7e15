"""retarget.contacts: contact phases of the feet and the gait summary, synthetic and on the real clips."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import retarget
from retarget.contacts import (
    ContactPhases,
    ContactThresholds,
    contact_phases,
    detect_contacts,
    foot_points,
    gait_summary,
    runs,
)
from retarget.motion import HumanMotion
from tests.conftest import DATA, require

# --- a made-up gait ----------------------------------------------------------------------------------

#: Swings (start s, end s, forward distance m) of a walk of 3.2 s: left, right.
WALK = ([(0.5, 0.9, 0.5), (1.7, 2.1, 1.0)], [(1.1, 1.5, 1.0), (2.3, 2.7, 1.0)])
WALK_DURATION = 3.2
#: True stance phases of WALK, s.
WALK_STANCE = ([(0.0, 0.5), (0.9, 1.7), (2.1, 3.2)], [(0.0, 1.1), (1.5, 2.3), (2.7, 3.2)])
#: Timing tolerance, s: a point counts as down within 1 cm of the floor at up to 1 m/s, which the swing
#: profile below reaches about 0.05 s from its ends.
TOL = 0.075


def foot_track(fps, duration, swings, y, ankle=0.07, z0=0.0, lift=(0.12, 0.08)):
    """heel, toe (N, 3) of one foot standing at x = 0 on a floor at z0 and moving forward during each
    swing (t0, t1, dx): zero speed at both ends, heel and toes rising by ``lift`` at mid-swing."""
    t = np.arange(int(round(duration * fps)) + 1) / fps
    x, bump = np.zeros_like(t), np.zeros_like(t)
    for t0, t1, dx in swings:
        s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
        x += dx * (s - np.sin(2 * np.pi * s) / (2 * np.pi))
        bump += np.sin(np.pi * s) ** 2
    heel = np.stack([x, np.full_like(t, y), z0 + ankle + lift[0] * bump], axis=1)
    toe = np.stack([x + 0.15, np.full_like(t, y), z0 + lift[1] * bump], axis=1)
    return heel, toe


def gait(fps, swings=WALK, duration=WALK_DURATION, **kw):
    """heel, toe (N, 2, 3) and valid (N, 2, 2) of both feet (left at y = +0.1, right at -0.1)."""
    left, right = (foot_track(fps, duration, sw, y, **kw) for sw, y in zip(swings, (0.1, -0.1), strict=True))
    heel = np.stack([left[0], right[0]], axis=1)
    toe = np.stack([left[1], right[1]], axis=1)
    return heel, toe, np.ones(heel.shape[:2] + (2,), dtype=bool)


def assert_intervals(phases, truth, tol=TOL):
    for side in range(2):
        got = [(a / phases.fps, b / phases.fps) for a, b in phases.intervals(side)]
        assert len(got) == len(truth[side]), (side, got)
        for (a, b), (ta, tb) in zip(got, truth[side], strict=True):
            assert abs(a - ta) <= tol and abs(b - tb) <= tol, (side, got, truth[side])


# --- synthetic --------------------------------------------------------------------------------------

@pytest.mark.parametrize("fps", [30.0, 120.0])
def test_walk_intervals_and_summary(fps):
    heel, toe, valid = gait(fps)
    phases = detect_contacts(heel, toe, valid, fps)
    assert phases.stance.shape == (len(heel), 2) and phases.stance.dtype == bool
    assert abs(phases.ground) < 1e-9
    assert_intervals(phases, WALK_STANCE)
    g = gait_summary(phases, heel, toe)
    assert g["steps"] == {"left": 2, "right": 2}
    assert g["step_length_m"]["mean"] == pytest.approx(np.hypot(0.5, 0.2), abs=0.01)
    assert g["step_width_m"] == pytest.approx(0.2, abs=0.005)
    assert g["step_duration_s"] == pytest.approx(0.6, abs=0.02)
    assert g["cadence_steps_per_min"] == pytest.approx(100.0, abs=4.0)
    assert g["flight_phases"] == {"count": 0, "total_s": 0.0}
    # six swing ends, each within TOL: 0.5 +- 6 TOL / 3.2 s
    assert g["double_support_fraction"] == pytest.approx(0.5, abs=0.15)
    assert g["double_support_fraction"] + g["single_support_fraction"] == pytest.approx(1.0)
    json.dumps(g, allow_nan=False)


@pytest.mark.parametrize("fps", [30.0, 120.0])
def test_noise_adds_no_steps(fps):
    heel, toe, valid = gait(fps)
    rng = np.random.default_rng(0)
    noisy = detect_contacts(heel + rng.normal(0, 0.004, heel.shape), toe + rng.normal(0, 0.008, toe.shape),
                            valid, fps)
    assert_intervals(noisy, WALK_STANCE)


def test_noisy_standing_stays_in_stance():
    """Kinect-like: 10 s standing at 30 fps, joints jittering by 5 mm (heels) and 1.5 cm (toes)."""
    heel, toe, valid = gait(30.0, swings=([], []), duration=10.0)
    rng = np.random.default_rng(1)
    phases = detect_contacts(heel + rng.normal(0, 0.005, heel.shape), toe + rng.normal(0, 0.015, toe.shape),
                             valid, 30.0)
    assert phases.stance.all()
    assert gait_summary(phases, heel, toe)["steps"] == {"left": 0, "right": 0}


def test_ground_and_ankle_height_do_not_matter():
    """A floor 3 cm below z = 0 and CMU-like ankles 2 cm up give the same phases."""
    base = detect_contacts(*gait(30.0), 30.0)
    shifted = detect_contacts(*gait(30.0, z0=-0.03, ankle=0.02), 30.0)
    assert shifted.ground == pytest.approx(-0.03, abs=1e-6)
    assert np.array_equal(base.stance, shifted.stance)


def hover_foot(fps, hover_high):
    """A standing right foot and a left foot that, after 1 s of stance, rises 5 cm slowly (1 s), hovers
    there with +-5 mm wobble (1 s) and comes back down (1 s); with ``hover_high`` it lifts 15 cm
    first and comes down to the same 5 cm."""
    heel, toe, valid = gait(fps, swings=([], []), duration=5.0)
    t = np.arange(len(heel)) / fps
    ramp = np.clip(t - 1.0, 0, 1) - np.clip(t - 3.0, 0, 1)
    z = 0.05 * (0.5 - 0.5 * np.cos(np.pi * ramp)) + 0.005 * np.sin(2 * np.pi * 3 * t) * (ramp == 1)
    if hover_high:
        z = z + 0.10 * np.sin(np.pi * np.clip(t - 1.0, 0, 1)) ** 2 * (t < 2.0)
    heel[:, 0, 2] += z
    toe[:, 0, 2] += z
    return heel, toe, valid


def test_hysteresis():
    """Between 1x and 1.5x the height thresholds a foot keeps its state: a standing foot that rises there
    stays in stance, a swinging one that comes down there stays in swing."""
    phases = detect_contacts(*hover_foot(30.0, hover_high=False), 30.0)
    assert phases.stance.all()
    no_band = detect_contacts(*hover_foot(30.0, hover_high=False), 30.0, ContactThresholds(hysteresis=1.0))
    assert len(no_band.intervals(0)) == 2
    high = detect_contacts(*hover_foot(30.0, hover_high=True), 30.0)
    (a0, b0), (a1, b1) = high.intervals(0)
    # lifts off as the toes pass 4.5 cm (1.23 s), lands as the heel passes 4 cm on the way down (3.3 s)
    assert a0 == 0 and 1.1 < b0 / 30.0 < 1.4 and 3.2 < a1 / 30.0 < 3.4 and b1 == len(high.stance) - 1
    assert high.stance[:, 1].all()


@pytest.mark.parametrize("fps", [30.0, 120.0])
def test_min_durations(fps):
    """A 0.06 s spike of the right foot's points (a tracking glitch) is no swing unless min_swing_s
    allows it; the left foot's touch between two swings (0.05 s flat on the floor, detected as about
    0.15 s) is a stance unless min_stance_s is longer."""
    heel, toe, valid = gait(fps, swings=([(1.0, 1.5, 0.5), (1.55, 2.05, 0.5)], []), duration=3.0,
                            lift=(0.3, 0.3))
    t = np.arange(len(heel)) / fps
    spike = (t >= 0.4) & (t < 0.46)
    heel[spike, 1, 2] += 0.2
    toe[spike, 1, 2] += 0.2
    phases = detect_contacts(heel, toe, valid, fps)
    assert phases.stance[:, 1].all()
    assert len(phases.intervals(0)) == 3
    assert len(detect_contacts(heel, toe, valid, fps, ContactThresholds(min_swing_s=0.0)).intervals(1)) == 2
    assert len(detect_contacts(heel, toe, valid, fps, ContactThresholds(min_stance_s=0.2)).intervals(0)) == 2


@pytest.mark.parametrize("fps", [30.0, 120.0])
def test_missing_toes(fps):
    heel, toe, valid = gait(fps)
    valid[:, :, 1] = False
    phases = detect_contacts(heel, heel.copy(), valid, fps)
    assert_intervals(phases, WALK_STANCE)
    g = gait_summary(phases, heel, heel)
    assert g["steps"] == {"left": 2, "right": 2}
    assert g["step_width_m"] == pytest.approx(0.2, abs=0.005)  # lateral axis falls back to world y


def test_motion_without_toes():
    fps = 30.0
    heel, _, _ = gait(fps)
    n = len(heel)
    segments = ("pelvis", "chest", "left_foot", "right_foot")
    positions = np.stack([heel[:, 0] + [0, -0.1, 0.9], heel[:, 0] + [0, -0.1, 1.3], heel[:, 0], heel[:, 1]],
                         axis=1)
    quats = np.tile([0.0, 0.0, 0.0, 1.0], (n, 4, 1))
    motion = HumanMotion(fps, segments, positions, quats, np.ones((n, 4), dtype=bool))
    h, t, v = foot_points(motion)
    assert np.array_equal(t, h) and not v[:, :, 1].any() and v[:, :, 0].all()
    assert_intervals(contact_phases(motion), WALK_STANCE)


def test_invalid_frames_hold_the_last_state():
    fps = 30.0
    heel, toe, valid = gait(fps)
    t = np.arange(len(heel)) / fps
    gap_stance = (t > 1.1) & (t < 1.5)  # left foot standing
    gap_swing = (t > 1.2) & (t < 1.4)  # right foot mid-swing
    gap_start = t < 0.2
    for gap, side in ((gap_stance, 0), (gap_swing, 1), (gap_start, 0)):
        valid[gap, side] = False
        heel[gap, side] = np.nan if side == 0 else 5.0  # garbage: invalid must be ignored
        toe[gap, side] = -3.0
    phases = detect_contacts(heel, toe, valid, fps)
    assert phases.stance[gap_stance, 0].all() and not phases.stance[gap_swing, 1].any()
    assert phases.stance[gap_start, 0].all()
    assert not phases.measured[gap_stance, 0].any() and phases.measured[:, 1][~gap_swing].all()
    assert_intervals(phases, WALK_STANCE)


def test_unmeasured_feet_are_taken_as_standing():
    heel, toe, valid = gait(30.0)
    phases = detect_contacts(heel, toe, np.zeros_like(valid), 30.0)
    assert phases.stance.all() and not phases.measured.any()
    g = gait_summary(phases, heel, toe)
    assert g["feet_measured_fraction"] == {"left": 0.0, "right": 0.0} and g["step_width_m"] is None


@pytest.mark.parametrize("fps", [30.0, 120.0])
def test_all_flight(fps):
    """Feet that never come within 0.3 m of z = 0 are never in stance (no ground to find up there)."""
    heel, toe, valid = gait(fps, swings=WALK, z0=0.3)
    phases = detect_contacts(heel, toe, valid, fps)
    assert not phases.stance.any() and (phases.support == 0).all()
    g = gait_summary(phases, heel, toe)
    assert g["steps"] == {"left": 0, "right": 0}
    assert g["flight_phases"] == {"count": 1, "total_s": pytest.approx(len(heel) / fps, abs=1e-3)}


def test_flight_phases_of_a_jump():
    """Both feet leave the floor together for 0.4 s, twice."""
    swings = [(1.0, 1.4, 0.8), (2.2, 2.6, 0.8)]
    heel, toe, valid = gait(120.0, swings=(swings, swings), duration=3.5, lift=(0.3, 0.3))
    phases = detect_contacts(heel, toe, valid, 120.0)
    g = gait_summary(phases, heel, toe)
    assert g["steps"] == {"left": 2, "right": 2}
    assert g["flight_phases"]["count"] == 2
    assert 0.8 - 4 * TOL <= g["flight_phases"]["total_s"] <= 0.8  # four ends, each within TOL
    assert g["single_support_fraction"] < 0.02
    # a jump's "step" pairs each landing with the other foot's take-off stance: 0.8 m forward, 0.2 m across
    assert g["step_length_m"]["mean"] == pytest.approx(np.hypot(0.8, 0.2), abs=0.01)


def test_intervals_and_support():
    stance = np.array([[1, 1], [1, 0], [0, 0], [0, 1], [1, 1], [1, 1]], dtype=bool)
    phases = ContactPhases(30.0, stance, 0.0)
    assert phases.intervals(0) == [(0, 1), (4, 5)] and phases.intervals(1) == [(0, 0), (3, 5)]
    assert phases.support.tolist() == [3, 1, 0, 2, 3, 3] and phases.support.dtype == np.int8
    assert runs(np.array([True])) == [(0, 0, True)] and runs(np.zeros(0, dtype=bool)) == []


def test_bad_shapes_raise():
    heel, toe, valid = gait(30.0)
    with pytest.raises(ValueError):
        detect_contacts(heel[:, :1], toe, valid, 30.0)
    with pytest.raises(ValueError):
        detect_contacts(heel, toe, valid[:-1], 30.0)
    with pytest.raises(ValueError):
        detect_contacts(heel, toe, valid, 0.0)


@settings(max_examples=200, deadline=None)
@given(data=st.data(), n=st.integers(1, 90), fps=st.sampled_from([30.0, 30.3, 60.0, 120.0]))
def test_never_raises_on_finite_input(data, n, fps):
    coords = arrays(np.float64, (n, 2, 3), elements=st.floats(-5.0, 5.0, allow_nan=False))
    heel, toe = data.draw(coords), data.draw(coords)
    valid = data.draw(arrays(np.bool_, (n, 2, 2)))
    phases = detect_contacts(heel, toe, valid, fps)
    assert phases.stance.shape == (n, 2) and phases.stance.dtype == bool
    assert phases.measured.shape == (n, 2) and np.isfinite(phases.ground)
    assert set(np.unique(phases.support)) <= {0, 1, 2, 3}
    for side in range(2):
        assert all(0 <= a <= b < n for a, b in phases.intervals(side))
    json.dumps(gait_summary(phases, heel, toe), allow_nan=False)


# --- the real clips ---------------------------------------------------------------------------------

STANDING = ["mocap/bandai/dataset-1_bow_normal_001.bvh",
            "mocap/bandai/dataset-2_raise-up-right-hand_normal_001.bvh",
            "mocap/bandai/dataset-2_wave-right-hand_normal_001.bvh",
            "trackers/kinect_v2/Ges01_wavehand.csv", "trackers/kinect_v2/Ges05_demopoint.csv",
            "trackers/xsens_mvnx/test_mocap.mvnx"]

#: Steps (left, right) checked against the swing peaks of the foot heights, clip by clip. A swing the
#: clip starts in counts when its landing is in the clip; a swing at the end that has not landed does not.
WALKS = {
    "mocap/bandai/dataset-1_walk_normal_001.bvh": (6, 6),
    "mocap/bandai/dataset-2_walk_normal_001.bvh": (7, 8),  # right: a low first step (heel 3.5 cm) then 7
    "mocap/bandai/dataset-1_walk-left_normal_001.bvh": (4, 4),
    "mocap/bandai/dataset-1_walk-back_normal_001.bvh": (1, 1),
    "mocap/bandai/dataset-2_walk-turn-right_normal_001.bvh": (3, 3),
    "mocap/cmu/bvh11_131_01.bvh": (4, 5),  # 120 fps: start, walk, stop (with a deep lunge)
}
OTHER = {
    # right: 3 kicks + 2 small steps; left (support foot): 2 shuffles of 2 cm, its 4 pivots on the ball are
    # no steps
    "mocap/bandai/dataset-1_kick_normal_001.bvh": (2, 5),
    # left: a 2 cm shuffle, 2 steps and the jump; right: 5 swings, a toe tap (0.13 s) splitting one, the jump
    "mocap/cmu/bvh11_131_03.bvh": (4, 8),
    "mocap/cmu/fairmotion_01_01.bvh": (12, 12),  # 10 two-footed jumps + 2 turning steps per foot
}


def gait_of(clip):
    motion = retarget.load_motion(require(DATA / clip))
    heel, toe, _ = foot_points(motion)
    phases = contact_phases(motion)
    return phases, gait_summary(phases, heel, toe)


@pytest.mark.parametrize("clip", STANDING)
def test_standing_clips(clip):
    phases, g = gait_of(clip)
    assert g["steps"] == {"left": 0, "right": 0}
    assert phases.stance.mean(axis=0).min() >= 0.99
    assert g["flight_phases"]["count"] == 0


@pytest.mark.parametrize("clip", list(WALKS))
def test_walks(clip):
    phases, g = gait_of(clip)
    assert (g["steps"]["left"], g["steps"]["right"]) == WALKS[clip]
    assert g["flight_phases"]["count"] == 0
    assert 0.05 <= g["double_support_fraction"] <= 0.5
    assert 0.5 <= g["step_length_m"]["mean"] <= 0.75
    if "bandai" in clip and "back" not in clip:
        assert 100 <= g["cadence_steps_per_min"] <= 120 and 0.05 <= g["step_width_m"] <= 0.2


@pytest.mark.parametrize("clip", list(OTHER))
def test_other_stepping_clips(clip):
    _, g = gait_of(clip)
    assert (g["steps"]["left"], g["steps"]["right"]) == OTHER[clip]


def flights(phases):
    return [(a / phases.fps, (b + 1 - a) / phases.fps) for a, b, on in runs(phases.support == 0) if on]


def test_hop_flight():
    """bvh11_131_03: one real flight, the two-footed hop at 6.6 s (0.25 s); the rest is single support
    or a gap too short to count."""
    phases, g = gait_of("mocap/cmu/bvh11_131_03.bvh")
    assert g["flight_phases"]["count"] == 1
    assert g["flight_phases"]["total_s"] == pytest.approx(0.25, abs=0.03)
    (start, length), = [f for f in flights(phases) if f[1] >= 0.05]
    assert start == pytest.approx(6.64, abs=0.05)


def test_jumps_flights():
    """fairmotion_01_01: ten forward jumps, each 0.4-0.5 s in the air; frame 0 (a T-pose) is no step."""
    phases, g = gait_of("mocap/cmu/fairmotion_01_01.bvh")
    assert g["flight_phases"]["count"] == 10
    assert all(0.35 <= length <= 0.5 for _, length in flights(phases))
    assert phases.stance[0].all()
