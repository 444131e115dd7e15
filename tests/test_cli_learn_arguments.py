"""retarget.cli.learn_arguments: the learning commands' arguments, without importing the learning stage."""

import argparse
import subprocess
import sys

from retarget.cli.learn_arguments import add_dmp_arguments, add_reach_arguments, add_sweep_arguments


def test_the_three_commands_parse():
    p = argparse.ArgumentParser()
    add_dmp_arguments(p)
    assert p.parse_args(["t.npz", "--basis", "12"]).basis == 12
    p = argparse.ArgumentParser()
    add_reach_arguments(p)
    args = p.parse_args(["d.npz", "--goal-offset", "0.05", "0", "0", "-o", "out"])
    assert args.goal_offset == [0.05, 0.0, 0.0] and args.updates == 150
    p = argparse.ArgumentParser()
    add_sweep_arguments(p)
    args = p.parse_args(["d.npz", "--goal", "0", "0", "1", "--w-stab", "0:60:5", "-o", "o"])
    assert args.w_stab == "0:60:5"


def test_the_command_line_starts_without_the_learning_stage():
    code = "import sys, retarget.cli.main; print('retarget.learn' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
