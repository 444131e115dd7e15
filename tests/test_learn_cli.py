"""The learning commands end to end on a real demonstration: dmp, learn reach, learn sweep."""

from __future__ import annotations

import json

import numpy as np
import pytest

from retarget.errors import OptionError
from retarget.learn.cli import COMMANDS, main
from retarget.learn.dmp import load_dmp
from retarget.learn.sweep import parse_values
from tests.conftest import DATA, converted, require

RAISE = DATA / "mocap/bandai/dataset-2_raise-up-right-hand_normal_001.bvh"


@pytest.fixture(scope="module")
def demo_file(tmp_path_factory):
    _, traj = converted(require(RAISE), "talos")
    return traj.save(tmp_path_factory.mktemp("demo") / "raise_talos.npz")


def test_commands_are_listed():
    assert set(COMMANDS) == {"dmp", "learn reach", "learn sweep"}


def test_dmp_command(demo_file, tmp_path, capsys):
    out = tmp_path / "dmp.json"
    assert main(["dmp", str(demo_file), "--joints", "upper-body", "-o", str(out), "--json"]) == 0
    figures = json.loads(capsys.readouterr().out)
    assert figures["parameters"] == 378 and figures["joints"] == 18
    assert figures["reproduction_rms_rad"] < 0.02
    dmp = load_dmp(out)
    assert dmp.n_parameters == 378 and dmp.formulation.name == "ijspeert2013"
    assert main(["dmp", str(demo_file), "--joints", "arms", "--formulation", "kulvicius2012", "-o",
                 str(tmp_path / "v.json")]) == 0
    assert load_dmp(tmp_path / "v.json").n_parameters == 14 * 21
    assert main(["dmp", str(demo_file), "--joints", "fins", "-o", str(tmp_path / "x.json")]) == 2
    assert "unknown joint set" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()


def test_learn_reach_command(demo_file, tmp_path, capsys):
    import retarget

    out = tmp_path / "reach"
    code = main(["learn", "reach", str(demo_file), "--effector", "right_hand", "--goal-offset", "0", "0",
                 "0.05", "--updates", "3", "--rollouts", "6", "--seed", "2", "--rate", "40", "-q",
                 "-o", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "position error" in text and "ZMP" in text
    traj = retarget.load_trajectory(out / "raise_talos_reach.npz")
    assert traj.robot == "talos" and traj.metadata["learning"]["seed"] == 2
    assert load_dmp(out / "raise_talos_reach_dmp.json").n_parameters == 378
    curve = json.loads((out / "learning_curve.json").read_text())
    assert curve["updates"] == 3 and len(curve["mean"]) == 4
    for png in ("learning.png", "motion.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    goal = traj.metadata["summary"]["goal_position"]
    code = main(["learn", "reach", str(demo_file), "--goal", *map(str, goal), "--updates", "0",
                 "--rate", "40", "-q", "-o", str(tmp_path / "zero")])
    assert code == 0
    assert main(["learn", "reach", str(demo_file), "--goal-offset", "0", "0", "0.05", "--weights", "stab=-1",
                 "-o", str(tmp_path / "bad")]) == 2
    assert "stab" in capsys.readouterr().err


def test_learn_sweep_command(demo_file, tmp_path, capsys):
    out = tmp_path / "sweep"
    code = main(["learn", "sweep", str(demo_file), "--goal-offset", "0", "0", "0.05", "--w-stab", "0,20",
                 "--updates", "2", "--rollouts", "4", "--rate", "30", "--tail", "2", "--jobs", "2",
                 "-o", str(out)])
    assert code == 0
    rows = json.loads((out / "sweep.json").read_text())["runs"]
    assert [r["weights"]["stab"] for r in rows] == [0.0, 20.0]
    assert all(np.isfinite(r["tail"]["cost"]) for r in rows)
    csv = (out / "sweep.csv").read_text().splitlines()
    assert csv[0].startswith("stab,seed,cost") and len(csv) == 3
    assert (out / "sweep_stab.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["learn", "sweep", str(demo_file), "--goal-offset", "0", "0", "0.05", "-o", str(out)]) == 2
    assert "weight range" in capsys.readouterr().err


def test_weight_ranges():
    assert parse_values("0:60:5") == [float(v) for v in range(0, 61, 5)]
    assert parse_values("0,0.5,1.5,5") == [0.0, 0.5, 1.5, 5.0]
    assert parse_values("20") == [20.0]
    for bad in ("5:0:1", "0:10:0", "a,b", "-1"):
        with pytest.raises(OptionError):
            parse_values(bad)
