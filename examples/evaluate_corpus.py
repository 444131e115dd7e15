"""Convert every real clip for every robot and solver, and print the figures as a Markdown table.

    python examples/evaluate_corpus.py [DATA_DIR] [--robots talos,g1] [--modes qp,pinv,kinematic] [--jobs 2]

DATA_DIR defaults to ../shared/data next to the repository. Columns: frames, compute time, sole
drift (mm / deg), multibody ZMP margin min (mm), mean ZMP distance from the polygon centre (mm),
joint position / velocity limit violations (against the URDF), arm and overall fidelity (deg).
"""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

CLIP_PATTERNS = ("mocap/*/*.bvh", "trackers/*/*.csv", "trackers/*/*.mvnx")


def corpus(data_dir: Path) -> list[Path]:
    return sorted(p for pattern in CLIP_PATTERNS for p in data_dir.glob(pattern))


def corpus_parser(doc: str) -> argparse.ArgumentParser:
    """The corpus scripts' common arguments: DATA_DIR (default ../shared/data), --robots, --jobs."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("data", nargs="?",
                        default=str(Path(__file__).resolve().parents[2] / "shared" / "data"))
    parser.add_argument("--robots", default="talos,g1")
    parser.add_argument("--jobs", type=int, default=2)
    return parser


def run_one(job: tuple[str, str, str]) -> dict:
    import retarget

    path, robot, mode = job
    motion = retarget.load_motion(path)
    stabilise = mode != "kinematic"
    solver = "qp" if mode == "kinematic" else mode
    traj = retarget.convert(motion, robot, stabilise=stabilise, solver=solver)
    s = traj.metadata["summary"]
    return {"clip": Path(path).name, "robot": robot, "mode": mode, **s}


def main(argv: list[str]) -> int:
    parser = corpus_parser(__doc__)
    parser.add_argument("--modes", default="qp,pinv,kinematic")
    args = parser.parse_args(argv)
    clips = corpus(Path(args.data))
    if not clips:
        print(f"no clips under {args.data}", file=sys.stderr)
        return 2
    jobs = [(str(c), r, m) for c in clips for r in args.robots.split(",") for m in args.modes.split(",")]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(run_one, jobs))
    print("| clip | robot | mode | frames | time s | drift mm/deg | ZMP margin min mm | ZMP-centre mean mm "
          "| pos/vel viol | arm fid deg | overall fid deg |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        f = r["fidelity"]
        print(f"| {r['clip']} | {r['robot']} | {r['mode']} | {r['frames']} | {r['compute_time_s']:.2f} | "
              f"{r['sole_drift_mm']:.3f}/{r['sole_drift_deg']:.3f} | {r['zmp_margin_min_mm']:.1f} | "
              f"{r['zmp_centre_distance_mean_mm']:.1f} | "
              f"{r['position_limit_violations']}/{r['velocity_limit_violations']} | "
              f"{f['arm']['mean']:.1f} | {f['overall']['mean']:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
