"""UTF-8 text read whole or block by block (retarget.readers.textfile) and the BVH hierarchy
parser's corner cases (retarget.readers.bvh_parse)."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retarget.errors import InputError
from retarget.readers import textfile
from retarget.readers.bvh_parse import is_motion_line, parse_bvh, parse_hierarchy

PIECES = ["a", "é", "€", "\n", "\r", "\r\n", " ", "1.5", "\ufeff", "\x0b"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(parts=st.lists(st.sampled_from(PIECES), max_size=40), block=st.integers(1, 9), bom=st.booleans())
def test_lines_in_blocks_equal_splitlines(tmp_path, monkeypatch, parts, block, bom):
    text = "".join(parts)
    path = tmp_path / "t.txt"
    path.write_bytes(("\ufeff" if bom else "").encode() + text.encode())
    monkeypatch.setattr(textfile, "BLOCK", block)
    assert list(textfile.lines(path)) == textfile.read_text(path).splitlines()
    textfile.check_utf8(path)


@pytest.mark.parametrize("block", [1, 2, 5, 1 << 20])
@pytest.mark.parametrize("at", [0, 3, 9, 14])
def test_check_utf8_names_the_line_read_text_names(tmp_path, monkeypatch, block, at):
    data = "ab\nc€\nd\n\nefgh\n".encode()
    path = tmp_path / "bad.bvh"
    path.write_bytes(data[:at] + b"\xff" + data[at:])
    monkeypatch.setattr(textfile, "BLOCK", block)
    with pytest.raises(InputError) as whole:
        textfile.read_text(path)
    with pytest.raises(InputError) as blocks:
        textfile.check_utf8(path)
    assert str(blocks.value) == str(whole.value)


def test_hierarchy_names():
    lines = ["HIERARCHY", "ROOT Hips", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zposition",
             "JOINT Left Up Leg", "{", "OFFSET 1 0 0", "CHANNELS 1 zrotation", "End Site", "{",
             "OFFSET 0 -1 0", "}", "}", "JOINT Hips_End", "{", "OFFSET 0 1 0", "CHANNELS 0", "}", "}",
             "MOTION"]
    joints, motion_line = parse_hierarchy(lines)
    assert motion_line == len(lines) and is_motion_line(lines[-1]) and not is_motion_line("MOTIONS")
    assert [j.name for j in joints] == ["Hips", "Left Up Leg", "Left Up Leg_End", "Hips_End"]
    assert [j.parent for j in joints] == [-1, 0, 1, 0]
    assert joints[1].channels == ("Zrotation",) and joints[2].end_site and not joints[3].end_site
    with pytest.raises(InputError, match=r"line 15: duplicate joint name 'Hips'"):
        parse_hierarchy(lines[:14] + ["JOINT Hips"] + lines[15:])
    clip = parse_bvh("\n".join(lines + ["Frames: 2", "Frame Time: 0.5", "1 2 3 4", "5 6 7 8"]))
    assert clip.motion.shape == (2, 4) and clip.fps == 2.0
