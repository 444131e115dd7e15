"""Dynamic feasibility of every real clip's trajectory: torque use and each sole's centre of pressure.

    python examples/feasibility_corpus.py [DATA_DIR] [--robots talos,g1] [--jobs 2] [--json OUT]

For each clip of DATA_DIR (default ../shared/data) and robot: the default conversion, then from
the trajectory's contact wrenches and joint torques (central differences at the trajectory's rate,
see retarget.trajectory): the largest |tau| / limit and its joint, the frames with any joint over
its limit, each sole's smallest CoP margin (mm, over frames where it carries > 1 N), the frames
whose ground wrench the soles cannot supply within their CoP margin, and the arm fidelity.
"""

from __future__ import annotations

import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from evaluate_corpus import (  # the same clip list (run from examples/: its folder is on sys.path)
    corpus,
    corpus_parser,
)


def run_one(job: tuple[str, str]) -> dict:
    import retarget

    path, robot = job
    s = retarget.convert(retarget.load_motion(path), robot).metadata["summary"]
    cop = s["sole_cop_margin_min_mm"]
    return {"clip": Path(path).name, "robot": robot, "torque_use_max": s["torque_use_max"],
            "torque_joint": s["torque_use_max_joint"], "torque_over_frames": s["torque_over_limit_frames"],
            "cop_left_mm": cop.get("left"), "cop_right_mm": cop.get("right"),
            "split_outside_margin": (s["contact_split_frames"]["without_margin"]
                                     + s["contact_split_frames"]["infeasible"]),
            "frames": s["frames"], "zmp_margin_min_mm": s["zmp_margin_min_mm"],
            "arm_fidelity_deg": s["fidelity"]["arm"]["mean"]}


def main(argv: list[str]) -> int:
    parser = corpus_parser(__doc__)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    clips = corpus(Path(args.data))
    jobs = [(str(c), r) for c in clips for r in args.robots.split(",")]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(run_one, jobs))
    print("| clip | robot | frames | torque max (x limit) | joint | frames over | CoP left mm | CoP right mm "
          "| frames outside margin | ZMP margin mm | arm deg |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['clip']} | {r['robot']} | {r['frames']} | {r['torque_use_max']:.2f} | "
              f"{r['torque_joint']} | "
              f"{r['torque_over_frames']} | {r['cop_left_mm']:.1f} | {r['cop_right_mm']:.1f} | "
              f"{r['split_outside_margin']} | {r['zmp_margin_min_mm']:.1f} | {r['arm_fidelity_deg']:.2f} |")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
