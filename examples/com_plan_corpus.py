"""The CoM plan of every real clip in which the person steps, both robots: the person's timing
against the adapted one (:mod:`retarget.gait_timing`).

    python examples/com_plan_corpus.py [DATA_DIR] [--robots talos,g1] [--jobs 2] [--double-support S]
        [--min-swing S] [--clips NAME,...]

Per clip and robot: the stepping plan of a default conversion (:func:`retarget.conversion.
kinematic_stepping.motion_plan`), once with the person's timing and once adapted
(``TimingLimits()``), and its CoM plan (:func:`retarget.conversion.com_plan.plan_com`): the person's
median double support, the changes (and how many remain short), steps per foot of the person and
of the plan on the captured frames, the cart-table ZMP's smallest margin in the active support in
single and in double support (mm; the margins required: :func:`support_margins`) and the largest
planned CoM acceleration.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from evaluate_corpus import corpus_parser  # the scripts' common arguments (run from examples/)
from stepping_corpus import CLIPS, MORE


def steps(contacts: np.ndarray, a: int, b: int) -> tuple[int, int]:
    """Stance runs that begin after a swing within frames [a, b), per sole."""
    rising = contacts[1:] & ~contacts[:-1]
    return tuple(int(rising[max(a - 1, 0):b - 1, side].sum()) for side in (0, 1))


def double_supports(contacts: np.ndarray, fps: float) -> list[float]:
    """Durations (s) of the double supports between two single supports."""
    both = contacts.all(axis=1)
    out, k = [], 0
    while k < len(both):
        if both[k]:
            e = k
            while e + 1 < len(both) and both[e + 1]:
                e += 1
            if k > 0 and e + 1 < len(both):
                out.append((e - k + 1) / fps)
            k = e + 1
        else:
            k += 1
    return out


def run_one(job: tuple[str, str]) -> list[dict]:
    import retarget
    from ik.robot import load_robot
    from retarget.conversion.com_plan import plan_com, support_margins
    from retarget.conversion.kinematic_stepping import motion_plan
    from retarget.gait_timing import TimingLimits

    path, name, ds, swing = job
    robot, motion = load_robot(name), retarget.load_motion(path)
    rows = []
    for timing in (None, TimingLimits(ds, swing)):
        plan = motion_plan(robot, motion, timing)
        com = plan_com(robot, plan, motion.fps)
        n_lead = int(round(motion.fps))
        count = com.contacts.sum(axis=1)
        captured = (n_lead, n_lead + len(plan.phases.stance))
        rows.append({
            "clip": Path(path).name, "robot": name, "adapted": timing is not None,
            "double_support_s": float(np.median(double_supports(plan.human_contacts, motion.fps) or [0.0])),
            "changes": len(plan.plan.timing), "unresolved": sum(c.missing > 0 for c in plan.plan.timing),
            "steps_person": steps(plan.human_contacts, *captured),
            "steps_plan": steps(plan.contacts, *captured),
            "flight": int((count == 0).sum()),
            "single_mm": 1e3 * float(np.nanmin(com.margin[count == 1], initial=np.inf)),
            "double_mm": 1e3 * float(np.nanmin(com.margin[count == 2], initial=np.inf)),
            "required": support_margins(robot), "acc": float(np.abs(com.acceleration).max())})
    return rows


def main(argv: list[str]) -> int:
    parser = corpus_parser(__doc__)
    from retarget.gait_timing import TimingLimits

    parser.add_argument("--double-support", type=float, default=TimingLimits.double_support)
    parser.add_argument("--min-swing", type=float, default=TimingLimits.min_swing)
    parser.add_argument("--clips", default="", help="comma-separated substrings of the clip names")
    args = parser.parse_args(argv)
    clips = [Path(args.data) / c for c in CLIPS + MORE]
    clips = [c for c in clips if not args.clips or any(x in c.name for x in args.clips.split(","))]
    jobs = [(str(c), r, args.double_support, args.min_swing) for c in clips if c.exists()
            for r in args.robots.split(",")]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = [r for rs in pool.map(run_one, jobs) for r in rs]
    print("| clip | robot | timing | person's double support s | changes (unresolved) | steps person L/R | "
          "steps plan L/R | flight frames | ZMP margin single / double mm | CoM acc max m/s^2 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['clip']} | {r['robot']} | {'adapted' if r['adapted'] else 'person'} | "
              f"{r['double_support_s']:.3f} | {r['changes']} ({r['unresolved']}) | "
              f"{r['steps_person'][0]}/{r['steps_person'][1]} | {r['steps_plan'][0]}/{r['steps_plan'][1]} | "
              f"{r['flight']} | {r['single_mm']:.1f} / {r['double_mm']:.1f} | {r['acc']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
