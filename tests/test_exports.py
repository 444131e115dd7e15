"""ik and stabiliser: explicit exports, and one-way layers (stabiliser <- ik <- retarget)."""

import subprocess
import sys

import pytest

import ik
import stabiliser


@pytest.mark.parametrize("package", [ik, stabiliser])
def test_every_export_exists(package):
    assert len(package.__all__) == len(set(package.__all__))
    for name in package.__all__:
        assert getattr(package, name) is not None, name


@pytest.mark.parametrize(("package", "forbidden"),
                         [("stabiliser", ("ik", "retarget")), ("ik", ("retarget",))])
def test_a_layer_imports_nothing_above_it(package, forbidden):
    code = (f"import sys, {package}; "
            f"print(sorted({{m.split('.')[0] for m in sys.modules}} & {set(forbidden)!r}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
