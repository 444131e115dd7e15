"""retarget.exporters.cli (``retarget export``): end to end on converted clips, and one-line errors,
exit code 2."""

import argparse
import csv
import io
import pickle
import zipfile

import numpy as np
import pytest

from retarget.exporters import cli
from tests.conftest import DATA, REPO, converted, require

SAMPLE = REPO / "data" / "samples" / "reach.bvh"
FORMATS = ["csv", "isaaclab-amp", "beyondmimic", "gmr"]


@pytest.fixture(scope="module")
def talos_npz(tmp_path_factory):
    """The bundled sample converted for TALOS (default options), saved as NPZ."""
    return converted(SAMPLE, "talos")[1].save(tmp_path_factory.mktemp("cli") / "reach_talos.npz")


def read_back(path, fmt):
    """(base position, base quaternion x,y,z,w, joint positions) from an exported file, as its consumer
    reads it."""
    if fmt == "csv":
        lines = list(csv.reader(io.StringIO(path.read_text())))
        joints = [i for i, name in enumerate(lines[0])
                  if i >= 8 and not name.endswith(("_torque", "_contact"))]
        rows = np.array(lines[1:], dtype=float)
        return rows[:, 1:4], rows[:, 4:8], rows[:, joints]
    if fmt == "beyondmimic":
        rows = np.loadtxt(path, delimiter=",")
        return rows[:, :3], rows[:, 3:7], rows[:, 7:]
    if fmt == "gmr":
        with open(path, "rb") as f:
            d = pickle.load(f)
        return d["root_pos"], d["root_rot"], d["dof_pos"]
    with np.load(path) as z:  # isaaclab-amp: the root link's pose is the base pose
        return z["body_positions"][:, 0], z["body_rotations"][:, 0][:, [1, 2, 3, 0]], z["dof_positions"]


def check_round_trip(traj, path, fmt):
    base, quat, joints = read_back(path, fmt)
    assert np.allclose(base, traj.base_position, atol=1e-9)
    assert np.allclose(np.abs(np.sum(quat * traj.base_orientation, axis=1)), 1.0, atol=1e-9)
    assert np.allclose(joints, traj.joint_positions, atol=1e-9)


