"""The bundled sample clips (installed as the package data ``retarget.samples``; the repository keeps
them in ``data/samples``, written by ``examples/make_sample.py``)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def sample_path(name: str = "reach.bvh") -> Path:
    """Path of a bundled sample clip (a person standing and reaching, by default)."""
    return Path(str(resources.files(__name__) / name))
