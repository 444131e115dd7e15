"""retarget.physics.cli: ``retarget simulate`` arguments, output and exit codes (0 up, 1 fell,
2 usage error)."""

import argparse
import json

import pytest

from ik.robot import load_robot
from retarget.physics import cli, synthetic


@pytest.fixture(scope="module")
def trajectories(tmp_path_factory):
    talos = load_robot("talos")
    folder = tmp_path_factory.mktemp("traj")
    standing = synthetic.standing(talos, seconds=1.0).save(folder / "standing.npz")
    leaning = synthetic.leaning(talos, com_shift=0.3, ramp=1.5, hold=0.5).save(folder / "leaning.csv")
    return standing, leaning


def test_standing_passes_with_json_output(trajectories, capsys):
    code = cli.main([str(trajectories[0]), "--json", "--hold", "0.2"])
    report = json.loads(capsys.readouterr().out)
    assert code == 0
    assert report["passed"] is True and report["fell"] is False
    assert report["robot"] == "talos" and report["hold_s"] == 0.2
    assert report["slip_mm"] < 0.5


def test_falling_trajectory_exits_1_and_says_when(trajectories, capsys):
    code = cli.main([str(trajectories[1])])
    out = capsys.readouterr().out
    assert code == 1
    assert out.startswith("physics     FAILED: fell at t = ")
    assert "foot slip" in out and "CoP" in out and "tracking" in out and "torque" in out


def test_usage_errors_are_one_line_and_exit_2(tmp_path, trajectories, capsys):
    assert cli.main([str(tmp_path / "missing.npz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "missing.npz" in err and "no such file" in err
    assert cli.main([str(trajectories[0]), "--robot", "g1"]) == 2
    assert "lacks joints" in capsys.readouterr().err
    assert cli.main([str(trajectories[0]), "--mjcf", str(tmp_path / "none.xml")]) == 2


def test_add_arguments_and_run_wire_into_a_subcommand(trajectories, capsys):
    parser = argparse.ArgumentParser(prog="retarget")
    sub = parser.add_subparsers(dest="command")
    cli.add_arguments(sub.add_parser("simulate"))
    args = parser.parse_args(["simulate", str(trajectories[0]), "--robot", "talos", "--settle", "0.2",
                              "--hold", "0.2", "--effort-from",
                              "example-robot-data:talos_data/robots/talos_full_v2.urdf"])
    assert cli.run(args) == 0
    assert "PASSED: stayed up" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        parser.parse_args(["simulate", str(trajectories[0]), "--slip-limit", "-1"])