def test_parser_lists_the_formats(capsys):
    parser = argparse.ArgumentParser(prog="retarget export")
    cli.add_arguments(parser)
    with pytest.raises(SystemExit):
        parser.parse_args(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "one of: csv, isaaclab-amp, beyondmimic, gmr" in text
    args = parser.parse_args(["t.npz", "--format", "gmr", "-o", "x.pkl", "--robot", "g1"])
    assert ((args.trajectory, args.format, args.output, args.robot, args.urdf)
            == ("t.npz", "gmr", "x.pkl", "g1", None))


@pytest.mark.parametrize("fmt", FORMATS)
def test_export_talos_sample(talos_npz, tmp_path, fmt, capsys):
    out = tmp_path / f"out_{fmt}"
    assert cli.main([str(talos_npz), "--format", fmt, "-o", str(out)]) == 0
    stdout = capsys.readouterr().out
    assert f"wrote       {out}" in stdout and "talos (32 joints)" in stdout and "225 at 30 fps" in stdout
    check_round_trip(converted(SAMPLE, "talos")[1], out, fmt)


def test_default_output_name_and_quiet(talos_npz, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main([str(talos_npz), "-f", "gmr", "-q"]) == 0
    assert capsys.readouterr().out == ""
    assert (tmp_path / "reach_talos_gmr.pkl").is_file()


def test_urdf_option_and_csv_trajectory(tmp_path, capsys):
    traj = converted(SAMPLE, "g1", stabilise=False)[1]
    src = traj.save(tmp_path / "reach_g1.csv")
    from retarget.exporters.model import resolve_model

    urdf = resolve_model(traj).urdf
    out = tmp_path / "reach.npz"
    assert cli.main([str(src), "-f", "isaaclab-amp", "-o", str(out), "--urdf", str(urdf)]) == 0
    assert "g1_29dof_rev_1_0 (29 joints)" in capsys.readouterr().out
    check_round_trip(traj, out, "isaaclab-amp")


@pytest.mark.parametrize("clip, robot", [("mocap/bandai/dataset-2_wave-right-hand_normal_001.bvh", "talos"),
                                         ("trackers/kinect_v2/Ges01_wavehand.csv", "g1")])
def test_export_real_clips(clip, robot, tmp_path, capsys):
    traj = converted(require(DATA / clip), robot)[1]
    src = traj.save(tmp_path / "clip.npz")
    for fmt in FORMATS:
        out = tmp_path / f"clip_{fmt}"
        assert cli.main([str(src), "-f", fmt, "-o", str(out), "-q"]) == 0
        check_round_trip(traj, out, fmt)
    assert cli.main([str(src), "-f", "beyondmimic", "-o", str(tmp_path / "bm.csv")]) == 0
    assert f"--input_fps {traj.fps:g}" in capsys.readouterr().out


def _bad_inputs(tmp_path, talos_npz):
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"PK\x03\x04 this is not a zip archive")
    no_keys = tmp_path / "no_keys.npz"
    np.savez(no_keys, fps=30.0)
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(talos_npz.read_bytes()[:2000])
    return [
        ([str(tmp_path / "missing.npz"), "-f", "csv"], "missing.npz: no such file"),
        ([str(garbage), "-f", "gmr"], "garbage.npz: cannot read trajectory"),
        ([str(truncated), "-f", "isaaclab-amp"], "truncated.npz: cannot read trajectory"),
        ([str(no_keys), "-f", "beyondmimic"], "no_keys.npz: not a trajectory file"),
        ([str(talos_npz), "-f", "mujoco"],
         "unknown export format 'mujoco'; choose one of: csv, isaaclab-amp"),
        ([str(talos_npz), "-f", "gmr", "--robot", "atlas"], "unknown robot 'atlas'"),
        ([str(talos_npz), "-f", "gmr", "--robot", "g1"], "trajectory of robot 'talos' lacks 29 joints of g1"),
        ([str(talos_npz), "-f", "csv", "-o", str(talos_npz)], "is the input trajectory"),
        ([str(talos_npz), "-f", "csv", "-o", str(talos_npz / "x.csv")], "cannot write"),
    ]


def test_bad_input_is_one_line_and_exit_code_2(tmp_path, talos_npz, capsys):
    assert zipfile.is_zipfile(talos_npz)
    before = talos_npz.read_bytes()
    for argv, needle in _bad_inputs(tmp_path, talos_npz):
        out = tmp_path / "out.bin"
        code = cli.main([*argv, "-o", str(out)] if "-o" not in argv else argv)
        captured = capsys.readouterr()
        lines = [line for line in captured.err.splitlines() if line.strip()]
        assert code == 2, argv
        assert len(lines) == 1 and lines[0].startswith("retarget: error: ") and needle in lines[0], (
            argv, lines)
        assert captured.out == "" and not out.exists(), argv
    assert talos_npz.read_bytes() == before


def test_run_takes_the_parsed_namespace(talos_npz, tmp_path, capsys):
    """``run(args)`` is what the lead's ``retarget export`` calls after its own parser."""
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers(dest="command")
    cli.add_arguments(sub.add_parser("export", help=cli.HELP, description=cli.DESCRIPTION))
    args = parser.parse_args(["export", str(talos_npz), "-f", "nope"])
    assert cli.run(args) == 2
    assert capsys.readouterr().err.count("\n") == 1


@pytest.mark.parametrize("fmt", ["isaaclab-amp", "beyondmimic", "gmr"])
def test_formats_without_a_contact_field_ignore_the_contacts(tmp_path, fmt):
    """BeyondMimic, GMR and Isaac Lab AMP have no place for foot contacts: the file is the same with and
    without them (the CSV, which carries them, is tested in test_exporters_plain_csv)."""
    import dataclasses

    from retarget.exporters import export

    traj = converted(SAMPLE, "g1", stabilise=False)[1]
    assert traj.contacts is not None
    bare = dataclasses.replace(traj, contacts=None, human_contacts=None, footsteps=None)
    a = export(traj, tmp_path / f"a.{fmt}", fmt).path
    b = export(bare, tmp_path / f"b.{fmt}", fmt).path
    if fmt == "isaaclab-amp":  # zip entries carry a time stamp: compare the arrays
        with np.load(a) as za, np.load(b) as zb:
            assert za.files == zb.files
            for k in za.files:
                np.testing.assert_array_equal(za[k], zb[k])
    else:
        assert a.read_bytes() == b.read_bytes()
