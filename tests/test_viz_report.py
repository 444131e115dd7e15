"""retarget.viz.report / viz.plots / viz.series: every file written, the JSON matches the trajectory,
real images."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.conftest import DATA, converted, require

WAVE = DATA / "mocap" / "bandai" / "dataset-2_wave-right-hand_normal_001.bvh"


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The report of the Bandai wave clip on TALOS, with the capture."""
    from retarget.viz.report import write_report

    motion, traj = converted(require(WAVE), "talos")
    out = tmp_path_factory.mktemp("report")
    return traj, write_report(traj, out, motion=motion, trajectory_path="wave_talos.npz", source_path=WAVE)


def _same(a, b) -> bool:
    """JSON equality where the report's null stands for the trajectory's NaN."""
    if isinstance(b, float) and math.isnan(b):
        return a is None
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def test_every_file_is_written(report):
    traj, rep = report
    names = {f["file"] for f in rep.files}
    groups = {"legs", "torso", "arms", "head", "other"}
    assert names == {"zmp.png", "zmp_time.png", "com.png", "velocity.png", "foot_drift.png", "fidelity.png",
                     "torque.png", "cop.png", "summary.json", "summary.md"} | {
                         f"joints_{g}.png" for g in groups}
    for path in rep.paths():
        assert path.is_file() and path.stat().st_size > 1000, path
    assert not list(rep.directory.glob(".*.tmp"))  # atomic writes leave no temporaries


def test_json_matches_the_trajectory_summary(report):
    traj, rep = report
    data = json.loads((rep.directory / "summary.json").read_text())  # strict JSON: no NaN
    assert _same(data["summary"], traj.metadata["summary"])
    assert data["robot"] == "talos" and data["frames"] == traj.n_frames and data["fps"] == traj.fps
    s, m = traj.metadata["summary"], data["measured"]
    # the report's own measurements from the arrays agree with the conversion's figures
    for key in ("zmp_margin_min_mm", "zmp_margin_mean_mm", "zmp_centre_distance_mean_mm",
                "zmp_centre_distance_max_mm"):
        assert m[key] == pytest.approx(s[key], abs=1e-6), key
    assert m["zmp_inside_all_frames"] == s["zmp_inside_all_frames"]
    assert max(m["sole_drift_max_mm"].values()) == pytest.approx(s["sole_drift_mm"], abs=1e-6)
    for name, stats in m["fidelity"].items():  # per descriptor, the same pooling as retarget.fidelity.compare
        ref = s["fidelity"][name]
        assert stats["frames"] == ref["frames"], name
        if ref["frames"]:
            assert stats["mean"] == pytest.approx(ref["mean"], abs=1e-6), name
    # velocity fractions: the peak is below the URDF limit on every joint (zero violations in the summary)
    assert s["velocity_limit_violations"] == 0
    assert max(v for v in m["velocity_peak_fraction"].values() if v is not None) <= 1.0 + 1e-9
    assert min(m["position_clearance_min_deg"].values()) >= 0.0


def test_plots_are_real_images_of_their_size(report):
    from PIL import Image

    _, rep = report
    for f in rep.files:
        if not f["file"].endswith(".png"):
            continue
        with Image.open(rep.directory / f["file"]) as im:
            image = np.asarray(im.convert("RGB"))
        assert image.shape == (f["height"], f["width"], 3), f
        assert min(f["width"], f["height"]) >= 250, f
        ink = np.any(image < 200, axis=2).mean()  # share of non-background pixels: lines, text, patches
        assert 0.01 < ink < 0.9, (f["file"], ink)


def test_markdown_shows_every_plot_and_the_figures(report):
    traj, rep = report
    text = (rep.directory / "summary.md").read_text()
    for f in rep.files:
        if f["file"].endswith(".png"):
            assert f"]({f['file']})" in text
    assert f"{traj.metadata['summary']['zmp_margin_min_mm']:.1f}" in text
    assert "right_elbow_flexion" in text


def test_inset_polygon_and_drift_series(report):
    from ik.robot import load_robot
    from retarget.viz.series import inset_polygon, sole_drift
    from stabiliser.support import signed_distance

    traj, _ = report
    polygon = np.asarray(traj.support_polygon)
    inner = inset_polygon(polygon, 0.025)
    np.testing.assert_allclose(signed_distance(inner, polygon), 0.025, atol=1e-9)
    assert inset_polygon(polygon, 1.0) is None
    drift = sole_drift(load_robot("talos"), traj)
    assert set(drift) == {"left", "right"}
    assert drift["left"]["position_mm"][0] == 0.0 and drift["left"]["position_mm"].max() < 1e-3


WALK = DATA / "mocap" / "bandai" / "dataset-1_walk_normal_001.bvh"


