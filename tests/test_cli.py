"""retarget.cli: the commands, exit codes, one-line errors, no partial output."""

import json
import subprocess
import sys

import numpy as np
import pytest

from retarget.cli.main import main
from tests.conftest import DATA, REPO, real_clips

SAMPLE = REPO / "data" / "samples" / "reach.bvh"


def run(*args, cwd=None):
    """The installed console entry point, as a user runs it (a fresh process)."""
    proc = subprocess.run([sys.executable, "-m", "retarget.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=600)
    return proc.returncode, proc.stdout, proc.stderr


def test_help_everywhere(capsys):
    for argv in (["--help"], ["inspect", "--help"], ["convert", "--help"], ["robots", "--help"]):
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0
    assert "convert" in capsys.readouterr().out


@pytest.mark.parametrize("clip", real_clips(), ids=lambda p: p.name)
def test_inspect_every_real_file(clip, capsys):
    assert main(["inspect", str(clip), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["frames"] > 0 and report["fps"] > 0
    assert isinstance(report["feet"]["planted"], bool)


def test_convert_sample_end_to_end(tmp_path):
    out = tmp_path / "reach_talos.npz"
    code, stdout, stderr = run("convert", SAMPLE, "--robot", "talos", "-o", out, "-q")
    assert code == 0, stderr
    assert out.is_file()
    assert "ZMP" in stdout and "fidelity" in stdout
    from retarget.trajectory import load_trajectory

    traj = load_trajectory(out)
    assert traj.robot == "talos" and traj.metadata["summary"]["zmp_inside_all_frames"]


def test_convert_csv_and_json(tmp_path, capsys):
    out = tmp_path / "reach.csv"
    assert main(["convert", str(SAMPLE), "--robot", "g1", "-o", str(out), "--json", "-q",
                 "--no-stabilise"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["output"] == str(out) and out.read_text().startswith("# fps")


def _assert_one_line_error(code, stdout, stderr, needle):
    assert code == 2
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr and needle in lines[0]


@pytest.mark.parametrize("content, where", [
    ("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n"
     " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
     "bad.bvh"),
    ("not a capture file at all\n", "bad.bvh"),
])
def test_bad_input_one_line_exit_2_no_output(tmp_path, content, where):
    bad = tmp_path / where
    bad.write_text(content)
    out = tmp_path / "out.npz"
    code, stdout, stderr = run("convert", bad, "-o", out)
    _assert_one_line_error(code, stdout, stderr, str(bad))
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [bad]


def test_truncated_real_file(tmp_path):
    src = DATA / "mocap/bandai/dataset-2_wave-right-hand_normal_001.bvh"
    if not src.exists():
        pytest.skip(f"test data not found: {src}")
    text = src.read_text()
    bad = tmp_path / "cut.bvh"
    bad.write_text(text[: len(text) // 2])
    code, stdout, stderr = run("inspect", bad)
    _assert_one_line_error(code, stdout, stderr, "cut.bvh")


def test_nan_in_bvh(tmp_path):
    lines = SAMPLE.read_text().splitlines()
    motion_at = lines.index("MOTION")
    values = lines[motion_at + 5].split()
    values[7] = "nan"
    lines[motion_at + 5] = " ".join(values)
    bad = tmp_path / "nan.bvh"
    bad.write_text("\n".join(lines) + "\n")
    code, stdout, stderr = run("convert", bad, "-o", tmp_path / "o.npz")
    _assert_one_line_error(code, stdout, stderr, "nan.bvh")


@pytest.mark.parametrize("args, needle", [
    (["convert", str(SAMPLE), "--robot", "asimo"], "unknown robot"),
    (["convert", str(SAMPLE), "--velocity-factor", "2"], "velocity-factor"),
    (["convert", str(SAMPLE), "--urdf", "x.urdf"], "--profile"),
    (["inspect", "/no/such/file.bvh"], "file.bvh"),
])
def test_impossible_options(args, needle, tmp_path):
    code, stdout, stderr = run(*args, cwd=tmp_path)
    _assert_one_line_error(code, stdout, stderr, needle)


def test_argparse_errors_exit_2(tmp_path):
    code, _, stderr = run("convert", SAMPLE, "--solver", "magic", cwd=tmp_path)
    assert code == 2 and "Traceback" not in stderr
    code, _, stderr = run("convert", SAMPLE, "--lead-in", "-3", cwd=tmp_path)
    assert code == 2 and "Traceback" not in stderr


def test_robots_lists_bundled(capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "talos: 32" in out and "g1: 29" in out


def test_sample_clip_is_made_by_the_project(tmp_path):
    """The bundled sample is exactly what examples/make_sample.py writes."""
    out = tmp_path / "reach.bvh"
    subprocess.run([sys.executable, str(REPO / "examples" / "make_sample.py"), str(out)], check=True,
                   capture_output=True)
    made, bundled = out.read_text().split("MOTION"), SAMPLE.read_text().split("MOTION")
    assert made[0] == bundled[0]                                     # the hierarchy, character for character
    # the frames to the last printed digit: the BLAS a machine has can turn a -0 into 4e-19
    values = [np.array(part.split("Frame Time:")[1].split(), dtype=float) for part in (made[1], bundled[1])]
    assert np.allclose(values[0], values[1], rtol=1e-6, atol=1e-12)


def test_batch_conversion_reports_failures_and_continues(tmp_path):
    clips = tmp_path / "clips"
    clips.mkdir()
    (clips / "good.bvh").write_text(SAMPLE.read_text())
    (clips / "broken.bvh").write_text("HIERARCHY\nROOT Hips\n{\n")
    out = tmp_path / "out"
    code, stdout, stderr = run("convert", clips, "-o", out, "--jobs", "2", "--robot", "g1", "-q")
    assert code == 1, stderr
    assert (out / "good_g1.npz").is_file() and not (out / "broken_g1.npz").exists()
    assert "| good.bvh |" in stdout and "FAILED" in stdout and "broken.bvh" in stdout
    assert "1 converted, 1 failed" in stdout


def test_bench_names_a_bad_short_clip_before_timing_anything(tmp_path, capsys):
    assert main(["bench", "--short", str(tmp_path / "missing.bvh"), "--no-scaling", "--no-stream"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "missing.bvh" in err[0]
