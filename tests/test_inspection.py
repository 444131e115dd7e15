"""retarget.inspection and retarget.cli.summary: what `inspect` and `convert` print."""

import retarget
from retarget.cli.summary import format_summary
from retarget.inspection import describe, format_description
from tests.conftest import REPO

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
