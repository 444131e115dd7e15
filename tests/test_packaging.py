"""Packaging: the README's quick start and .ci/run agree; the wheel carries its data."""

import re
import subprocess
import sys
import zipfile

from tests.conftest import REPO


def readme_commands():
    text = (REPO / "README.md").read_text()
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.*?)\n```", quick, flags=re.S)


def test_quick_start_has_exactly_two_commands_and_ci_runs_the_second():
    commands = readme_commands()
    assert len(commands) == 2 and all("\n" not in c for c in commands)
    ci = (REPO / ".ci" / "run").read_text().strip().splitlines()
    assert ci[-1] == commands[1]
    assert "retarget convert data/samples/reach.bvh" in commands[0]


def test_wheel_carries_profiles_and_sample(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                    str(tmp_path), str(REPO)], check=True, capture_output=True, timeout=600)
    wheel = next(tmp_path.glob("humanoid_retarget-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    for needed in ("data/robots/talos.yaml", "data/robots/g1.yaml", "data/samples/reach.bvh", "retarget/cli.py",
                   "ik/robot.py", "stabiliser/zmp.py"):
        assert needed in names, needed
    # installed from the wheel, the package finds its own profiles (not the checkout's)
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    code = "from ik.models import bundled_profile; print(bundled_profile('g1'))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                         env={"PYTHONPATH": str(target), "PATH": ""}, check=True).stdout
    assert out.strip().startswith(str(target))
