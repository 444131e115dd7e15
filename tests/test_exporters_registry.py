"""retarget.exporters.registry: the format names, unknown formats, dispatch, atomic writing."""

import dataclasses

import numpy as np
import pytest

import retarget.exporters
from retarget.errors import InputError, OptionError
from retarget.exporters.registry import Format, export, export_file, format_names, get_format, register
from tests.test_exporters_bodies import smooth_trajectory


@pytest.fixture(scope="module")
def traj():
    return smooth_trajectory("g1", n=5, fps=50.0)


def test_builtin_formats():
    assert format_names()[:4] == ["csv", "isaaclab-amp", "beyondmimic", "gmr"]
    assert {get_format(n).suffix for n in format_names()[:4]} == {".csv", ".npz", ".pkl"}
    assert not get_format("csv").uses_model and get_format("gmr").uses_model
    assert retarget.exporters.export is export


def test_unknown_format_is_an_option_error_listing_the_choices(traj, tmp_path):
    with pytest.raises(OptionError, match=r"unknown export format 'mujoco'; choose one of: csv, "
                                          r"isaaclab-amp, beyondmimic, gmr"):
        export(traj, tmp_path / "x", "mujoco")
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("name", ["csv", "isaaclab-amp", "beyondmimic", "gmr"])
def test_every_format_writes_and_reports(traj, tmp_path, name):
    result = export(traj, tmp_path / f"out{get_format(name).suffix}", name)
    assert result.path.is_file() and result.path.stat().st_size > 0
    assert ((result.format, result.robot, result.frames, result.fps, result.joints)
            == (name, "g1", 5, 50.0, 29))


def test_failed_export_leaves_no_file_and_keeps_an_old_one(traj, tmp_path):
    out = tmp_path / "out.npz"
    bad = traj.joint_positions.copy()
    bad[4, 0] = np.inf
    with pytest.raises(InputError, match="frame 4"):
        export(dataclasses.replace(traj, joint_positions=bad), out, "isaaclab-amp")
    assert list(tmp_path.iterdir()) == []
    out.write_bytes(b"old")
    with pytest.raises(InputError, match="lacks 32 joints of talos"):
        export(traj, out, "gmr", robot="talos")
    assert out.read_bytes() == b"old" and list(tmp_path.iterdir()) == [out]


def test_a_registered_format_is_a_choice(traj, tmp_path):
    fmt = Format(name="joint-count", suffix=".txt", summary="number of joints", uses_model=False,
                 encode=lambda t, model: f"{len(t.joint_names)}\n".encode())
    register(fmt)
    try:
        assert "joint-count" in format_names()
        assert export(traj, tmp_path / "n.txt", "joint-count").path.read_text() == "29\n"
    finally:
        from retarget.exporters import registry

        registry._REGISTRY.pop("joint-count")


def test_export_file_reads_the_trajectory_and_protects_it(traj, tmp_path):
    src = traj.save(tmp_path / "t.npz")
    result = export_file(src, tmp_path / "t.pkl", "gmr")
    assert result.path.is_file()
    before = src.read_bytes()
    with pytest.raises(OptionError, match="is the input trajectory"):
        export_file(src, tmp_path / "." / "t.npz", "isaaclab-amp")
    assert src.read_bytes() == before
    with pytest.raises(InputError, match="no such file"):
        export_file(tmp_path / "missing.npz", tmp_path / "m.csv", "csv")
    with pytest.raises(OptionError):  # the format is checked before the file is read
        export_file(tmp_path / "missing.npz", tmp_path / "m.csv", "nope")
