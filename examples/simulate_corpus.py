"""Put every real clip's trajectory through the physics check and print a Markdown table.

    python examples/simulate_corpus.py [DATA_DIR] [--robots talos,g1] [--kinematic] [--menagerie] [--jobs 2]

Per clip and robot: the balanced trajectory (``retarget.convert`` defaults) and, with --kinematic,
the ``--no-stabilise`` one for the upper-body clips; with --menagerie, each trajectory also on the
MuJoCo Menagerie model of the robot (DATA_DIR/models: an independent model with its own masses,
inertias and actuator limits); columns: model, fell (and when), foot slip, CoP margin min, tracking
error max, torque asked of the servos (x limit), passed (no fall, slip <= 5 mm, torque <= 1x, the
CoP never on a sole's edge).
"""

from __future__ import annotations

import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from evaluate_corpus import (  # the same clip list (run from examples/: its folder is on sys.path)
    corpus,
    corpus_parser,
)

import retarget
from retarget.physics.simulate import simulate

UPPER_BODY = ("dataset-2_raise-up-right-hand_normal_001.bvh", "dataset-2_wave-right-hand_normal_001.bvh",
              "dataset-1_bow_normal_001.bvh", "Ges01_wavehand.csv", "Ges05_demopoint.csv")


MENAGERIE = {"talos": Path("pal_talos") / "scene_motor.xml", "g1": Path("unitree_g1") / "scene.xml"}


def run_one(job: tuple[str, str, bool, str | None]) -> list[dict]:
    """Convert one clip for one robot (balanced or kinematic) and put it through the physics check,
    on the project's model and (``models``: the data folder's models/) on the Menagerie's."""
    warnings.filterwarnings("ignore")
    path, robot, stabilise, models = job
    traj = retarget.convert(retarget.load_motion(path), robot, stabilise=stabilise)
    rows = []
    for name, mjcf in [("project", None)] + ([("menagerie", str(Path(models) / MENAGERIE[robot]))]
                                             if models else []):
        rep = simulate(traj, mjcf=mjcf)
        rows.append({"clip": Path(path).name, "robot": robot,
                     "mode": "balanced" if stabilise else "kinematic", "model": name,
                     "fell": f"{rep.fall_time_s:.2f} s" if rep.fell else "no", "slip": rep.slip_mm,
                     "cop": rep.cop_margin_min_mm, "track": rep.tracking_max_deg,
                     "torque": rep.torque_demand_max, "passed": rep.passed})
    return rows


def main(argv: list[str]) -> int:
    parser = corpus_parser(__doc__)
    parser.add_argument("--kinematic", action="store_true")
    parser.add_argument("--menagerie", action="store_true", help="also on the Menagerie models")
    args = parser.parse_args(argv)
    data = Path(args.data)
    clips = corpus(data)
    if not clips:
        print(f"no clips under {data}", file=sys.stderr)
        return 2
    models = str(data / "models") if args.menagerie else None
    jobs = [(str(c), r, True, models) for c in clips for r in args.robots.split(",")]
    if args.kinematic:
        jobs += [(str(c), r, False, models)
                 for c in clips if c.name in UPPER_BODY for r in args.robots.split(",")]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = [row for rows in pool.map(run_one, jobs) for row in rows]
    print("| clip | robot | trajectory | model | fell | slip mm | CoP margin min mm | tracking max deg "
          "| torque asked x limit | passed |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        cop = "n/a" if r["cop"] is None else f"{r['cop']:.1f}"
        print(f"| {r['clip']} | {r['robot']} | {r['mode']} | {r['model']} | {r['fell']} | "
              f"{r['slip']:.1f} | {cop} | "
              f"{r['track']:.1f} | {r['torque']:.2f} | {'yes' if r['passed'] else 'NO'} |")
    print(f"{sum(r['passed'] for r in rows)} of {len(rows)} passed")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
