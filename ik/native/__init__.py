"""The compiled balance step (``ik.native._balance_native``, built from ``balance_core.cpp``).

The extension is linked against the Pinocchio, eigenpy and proxsuite that were installed when the
package was built; it is used only when the installed versions are the same ones (a Pinocchio
model crosses the boundary as the C++ object itself). :func:`balance_module` returns the module,
or None with :func:`unavailable_reason` saying why (not built, an import error, a version mismatch).
"""

from __future__ import annotations

from functools import cache
from types import ModuleType


@cache
def _load() -> tuple[ModuleType | None, str]:
    try:
        import eigenpy
        import pinocchio
        import proxsuite
    except ImportError as exc:  # pragma: no cover - the package depends on all three
        return None, f"a dependency is missing ({exc})"
    try:
        from ik.native import _balance_native as module
    except ImportError as exc:
        return None, f"the compiled balance step is not built or does not load ({exc})"
    built = {"pinocchio": module.pinocchio_version, "eigenpy": module.eigenpy_version,
             "proxsuite": module.proxsuite_version}
    installed = {"pinocchio": pinocchio.__version__, "eigenpy": eigenpy.__version__,
                 "proxsuite": proxsuite.__version__}
    bad = [f"{k} {built[k]} (built) vs {installed[k]} (installed)" for k in built if built[k] != installed[k]]
    if bad:
        return None, "the compiled balance step was built against other versions: " + ", ".join(bad)
    return module, ""


def balance_module() -> ModuleType | None:
    """The compiled module, or None when it cannot be used here."""
    return _load()[0]


def unavailable_reason() -> str:
    """Why :func:`balance_module` returns None ('' when it does not)."""
    return _load()[1]
