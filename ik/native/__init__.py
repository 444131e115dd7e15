"""The compiled balance step: the extension module ``ik.native._balance_native`` (C++ sources in this
folder, built by setup.py) and :mod:`ik.native.balance_step`, its Python face.

The extension is linked against the Pinocchio, eigenpy and proxsuite that were installed when the
package was built; it is used only when the installed versions are the same ones (a Pinocchio
model crosses the boundary as the C++ object itself) and its parameter struct has exactly the
fields of :class:`ik.balance_parameters.BalanceParameters`. :func:`balance_module` returns the
module, or None with :func:`unavailable_reason` saying why (not built, an import error, a version
or parameter mismatch).
"""

from __future__ import annotations

from functools import cache
from types import ModuleType

# imported before the extension, which links against their shared libraries and converters
import eigenpy
import pinocchio
import proxsuite

from ik.balance_parameters import FIELD_NAMES

_IMPORT_ERROR = ""
try:
    # optional: the extension is not built where the package was installed without a C++ compiler
    from ik.native import _balance_native
except ImportError as exc:
    _balance_native, _IMPORT_ERROR = None, str(exc)

__all__ = ["balance_module", "unavailable_reason"]


@cache
def _load() -> tuple[ModuleType | None, str]:
    module = _balance_native
    if module is None:
        return None, f"the compiled balance step is not built or does not load ({_IMPORT_ERROR})"
    built = {"pinocchio": module.pinocchio_version, "eigenpy": module.eigenpy_version,
             "proxsuite": module.proxsuite_version}
    installed = {"pinocchio": pinocchio.__version__, "eigenpy": eigenpy.__version__,
                 "proxsuite": proxsuite.__version__}
    bad = [f"{k} {built[k]} (built) vs {installed[k]} (installed)" for k in built if built[k] != installed[k]]
    if bad:
        return None, "the compiled balance step was built against other versions: " + ", ".join(bad)
    compiled = tuple(getattr(getattr(module, "BalanceParameters", None), "field_names", ()))
    if compiled != FIELD_NAMES:
        return None, (f"the compiled balance step was built from other parameters: {', '.join(compiled)} "
                      f"(compiled) vs {', '.join(FIELD_NAMES)} (ik.balance_parameters); rebuild it")
    return module, ""


def balance_module() -> ModuleType | None:
    """The compiled module, or None when it cannot be used here."""
    return _load()[0]


def unavailable_reason() -> str:
    """Why :func:`balance_module` returns None ('' when it does not)."""
    return _load()[1]
