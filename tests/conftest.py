"""Shared test fixtures: the real recordings in ../shared/data and cached conversions."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA = REPO.parent / "shared" / "data"

#: Clips where the person stands and gestures (the upper-body fidelity cases).
UPPER_BODY_CLIPS = (
    "mocap/bandai/dataset-2_raise-up-right-hand_normal_001.bvh",
    "mocap/bandai/dataset-2_wave-right-hand_normal_001.bvh",
    "mocap/bandai/dataset-1_bow_normal_001.bvh",
    "trackers/kinect_v2/Ges01_wavehand.csv",
    "trackers/kinect_v2/Ges05_demopoint.csv",
)


def real_clips() -> list[Path]:
    """Every capture file of the test corpus (empty when ../shared/data is absent)."""
    if not DATA.is_dir():
        return []
    patterns = ("mocap/*/*.bvh", "trackers/*/*.csv", "trackers/*/*.mvnx")
    return sorted(p for pat in patterns for p in DATA.glob(pat))


def require(path: Path) -> Path:
    """The path, or skip the test naming what is missing."""
    if not path.exists():
        pytest.skip(f"test data not found: {path}")
    return path


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return require(DATA)


_CACHE: dict = {}


def converted(clip: Path, robot: str, **options):
    """Convert a clip once per session per (robot, options)."""
    import retarget

    key = (str(clip), robot, tuple(sorted(options.items())))
    if key not in _CACHE:
        motion = retarget.load_motion(clip)
        _CACHE[key] = (motion, retarget.convert(motion, robot, **options))
    return _CACHE[key]

