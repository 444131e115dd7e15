"""retarget.inspection and retarget.cli.summary: what `inspect` and `convert` print."""

import json

import pytest

import retarget
from retarget.cli.main import main
from retarget.cli.summary import format_summary
from retarget.inspection import describe, format_description
from tests.conftest import DATA, REPO, require

SAMPLE = REPO / "data" / "samples" / "reach.bvh"


def test_describe_sample():
    d = describe(retarget.load_motion(SAMPLE))
    assert d["format"] == "bvh" and d["fps"] == 30.0 and d["frames"] == 180
    assert d["convention"] == "lafan1" and d["unit"] == "cm" and d["up_axis"] == "y"
    assert d["feet"]["planted"] and 1.5 < d["height_m"] < 1.9
    text = format_description(d)
    assert "planted" in text and "lafan1" in text


def test_summary_text():
    traj = retarget.convert(retarget.load_motion(SAMPLE), "g1")
    text = format_summary(traj.metadata["summary"], traj)
    for word in ("frames", "soles", "ZMP", "limits", "fidelity"):
        assert word in text


GAIT_KEYS = {"steps", "step_length_m", "step_width_m", "step_duration_s", "cadence_steps_per_min",
             "flight_phases", "double_support_fraction", "single_support_fraction", "ground_m",
             "feet_measured_fraction", "stance_intervals_s"}


def test_describe_sample_gait():
    d = describe(retarget.load_motion(SAMPLE))
    gait = d["gait"]
    assert set(gait) == GAIT_KEYS
    assert gait["steps"] == {"left": 0, "right": 0} and gait["flight_phases"]["count"] == 0
    assert gait["double_support_fraction"] == 1.0
    assert gait["stance_intervals_s"] == {"left": [[0.0, round(179 / 30, 4)]],
                                          "right": [[0.0, round(179 / 30, 4)]]}
    text = format_description(d)
    assert "steps left 0, right 0" in text and "double 100%" in text
    # a description without the gait section (an older report) still formats
    assert "gait" not in format_description({k: v for k, v in d.items() if k != "gait"})


def test_inspect_json_reports_the_gait(capsys):
    clip = require(DATA / "mocap/bandai/dataset-1_walk_normal_001.bvh")
    assert main(["inspect", str(clip), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    for key in ("file", "format", "fps", "feet", "stepping", "tpose_frame", "reader"):
        assert key in report
    gait = report["gait"]
    assert set(gait) == GAIT_KEYS and gait["steps"] == {"left": 6, "right": 6}
    for side in ("left", "right"):
        spans = gait["stance_intervals_s"][side]
        # every stance is a step but the one the clip starts in (the left foot starts mid-swing)
        assert len(spans) == 6 + (spans[0][0] == 0.0) and (side == "left") == (spans[0][0] > 0)
        assert all(0.0 <= a <= b <= report["duration_s"] for a, b in spans)
        assert all(b0 < a1 for (_, b0), (a1, _) in zip(spans, spans[1:], strict=False))
    assert main(["inspect", str(clip)]) == 0
    text = capsys.readouterr().out
    assert "steps left 6, right 6" in text and "support     double" in text


@pytest.mark.parametrize("clip", ["trackers/xsens_mvnx/test_mocap.mvnx"])
def test_inspect_unmeasured_feet(clip):
    d = describe(retarget.load_motion(require(DATA / clip)))
    assert d["gait"]["feet_measured_fraction"] == {"left": 0.0, "right": 0.0}
    assert "not measured" in format_description(d)
