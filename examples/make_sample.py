"""Write the bundled sample clip ``data/samples/reach.bvh``: a person standing and reaching.

The clip is synthetic, made here from scratch: a 20-joint skeleton (LAFAN1-style names, centimetres,
Y up, facing +Z), 30 fps, 6 s. The person stands still, reaches forward and up with the right arm
while leaning the trunk a little, holds, brings the arm back, then raises the left arm sideways and
lowers it. Feet stay planted, so it exercises the whole pipeline (mapping, smoothing, limiting,
balance) without stepping.

    python examples/make_sample.py [OUTPUT]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from retarget.readers.bvh import BvhJoint, clip_from_poses, write_bvh

FPS = 30
DURATION = 6.0

# name, parent, offset (cm, Y up, person facing +Z, +X to the person's left)
SKELETON = [
    ("Hips", None, (0.0, 94.0, 0.0)),
    ("Spine", "Hips", (0.0, 9.0, -1.0)),
    ("Spine1", "Spine", (0.0, 11.0, 0.0)),
    ("Spine2", "Spine1", (0.0, 12.0, 0.5)),
    ("Neck", "Spine2", (0.0, 15.0, 0.5)),
    ("Head", "Neck", (0.0, 9.0, 1.0)),
    ("LeftShoulder", "Spine2", (3.0, 11.0, 0.0)),
    ("LeftArm", "LeftShoulder", (15.0, 0.0, 0.0)),
    ("LeftForeArm", "LeftArm", (0.0, -29.0, 0.0)),
    ("LeftHand", "LeftForeArm", (0.0, -25.0, 0.0)),
    ("RightShoulder", "Spine2", (-3.0, 11.0, 0.0)),
    ("RightArm", "RightShoulder", (-15.0, 0.0, 0.0)),
    ("RightForeArm", "RightArm", (0.0, -29.0, 0.0)),
    ("RightHand", "RightForeArm", (0.0, -25.0, 0.0)),
    ("LeftUpLeg", "Hips", (9.0, -5.0, 0.0)),
    ("LeftLeg", "LeftUpLeg", (0.0, -42.0, 0.0)),
    ("LeftFoot", "LeftLeg", (0.0, -41.0, 0.0)),
    ("LeftToe", "LeftFoot", (0.0, -5.0, 13.0)),
    ("RightUpLeg", "Hips", (-9.0, -5.0, 0.0)),
    ("RightLeg", "RightUpLeg", (0.0, -42.0, 0.0)),
    ("RightFoot", "RightLeg", (0.0, -41.0, 0.0)),
    ("RightToe", "RightFoot", (0.0, -5.0, 13.0)),
]
END_SITES = {"Head": (0.0, 17.0, 2.0), "LeftHand": (0.0, -18.0, 0.0), "RightHand": (0.0, -18.0, 0.0),
             "LeftToe": (0.0, 0.0, 6.0), "RightToe": (0.0, 0.0, 6.0)}


def min_jerk(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """0 before t0, 1 after t1, a minimum-jerk blend in between."""
    s = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def build_clip():
    t = np.arange(int(DURATION * FPS)) / FPS
    n = len(t)
    joints, index = [], {}
    for name, parent, offset in SKELETON:
        index[name] = len(joints)
        channels = ("Xposition", "Yposition", "Zposition") if parent is None else ()
        joints.append(BvhJoint(name, -1 if parent is None else index[parent], offset,
                               channels + ("Zrotation", "Xrotation", "Yrotation")))
        if name in END_SITES:
            joints.append(BvhJoint(f"{name}_End", index[name], END_SITES[name], (), True))
    j = len(joints)
    trans = np.tile(np.array([jt.offset for jt in joints], dtype=float), (n, 1, 1))
    euler = np.zeros((n, j, 3))  # degrees about X (lateral), Y (up), Z (forward)

    reach = min_jerk(t, 0.8, 2.2) - min_jerk(t, 3.0, 4.2)
    side = min_jerk(t, 3.4, 4.4) - min_jerk(t, 4.8, 5.8)
    relax = 1.0 - 0.5 * (reach + side)
    # right arm: flexion forward and up (about -X), elbow extends while reaching
    euler[:, index["RightArm"], 0] = -95.0 * reach
    euler[:, index["RightArm"], 2] = -6.0 * relax            # slight abduction at rest
    euler[:, index["RightForeArm"], 0] = -25.0 * relax - 10.0 * reach
    # left arm: lateral raise (about +Z for the left side), elbow relaxed
    euler[:, index["LeftArm"], 2] = 6.0 * relax + 70.0 * side
    euler[:, index["LeftForeArm"], 0] = -20.0 * relax - 5.0 * side
    # trunk leans into the reach and turns a little towards it
    for spine in ("Spine", "Spine1", "Spine2"):
        euler[:, index[spine], 0] = 4.0 * reach
        euler[:, index[spine], 1] = -3.0 * reach
    euler[:, index["Neck"], 0] = -4.0 * reach
    # a person never stands perfectly still: 0.25 Hz sway of a few millimetres at the hips
    trans[:, index["Hips"], 0] += 0.3 * np.sin(2 * np.pi * 0.25 * t)
    rot = Rotation.from_euler("XYZ", euler.reshape(-1, 3), degrees=True).as_matrix().reshape(n, j, 3, 3)
    return clip_from_poses(joints, trans, rot, 1.0 / FPS)


def main(argv: list[str]) -> int:
    out = (Path(argv[1]) if len(argv) > 1
           else Path(__file__).resolve().parent.parent / "data" / "samples" / "reach.bvh")
    write_bvh(out, build_clip(), precision=7)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
