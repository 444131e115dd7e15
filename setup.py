"""Build of the compiled balance step (ik/native/balance_core.cpp); everything else is in pyproject.toml.

The extension compiles against the headers of the Pinocchio, eigenpy, proxsuite and Eigen wheels
that pip installs into the build environment (pinned in pyproject.toml to the versions the runtime
installs), and links the same shared libraries the runtime loads. If it cannot be built (no C++
compiler, say) the install goes on without it and ``ik.balance`` uses its Python implementation;
``retarget bench`` and ``python -c "import ik.native as n; print(n.unavailable_reason())"`` say which.
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.errors import CompileError


def _cmeel_prefixes() -> list[Path]:
    """Every cmeel.prefix folder on sys.path (headers and libraries of Pinocchio and friends), the build
    environment's first."""
    found: list[Path] = []
    for entry in sys.path:
        path = Path(entry)
        candidates = [path / "cmeel.prefix"] + [p for p in path.parents if p.name == "cmeel.prefix"]
        for candidate in candidates:
            if (candidate / "include").is_dir() and candidate not in found:
                found.append(candidate)
    return found


class BuildNative(build_ext):
    """Fills in the include and library folders of the build environment at build time."""

    def build_extension(self, ext: Extension) -> None:
        prefixes = [p for p in _cmeel_prefixes() if (p / "include" / "pinocchio").is_dir()]
        eigen = [p for p in _cmeel_prefixes() if (p / "include" / "eigen3" / "Eigen").is_dir()]
        if not prefixes or not eigen:
            # a CompileError lets the optional extension be skipped (the Python engine is used)
            raise CompileError("the Pinocchio and Eigen headers (cmeel wheels) are not in the build "
                               "environment")
        import numpy

        ext.include_dirs += [str(prefixes[0] / "include"), str(eigen[0] / "include" / "eigen3"),
                             numpy.get_include(), sysconfig.get_paths()["include"]]
        ext.library_dirs += [str(prefixes[0] / "lib")]
        # in site-packages: ik/native/ -> ../../cmeel.prefix/lib; an editable install finds the
        # libraries already loaded by `import pinocchio` (ik.native imports it first)
        ext.runtime_library_dirs = ["$ORIGIN/../../cmeel.prefix/lib"]
        super().build_extension(ext)


native = Extension(
    "ik.native._balance_native",
    sources=["ik/native/module.cpp", "ik/native/balance_core.cpp", "ik/native/solvers.cpp",
             "ik/native/limits.cpp", "ik/native/wrench.cpp", "ik/native/trajectory_dynamics.cpp",
             "ik/native/kinematic_floor.cpp", "ik/native/contact_split.cpp",
             "ik/native/contact_torque_limit.cpp"],
    language="c++",
    extra_compile_args=["-std=c++17", "-O3", "-g0", "-DNDEBUG", "-Wno-deprecated-declarations"],
    define_macros=[("BOOST_MPL_LIMIT_LIST_SIZE", "30"), ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
                   ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None), ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
                   ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None)],
    libraries=["pinocchio_default", "eigenpy",
               f"boost_python{sys.version_info.major}{sys.version_info.minor}"],
    optional=True,
)

setup(ext_modules=[native], cmdclass={"build_ext": BuildNative})
