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
