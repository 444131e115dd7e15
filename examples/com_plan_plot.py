"""The CoM plan of one stepping clip drawn: the cart-table ZMP among the soles (top view) and its
margin in the active support against time, with the person's timing and with the adapted one.

    python examples/com_plan_plot.py CLIP [--robots talos,g1] [-o docs/com_plan_walk.png]

(:func:`retarget.conversion.kinematic_stepping.motion_plan`, :func:`retarget.conversion.com_plan.plan_com`;
the margin required: :func:`retarget.conversion.com_plan.support_margins`.)
"""

from __future__ import annotations

import argparse
import sys

import numpy as np


def main(argv: list[str]) -> int:
    import matplotlib

    matplotlib.use("Agg")                  # files only
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    import retarget
    from ik.robot import load_robot
    from retarget.conversion.com_plan import plan_com, sole_schedule
    from retarget.conversion.kinematic_stepping import motion_plan
    from retarget.gait_timing import TimingLimits

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("clip")
    parser.add_argument("--robots", default="talos,g1")
    parser.add_argument("-o", "--output", default="docs/com_plan_walk.png")
    args = parser.parse_args(argv)
    motion = retarget.load_motion(args.clip)
    names = args.robots.split(",")
    fig, axes = plt.subplots(len(names), 2, figsize=(14, 4.2 * len(names)), squeeze=False,
                             gridspec_kw={"width_ratios": [1.6, 1.0]})
    for row, name in zip(axes, names, strict=True):
        robot = load_robot(name)
        for timing, colour, label in ((None, "tab:red", "person's timing"),
                                      (TimingLimits(), "tab:blue", "adapted timing")):
            plan = motion_plan(robot, motion, timing)
            com = plan_com(robot, plan, motion.fps)
            if timing is not None:
                _, corners, _ = sole_schedule(robot, plan)
                for side, first in plan.footsteps[:, [0, 4]].astype(int):      # each footstep once
                    row[0].add_patch(Polygon(corners[first, side], closed=True, fill=False, lw=0.6,
                                             color=("tab:green", "tab:purple")[side]))
                count = com.contacts.sum(axis=1)
                t = np.arange(len(count)) / motion.fps
                row[1].fill_between(t, -60, 90, where=count == 2, color="0.9", step="mid",
                                    label="double support")
                row[1].plot(t, 1e3 * com.required, "k:", lw=1, label="margin required")
            row[0].plot(com.zmp[:, 0], com.zmp[:, 1], color=colour, lw=1, label=f"cart-table ZMP, {label}")
            row[1].plot(np.arange(len(com.margin)) / motion.fps, 1e3 * com.margin, color=colour, lw=1,
                        label=label)
        row[0].set_aspect("equal")
        row[0].set_title(f"{name}: footsteps (left green, right purple) and the planned ZMP (top view, m)")
        row[0].legend(loc="upper left", fontsize=8)
        row[1].set_ylim(-60, 90)
        row[1].set_xlabel("time (s)")
        row[1].set_ylabel("ZMP margin in the active support (mm)")
        row[1].set_title(f"{name}: margin")
        row[1].legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
