"""Convert every real clip every way, and compare two such sets: proof that a change kept the results.

    python examples/conversion_fingerprint.py write OUTDIR [DATA_DIR] [--jobs 2]
    python examples/conversion_fingerprint.py compare BEFORE_DIR AFTER_DIR

``write`` converts each clip of the corpus (BVH, Kinect CSV, MVNX under DATA_DIR, default
../shared/data) for TALOS and G1 with the ``qp`` and ``pinv`` solvers and without
balance (``stabilise=False``, the kinematic result), in memory
(``load_motion`` + ``convert``) and, for BVH, file to file (``convert_file``: the streamed
path), one NPZ per case. ``compare`` checks that every array of every NPZ is equal (bit for bit;
``--atol`` to allow rounding) and that the metadata is equal apart from timings and the version
(``--meta-rtol`` to allow rounding in its numbers; ``--added``: arrays and keys only the second set
has, a change that adds figures, are allowed); exit code 1 on any difference, with the first ones
named.
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

CLIP_PATTERNS = ("mocap/*/*.bvh", "trackers/*/*.csv", "trackers/*/*.mvnx")
# timings, and the version number (0.1.0 before the layout change, 0.2.0 after)
IGNORED_KEYS = ("compute_time_s", "realtime_factor", "stage_seconds", "tool_version")


def cases(data_dir: Path) -> list[tuple[str, str, str, str]]:
    """(clip path, robot, solver, path kind) for every case."""
    clips = sorted(p for pattern in CLIP_PATTERNS for p in data_dir.glob(pattern))
    out = []
    for clip in clips:
        for robot in ("talos", "g1"):
            for solver in ("qp", "pinv", "kinematic"):
                out.append((str(clip), robot, solver, "memory"))
                if clip.suffix == ".bvh":
                    out.append((str(clip), robot, solver, "streamed"))
    return out


def _convert_file():
    import retarget

    if hasattr(retarget, "convert_file"):
        return retarget.convert_file
    from retarget.pipeline import convert_file  # the layout before version 0.2.0

    return convert_file


def run_case(job: tuple[str, str, str, str, str]) -> str:
    import retarget

    clip, robot, solver, kind, out_dir = job
    name = f"{Path(clip).stem}__{robot}__{solver}__{kind}.npz"
    target = Path(out_dir) / name
    options = {"stabilise": False} if solver == "kinematic" else {"solver": solver}
    if kind == "memory":
        retarget.convert(retarget.load_motion(clip), robot, **options).save(target)
    else:
        _convert_file()(clip, target, robot, **options)
    return name


def _strip_timings(value):
    if isinstance(value, dict):
        return {k: _strip_timings(v) for k, v in value.items() if k not in IGNORED_KEYS}
    if isinstance(value, list):
        return [_strip_timings(v) for v in value]
    return value


def _close(x, y, rtol: float, added: bool = False) -> bool:
    """Equal JSON values, numbers to ``rtol`` relative (NaN equal to NaN); with ``added``, keys only
    ``y`` has are allowed (a change that adds figures)."""
    if isinstance(x, dict) and isinstance(y, dict):
        keys = x.keys() <= y.keys() if added else x.keys() == y.keys()
        return keys and all(_close(x[k], y[k], rtol, added) for k in x)
    if isinstance(x, list) and isinstance(y, list):
        return len(x) == len(y) and all(_close(a, b, rtol, added) for a, b in zip(x, y, strict=True))
    if isinstance(x, float) and isinstance(y, float):
        return (x != x and y != y) or abs(x - y) <= rtol * max(abs(x), abs(y))
    return x == y


def _differences(a: Path, b: Path, atol: float, rtol: float, added: bool = False) -> list[str]:
    found = []
    with np.load(a) as za, np.load(b) as zb:
        if not (set(za.files) <= set(zb.files) if added else sorted(za.files) == sorted(zb.files)):
            return [f"{a.name}: arrays {sorted(za.files)} != {sorted(zb.files)}"]
        for key in za.files:
            x, y = za[key], zb[key]
            if key == "metadata":
                mx, my = _strip_timings(json.loads(str(x))), _strip_timings(json.loads(str(y)))
                if not _close(mx, my, rtol, added):
                    found.append(f"{a.name}: metadata differs: {_first_difference(mx, my)}")
            elif x.shape != y.shape or x.dtype != y.dtype:
                found.append(f"{a.name}: {key} {x.shape} {x.dtype} != {y.shape} {y.dtype}")
            elif x.dtype.kind == "f" and not np.allclose(x, y, rtol=0, atol=atol, equal_nan=True):
                found.append(f"{a.name}: {key} differs by up to {np.nanmax(np.abs(x - y)):.3g}")
            elif x.dtype.kind != "f" and not np.array_equal(x, y):
                found.append(f"{a.name}: {key} differs")
    return found


def _first_difference(x, y, where: str = "") -> str:
    if isinstance(x, dict) and isinstance(y, dict):
        for key in sorted(set(x) | set(y)):
            if not _close(x.get(key, "<absent>"), y.get(key, "<absent>"), 0.0):
                return _first_difference(x.get(key, "<absent>"), y.get(key, "<absent>"), f"{where}.{key}")
    return f"{where}: {x!r} != {y!r}"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    write = sub.add_parser("write")
    write.add_argument("out")
    write.add_argument("data", nargs="?",
                       default=str(Path(__file__).resolve().parents[2] / "shared" / "data"))
    write.add_argument("--jobs", type=int, default=2)
    compare = sub.add_parser("compare")
    compare.add_argument("before")
    compare.add_argument("after")
    compare.add_argument("--atol", type=float, default=0.0)
    compare.add_argument("--meta-rtol", type=float, default=0.0)
    compare.add_argument("--added", action="store_true",
                         help="arrays and metadata keys only AFTER has are not differences")
    args = parser.parse_args(argv)
    if args.command == "write":
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        jobs = [(*case, str(out)) for case in cases(Path(args.data))]
        with ProcessPoolExecutor(args.jobs) as pool:
            for name in pool.map(run_case, jobs):
                print(name, flush=True)
        print(f"{len(jobs)} cases written to {out}")
        return 0
    before, after = Path(args.before), Path(args.after)
    names = sorted(p.name for p in before.glob("*.npz"))
    missing = sorted(set(names) ^ {p.name for p in after.glob("*.npz")})
    problems = [f"only in one set: {m}" for m in missing]
    for name in names:
        if (after / name).exists():
            problems += _differences(before / name, after / name, args.atol, args.meta_rtol, args.added)
    for line in problems[:40]:
        print(line)
    print(f"{len(names)} cases compared: {len(problems)} differences")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
