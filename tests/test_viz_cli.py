"""retarget.viz.cli: `retarget preview` and `retarget report` as the command line runs them; bad input
exits 2 with one line."""

from __future__ import annotations

import numpy as np
import pytest

from retarget.errors import InputError
from tests.conftest import REPO

SAMPLE = REPO / "data" / "samples" / "reach.bvh"


@pytest.fixture(scope="module")
def sample_npz(tmp_path_factory):
    """The bundled sample converted for TALOS and saved (no shared data needed)."""
    import retarget

    path = tmp_path_factory.mktemp("cli") / "reach_talos.npz"
    retarget.convert(retarget.load_motion(SAMPLE), "talos").save(path)
    return path


def _run(argv):
    from retarget.viz.cli import build_parser

    args = build_parser().parse_args([str(a) for a in argv])
    return args.run(args)


def _one_line_error(capsys, code, needle):
    out = capsys.readouterr()
    assert code == 2
    lines = [line for line in out.err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("retarget: error: "), out.err
    assert needle in lines[0], lines[0]


def test_report_command_without_source(sample_npz, tmp_path, capsys):
    out = tmp_path / "report"
    assert _run(["report", sample_npz, "-o", out, "-q"]) == 0
    printed = capsys.readouterr().out
    assert "wrote" in printed and "ZMP" in printed
    assert (out / "summary.json").is_file() and (out / "zmp.png").is_file()
    assert not (out / "fidelity.png").exists()  # no capture, no fidelity


def test_preview_html_command(sample_npz, tmp_path, capsys):
    from retarget.viz.viewer import scene_commands

    out = tmp_path / "reach.html"
    assert _run(["preview", sample_npz, "--source", SAMPLE, "--html", out, "--loop", "-q"]) == 0
    printed = capsys.readouterr().out
    assert f"wrote       {out}" in printed and "with the person" in printed
    commands = scene_commands(out.read_text())
    anim = next(c for c in commands if c["type"] == "set_animation")
    assert anim["options"]["repetitions"] == float("inf")
    assert any(c["path"].startswith("/meshcat/retarget/human/") for c in commands
               if c["type"] == "set_object")


def test_missing_and_foreign_files(sample_npz, tmp_path, capsys):
    missing = tmp_path / "nothere.npz"
    _one_line_error(capsys, _run(["report", missing, "-o", tmp_path / "r", "-q"]), str(missing))
    _one_line_error(capsys, _run(["preview", missing, "--html", tmp_path / "x.html", "-q"]), "no such file")
    foreign = tmp_path / "other.npz"
    np.savez(foreign, a=np.zeros(3))
    _one_line_error(capsys, _run(["report", foreign, "-q"]), "not a trajectory file")
    _one_line_error(capsys, _run(["preview", foreign, "--no-browser", "-q"]), "not a trajectory file")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"PK\x03\x04 truncated")
    _one_line_error(capsys, _run(["report", garbage, "-q"]), str(garbage))
    assert not (tmp_path / "x.html").exists() and not (tmp_path / "r").exists()


def test_wrong_source_robot_and_output(sample_npz, tmp_path, capsys):
    wrong = tmp_path / "wrong.bvh"
    wrong.write_text("HIERARCHY\nROOT Hips\n{\n")
    _one_line_error(capsys, _run(["report", sample_npz, "--source", wrong, "-q"]), str(wrong))
    blocker = tmp_path / "taken"
    blocker.write_text("a file, not a folder")
    _one_line_error(capsys, _run(["report", sample_npz, "-o", blocker, "-q"]), "not a folder")
    _one_line_error(capsys, _run(["preview", sample_npz, "--html", tmp_path, "-q"]), str(tmp_path))
    _one_line_error(capsys, _run(["preview", sample_npz, "--urdf", "x.urdf", "--html", tmp_path / "y.html"]),
                    "--urdf needs --profile")


def test_library_raises_the_projects_input_error(sample_npz, tmp_path):
    import retarget.viz
    from retarget.trajectory import load_trajectory

    with pytest.raises(InputError, match="no such file"):
        load_trajectory(tmp_path / "absent.npz")
    traj = load_trajectory(sample_npz)
    with pytest.raises(InputError, match="do not match robot g1"):
        retarget.viz.write_report(traj, tmp_path / "g1", robot="g1")
    with pytest.raises(InputError, match="do not match robot g1"):
        retarget.viz.preview(traj, html=tmp_path / "g1.html", robot="g1")


def test_help_texts():
    from retarget.viz.cli import COMMANDS, build_parser

    for name in COMMANDS:
        with pytest.raises(SystemExit) as exc:
            build_parser().parse_args([name, "--help"])
        assert exc.value.code == 0


def test_live_preview_serves_until_ctrl_c(sample_npz):
    """The live viewer as a user runs it: URL printed, page served, Ctrl-C stops it cleanly (exit 0)."""
    import signal
    import subprocess
    import sys
    import urllib.request

    proc = subprocess.Popen([sys.executable, "-m", "retarget.viz.cli", "preview", str(sample_npz),
                             "--no-browser", "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO)
    try:
        first = proc.stdout.readline().strip()
        assert first.startswith("meshcat viewer: http://127.0.0.1:"), first + proc.stderr.read()
        assert "Ctrl-C" in proc.stdout.readline()
        with urllib.request.urlopen(first.split()[-1], timeout=10) as page:
            assert page.status == 200 and b"meshcat" in page.read().lower()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
