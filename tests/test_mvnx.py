"""Xsens MVNX reader (retarget.readers.mvnx)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from retarget.errors import InputError
from retarget.readers.mvnx import load_mvnx, parse_mvnx

PATH = Path(__file__).resolve().parents[2] / "shared" / "data" / "trackers" / "xsens_mvnx" / "test_mocap.mvnx"
LABELS = [
    "Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head", "RightShoulder", "RightUpperArm", "RightForeArm",
    "RightHand", "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand", "RightUpperLeg", "RightLowerLeg",
    "RightFoot", "RightToe", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe",
]


def real() -> Path:
    if not PATH.exists():
        pytest.skip(f"real test data not found: {PATH}")
    return PATH


def test_real_file():
    m = load_mvnx(real())
    info = m.info
    assert m.n_frames == 112 and m.fps == 60.0
    assert info["skipped_frames"] == {"identity": 1, "tpose": 1, "tpose-isb": 1}
    assert (info["convention"], info["variant"]) == ("xsens", "mvnx")
    assert info["mapping"]["chest"] == "T8" and info["mapping"]["left_clavicle"] == "LeftShoulder"
    assert info["unit"] == "m" and info["up_axis"] == "z" and not info["up_guessed"]
    assert info["configuration"] == "UpperBody"
    assert 1.4 <= info["height_m"] <= 2.1 and info["head_top_from"] == "head top"
    assert info["chirality_ok"] is True
    # UpperBody: the legs are Xsens's default pose, not measured
    assert not m.valid[:, m.index("left_shank")].any() and m.valid[:, m.index("chest")].all()
    left = m.position("left_thigh")[0] - m.position("right_thigh")[0]
    assert left[1] > 0.1 and abs(left[0]) < 1e-9
    for seg, child in (("left_upper_arm", "left_forearm"), ("right_forearm", "right_hand"),
                       ("chest", "neck")):
        d = np.linalg.norm(m.position(seg) - m.position(child), axis=1)
        assert d.std() < 1e-3


def test_quaternions_are_converted_to_scalar_last():
    data = parse_mvnx(real())
    text = real().read_text()
    frame = re.search(r'<frame[^>]*index="0"[^>]*type="normal">\s*<orientation>([^<]*)</orientation>', text)
    wxyz = np.array(frame.group(1).split(), dtype=float).reshape(-1, 4)
    assert np.array_equal(data["orientations"][0], wxyz[:, [1, 2, 3, 0]])
    m = load_mvnx(real())
    # the loaded pelvis orientation is the file's, turned about z by the heading correction
    yaw = Rotation.from_euler("z", -m.info["heading_deg"], degrees=True)
    expected = yaw * Rotation.from_quat(wxyz[0, [1, 2, 3, 0]])
    assert (m.rotation("pelvis")[0] * expected.inv()).magnitude() < 1e-4  # info rounds the heading


def synthetic(frames: list[dict] | None = None, frame_rate: str = "60", sensors: bool = True) -> str:
    """A small MVNX v4 document with all 23 segments standing still."""
    z = {"Pelvis": 0.95, "L5": 1.05, "L3": 1.15, "T12": 1.25, "T8": 1.35, "Neck": 1.50, "Head": 1.60}
    pos = []
    for label in LABELS:
        side = 0.15 if label.startswith("Left") else -0.15 if label.startswith("Right") else 0.0
        height = z.get(label, {"Shoulder": 1.45, "UpperArm": 1.45, "ForeArm": 1.15, "Hand": 0.9,
                               "UpperLeg": 0.95, "LowerLeg": 0.5, "Foot": 0.08, "Toe": 0.02}
                               .get(label.replace("Left", "").replace("Right", ""), 1.0))
        forward = 0.12 if label.endswith("Toe") else 0.0
        pos += [forward, side, height]
    ori = [1.0, 0.0, 0.0, 0.0] * len(LABELS)
    if frames is None:
        frames = [{"index": k, "type": "normal"} for k in range(5)]
    body = []
    for f in frames:
        p = f.get("position", " ".join(map(str, pos)))
        o = f.get("orientation", " ".join(map(str, ori)))
        index = f' index="{f["index"]}"' if "index" in f else ""
        body.append(f'<frame time="0"{index} type="{f["type"]}"><orientation>{o}</orientation>'
                    f"<position>{p}</position></frame>")
    segs = "".join(
        f'<segment label="{lab}" id="{i + 1}"><points><point label="p"><pos_b>0 0 0</pos_b></point>'
        + ('<point label="pTopOfHead"><pos_b>0 0 0.17</pos_b></point>' if lab == "Head" else "")
        + "</points></segment>" for i, lab in enumerate(LABELS))
    sens = "<sensors>" + "".join(f'<sensor label="{s}"/>'
                                 for s in ("Pelvis", "T8", "LeftUpperLeg", "RightFoot")) + "</sensors>"
    return ('<?xml version="1.0" encoding="UTF-8"?>\n'
            '<mvnx xmlns="http://www.xsens.com/mvn/mvnx" version="4">\n'
            f'<subject label="s" frameRate="{frame_rate}" segmentCount="23" configuration="FullBody">\n'
            f"<segments>{segs}</segments>{sens if sensors else ''}\n<frames>\n" + "\n".join(body)
            + "\n</frames></subject></mvnx>\n")


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.mvnx"
    path.write_text(text)
    return path


def test_synthetic_file(tmp_path):
    frames = [{"type": "identity"}, {"type": "tpose"}] + [{"index": k, "type": "normal"} for k in range(4)]
    m = load_mvnx(_write(tmp_path, synthetic(frames)))
    assert m.n_frames == 4 and m.info["skipped_frames"] == {"identity": 1, "tpose": 1}
    assert m.valid.all()  # sensors on both legs
    assert m.position("head")[0, 2] == pytest.approx(1.58)  # ground = the toes at 0.02
    assert m.info["head_top_m"] == pytest.approx(1.75)


@pytest.mark.parametrize("change, match", [
    ({"position": "1 2 3"}, "frame 1: position has 3 values, expected 69"),
    ({"orientation": "1 0 0 0"}, "frame 1: orientation has 4 values, expected 92"),
    ({"position": " ".join(["0.5"] * 68 + ["nan"])}, "frame 1: position has a non-finite value"),
    ({"position": " ".join(["0.5"] * 68 + ["zz"])}, "frame 1: position: 'zz' is not a number"),
])
def test_bad_frames(tmp_path, change, match):
    frames = [{"index": 0, "type": "normal"}, {"index": 1, "type": "normal", **change}]
    path = _write(tmp_path, synthetic(frames))
    with pytest.raises(InputError, match=match) as exc:
        load_mvnx(path)
    assert str(path) in str(exc.value) and "\n" not in str(exc.value)


def test_bad_files(tmp_path):
    text = synthetic()
    with pytest.raises(InputError, match=r"line \d+: malformed XML"):
        load_mvnx(_write(tmp_path, text[: len(text) // 2]))
    with pytest.raises(InputError, match="no frames of type 'normal'"):
        load_mvnx(_write(tmp_path, synthetic([{"type": "tpose"}])))
    with pytest.raises(InputError, match="frameRate 'fast' is not a positive number on <subject>; pass fps"):
        load_mvnx(_write(tmp_path, synthetic(frame_rate="fast")))
    assert load_mvnx(_write(tmp_path, synthetic(frame_rate="fast")), fps=30).fps == 30
    with pytest.raises(InputError, match="no segments"):
        load_mvnx(_write(tmp_path, '<?xml version="1.0"?><mvnx version="4"><subject frameRate="60"/></mvnx>'))
    with pytest.raises(InputError, match="cannot read"):
        load_mvnx(tmp_path / "missing.mvnx")
