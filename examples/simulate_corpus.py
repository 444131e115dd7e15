"""Put every real clip's trajectory through the physics check and print a Markdown table.

    python examples/simulate_corpus.py [DATA_DIR] [--robots talos,g1] [--kinematic] [--jobs 2]

Per clip and robot: the balanced trajectory (``retarget.convert`` defaults) and, with --kinematic,
the ``--no-stabilise`` one for the upper-body clips; columns: fell (and when), foot slip, CoP margin
min, tracking error max, torque use, passed.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from evaluate_corpus import corpus  # the same clip list (run from examples/: its folder is on sys.path)

import retarget
from retarget.physics.simulate import simulate

UPPER_BODY = ("dataset-2_raise-up-right-hand_normal_001.bvh", "dataset-2_wave-right-hand_normal_001.bvh",
              "dataset-1_bow_normal_001.bvh", "Ges01_wavehand.csv", "Ges05_demopoint.csv")


def run_one(job: tuple[str, str, bool]) -> dict:
    """Convert one clip for one robot (balanced or kinematic) and put it through the physics check."""
    warnings.filterwarnings("ignore")
    path, robot, stabilise = job
    traj = retarget.convert(retarget.load_motion(path), robot, stabilise=stabilise)
    rep = simulate(traj)
    return {"clip": Path(path).name, "robot": robot, "mode": "balanced" if stabilise else "kinematic",
            "fell": f"{rep.fall_time_s:.2f} s" if rep.fell else "no", "slip": rep.slip_mm,
            "cop": rep.cop_margin_min_mm, "track": rep.tracking_max_deg, "torque": rep.torque_demand_max,
            "passed": rep.passed}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", nargs="?",
                        default=str(Path(__file__).resolve().parents[2] / "shared" / "data"))
    parser.add_argument("--robots", default="talos,g1")
    parser.add_argument("--kinematic", action="store_true")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    data = Path(args.data)
    clips = corpus(data)
    if not clips:
        print(f"no clips under {data}", file=sys.stderr)
        return 2
    jobs = [(str(c), r, True) for c in clips for r in args.robots.split(",")]
    if args.kinematic:
        jobs += [(str(c), r, False) for c in clips if c.name in UPPER_BODY for r in args.robots.split(",")]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(run_one, jobs))
    print("| clip | robot | trajectory | fell | slip mm | CoP margin min mm | tracking max deg "
          "| torque asked x limit | passed |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        cop = "n/a" if r["cop"] is None else f"{r['cop']:.1f}"
        print(f"| {r['clip']} | {r['robot']} | {r['mode']} | {r['fell']} | {r['slip']:.1f} | {cop} | "
              f"{r['track']:.1f} | {r['torque']:.2f} | {'yes' if r['passed'] else 'NO'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
