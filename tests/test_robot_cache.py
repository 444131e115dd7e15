"""ik.robot_cache: a robot is built once per set of inputs, rebuilt when a file's contents change,
and its warnings are given on every load; derived values live as long as their robot."""

import gc
import shutil
import warnings

import numpy as np

from ik import robot_cache
from ik.errors import ProfileWarning
from ik.models import bundled_profile
from ik.robot import load_robot
from tests.conftest import ICUB_PROFILE


def test_a_bundled_robot_is_built_once():
    assert load_robot("talos") is load_robot("talos")
    assert load_robot("g1") is not load_robot("talos")


def test_a_changed_profile_is_built_again(tmp_path):
    profile = tmp_path / "talos.yaml"
    text = bundled_profile("talos").read_text()
    profile.write_text(text)
    first = load_robot(profile=profile, urdf=load_robot("talos").profile.urdf)
    assert load_robot(profile=profile, urdf=first.profile.urdf) is first
    # the same length and, within a clock tick, the same time: only the contents tell
    profile.write_text(text.replace("name: talos", "name: talas"))
    again = load_robot(profile=profile, urdf=first.profile.urdf)
    assert again is not first and again.name == "talas"


def test_a_changed_urdf_is_built_again(tmp_path):
    urdf = tmp_path / "talos.urdf"
    shutil.copy(load_robot("talos").profile.urdf, urdf)
    first = load_robot("talos", urdf=urdf)
    assert load_robot("talos", urdf=urdf) is first
    urdf.write_text(urdf.read_text() + "\n")
    assert load_robot("talos", urdf=urdf) is not first


def test_warnings_are_given_on_every_load(tmp_path):
    # iCub without its velocity limits: the URDF's placeholders are warned about
    text = ICUB_PROFILE.read_text()
    path = tmp_path / "icub_placeholders.yaml"
    path.write_text(text[:text.index("\nlimits:\n")] + "\n")
    built = []
    for _ in range(2):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            built.append(load_robot(profile=path))
        assert [w for w in caught if issubclass(w.category, ProfileWarning)
                and "placeholders" in str(w.message)]
    assert built[0] is built[1]


def test_derived_values_are_kept_per_robot_and_go_with_it():
    class Owner:
        pass

    owner, calls = Owner(), []

    def build():
        calls.append(1)
        return np.arange(3)

    first = robot_cache.derived(owner, "x", build)
    assert robot_cache.derived(owner, "x", build) is first and len(calls) == 1
    assert robot_cache.derived(owner, "y", build) is not first
    before = len(robot_cache._DERIVED)
    del owner
    gc.collect()
    assert len(robot_cache._DERIVED) == before - 1


def test_file_digest_names_contents():
    assert robot_cache.file_digest(None) is None
    path, digest = robot_cache.file_digest(bundled_profile("talos"))
    assert len(digest) == 64
    assert robot_cache.file_digest("/no/such/file")[1] == ""


def test_only_the_most_recent_builds_are_kept():
    built = []
    for k in range(robot_cache.MAX_BUILT + 3):
        built.append(robot_cache.cached_build(("test-lru", k), lambda k=k: [k], lambda obj, seen: True,
                                              lambda obj: ()))
    keys = [key for key in robot_cache._BUILT if isinstance(key, tuple) and key[:1] == ("test-lru",)]
    assert len(robot_cache._BUILT) <= robot_cache.MAX_BUILT
    assert ("test-lru", robot_cache.MAX_BUILT + 2) in keys and ("test-lru", 0) not in keys
    fresh = robot_cache.cached_build(("test-lru", 0), lambda: [0], lambda obj, seen: True, lambda obj: ())
    assert fresh == [0] and fresh is not built[0]