@pytest.fixture(scope="module")
def walk_report(tmp_path_factory):
    """The report of the Bandai walk clip on TALOS, converted stepping (footsteps, both contact sets)."""
    from retarget.viz.report import write_report

    _, traj = converted(require(WALK), "talos", stabilise=False)
    assert traj.footsteps is not None and traj.contacts is not None and traj.human_contacts is not None
    return traj, write_report(traj, tmp_path_factory.mktemp("walk_report"))


def test_stepping_report_draws_footsteps_and_gait(walk_report):
    from PIL import Image

    traj, rep = walk_report
    entries = {f["file"]: f for f in rep.files}
    text = (rep.directory / "summary.md").read_text()
    for name in ("footsteps.png", "gait.png"):
        f = entries[name]
        with Image.open(rep.directory / name) as im:
            image = np.asarray(im.convert("RGB"))
        assert image.shape == (f["height"], f["width"], 3) and min(image.shape[:2]) >= 250
        assert 0.01 < np.any(image < 200, axis=2).mean() < 0.9
        assert f"]({name})" in text and f["caption"] in text  # the image and its one-sentence caption
    # the stepping figures of the conversion summary, as a table
    figures = traj.metadata["summary"]["stepping_figures"]
    assert "## Stepping" in text
    assert f"| steps, person: left / right | {figures['steps_person']['left']} / " \
           f"{figures['steps_person']['right']} |" in text
    assert f"| steps, robot: left / right | {figures['steps_robot']['left']} / " \
           f"{figures['steps_robot']['right']} |" in text
    for key, spec in (("base_travel_ratio", ".3f"), ("contact_f1", ".3f"), ("foot_skate_percent", ".2f")):
        assert format(figures[key], spec) in text, key
    for label in ("stance slip", "sole penetration"):
        assert f"| {label}" in text
    data = json.loads((rep.directory / "summary.json").read_text())
    assert {"footsteps.png", "gait.png"} <= {f["file"] for f in data["files"]}


def test_fixed_feet_report_has_no_stepping_figures(report, tmp_path):
    import dataclasses

    from retarget.viz.report import write_report

    traj, rep = report
    assert traj.footsteps is None
    text = (rep.directory / "summary.md").read_text()
    assert "footsteps.png" not in text and "gait.png" not in text and "## Stepping" not in text
    assert not (rep.directory / "footsteps.png").exists() and not (rep.directory / "gait.png").exists()
    # an old file: no contact fields at all
    old = dataclasses.replace(traj, contacts=None, human_contacts=None, footsteps=None)
    again = write_report(old, tmp_path)
    assert {f["file"] for f in again.files} == {f["file"] for f in rep.files} - {"fidelity.png"}


def test_footstep_plot_places_the_sole_rectangles(walk_report):
    from ik.robot import load_robot
    from retarget.footsteps import rectangle_corners
    from retarget.viz import plots

    traj, _ = walk_report
    soles = load_robot("talos").profile.soles
    fig = plots.footsteps(traj, {side: s.corners() for side, s in soles.items()})
    patches = fig.axes[0].patches
    robot = [p for p in patches if p.get_fill()]
    person = [p for p in patches if not p.get_fill()]
    steps = traj.footsteps
    assert len(robot) == len(person) == len(steps)
    order = plots.footstep_order(steps)
    assert np.all(np.diff(steps[order, 4]) >= 0)  # numbered in time order
    for k, i in enumerate(order):
        s = soles["left" if steps[i, 0] == 0 else "right"]
        rect = (*s.x, *s.y)
        np.testing.assert_allclose(robot[k].get_xy()[:4],
                                   rectangle_corners(steps[i, 1:3], steps[i, 3], rect), atol=1e-9)
        np.testing.assert_allclose(person[k].get_xy()[:4],
                                   rectangle_corners(steps[i, 6:8], steps[i, 8], rect), atol=1e-9)
        assert person[k].get_linestyle() != "-"  # dashed outline
        assert robot[k].get_facecolor()[:3] == person[k].get_edgecolor()[:3]  # one colour per side
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert {str(n) for n in range(1, len(steps) + 1)} <= texts


def test_gait_bars_are_the_contact_frames(walk_report):
    import dataclasses

    from retarget.viz import plots

    traj, _ = walk_report
    fig = plots.gait(traj)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["robot right", "person right", "robot left",
                                                          "person left"]
    flags = [traj.human_contacts[:, 0], traj.contacts[:, 0], traj.human_contacts[:, 1], traj.contacts[:, 1]]
    bars = [c for c in ax.collections if len(c.get_paths())]
    assert len(bars) == 4
    for coll, flag in zip(bars, flags, strict=True):
        width = sum(p.get_extents().width for p in coll.get_paths())
        assert width == pytest.approx(flag.sum() / traj.fps, abs=1e-9)
    # without the person's contacts the rows say so, and nothing fails
    fig = plots.gait(dataclasses.replace(traj, human_contacts=None))
    assert sum(t.get_text() == "not recorded" for t in fig.axes[0].texts) == 2
