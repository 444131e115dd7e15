"""The stepping figures of every real clip in which the person steps, both robots, kinematic stepping.

    python examples/stepping_corpus.py [DATA_DIR] [--robots talos,g1] [--jobs 2] [--all]

Per clip and robot: ``retarget.convert(load_motion(clip), robot, stabilise=False)`` (default options
otherwise) and its summary's ``stepping_figures`` (definitions: :mod:`retarget.conversion.stepping_figures`):
steps per foot of the person and of the robot (on the captured frames), the base's travel over the
person's pelvis travel times the leg scale (paths sampled every 0.25 s), the largest sole motion within
a stance, the lowest sole corner, the contact agreement (F1 over frames, both feet), the foot-skate
share, the joint limit violations and the arm fidelity with and without stepping (``stepping="off"``
holds the legs). ``--all`` adds the clips outside issue 14's list that step too (the CMU hop and jumps).
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from evaluate_corpus import corpus_parser  # the scripts' common arguments (run from examples/)

CLIPS = ("mocap/bandai/dataset-1_walk_normal_001.bvh", "mocap/bandai/dataset-2_walk_normal_001.bvh",
         "mocap/bandai/dataset-1_walk-left_normal_001.bvh", "mocap/bandai/dataset-1_walk-back_normal_001.bvh",
         "mocap/bandai/dataset-2_walk-turn-right_normal_001.bvh",
         "mocap/bandai/dataset-1_kick_normal_001.bvh", "mocap/cmu/bvh11_131_01.bvh")
MORE = ("mocap/cmu/bvh11_131_03.bvh", "mocap/cmu/fairmotion_01_01.bvh")


def run_one(job: tuple[str, str]) -> dict:
    import retarget

    path, robot = job
    motion = retarget.load_motion(path)
    started = time.perf_counter()
    traj = retarget.convert(motion, robot, stabilise=False)
    seconds = time.perf_counter() - started
    held = retarget.convert(motion, robot, stabilise=False, stepping="off").metadata["summary"]
    s = traj.metadata["summary"]
    return {"clip": Path(path).name, "robot": robot, "seconds": seconds, "figures": s["stepping_figures"],
            "limits": (s["position_limit_violations"], s["velocity_limit_violations"]),
            "arm": (s["fidelity"]["arm"]["mean"], held["fidelity"]["arm"]["mean"])}


def main(argv: list[str]) -> int:
    parser = corpus_parser(__doc__)
    parser.add_argument("--all", action="store_true")
    args = parser.parse_args(argv)
    clips = [Path(args.data) / c for c in CLIPS + (MORE if args.all else ())]
    jobs = [(str(c), r) for c in clips if c.exists() for r in args.robots.split(",")]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(run_one, jobs))
    print("| clip | robot | steps person L/R | steps robot L/R | base travel ratio | stance slip mm | "
          "lowest sole corner mm | contact F1 | foot skate % | limit violations pos/vel | "
          "arm fidelity deg (stepping / feet held) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        f = r["figures"]
        print(f"| {r['clip']} | {r['robot']} | {f['steps_person']['left']}/{f['steps_person']['right']} | "
              f"{f['steps_robot']['left']}/{f['steps_robot']['right']} | {f['base_travel_ratio']:.2f} | "
              f"{f['stance_slip_mm']:.3f} | {f['sole_penetration_mm']:.3f} | {f['contact_f1']:.3f} | "
              f"{f['foot_skate_percent']:.2f} | {r['limits'][0]}/{r['limits'][1]} | "
              f"{r['arm'][0]:.2f} / {r['arm'][1]:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
