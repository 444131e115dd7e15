"""The CoM plan of a stepping conversion: the active support of every frame of the footstep plan,
the reference ZMP in it and the CoM that realises it on the cart-table model (ZMP preview control,
:mod:`stabiliser.zmp_preview`), computed once over the whole clip with every footstep known.

The active support at frame k is the convex hull of the sole rectangles (the profile's, placed at
the plan's sole origins and yaws) of the soles in stance; the margin the ZMP must keep in it is
:func:`support_margins`. Frames: world z up, ground z = 0; positions m; shapes per frame (N, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ik.robot import Robot
from retarget.conversion.kinematic_stepping import SteppingPlan
from stabiliser.support import signed_distance, support_polygon
from stabiliser.zmp_preview import preview_com, preview_gains, zmp_reference

__all__ = ["DOUBLE_SUPPORT_MARGIN", "PREVIEW_R", "ComPlan", "plan_com", "sole_schedule", "support_margins"]

#: The ZMP margin in double support, m.
DOUBLE_SUPPORT_MARGIN = 0.02
#: The ZMP margin in single support: this share of the narrowest sole's width, at most 20 mm.
SINGLE_SUPPORT_SHARE = 0.2
#: The preview controller's input weight R at 5 ms (scaled by (T / 5 ms)^2 at other periods): a
#: hundredth of the textbook 1e-6, so the cart-table ZMP follows the stance sole closely.
PREVIEW_R = 1e-8


@dataclass(frozen=True)
class ComPlan:
    """The planned CoM over the output timeline.

    Attributes:
        com, velocity, acceleration: (N, 2) world x, y: m, m/s, m/s^2. com_height: z_c, m.
        zmp: (N, 2) the cart-table ZMP of the plan, m. zmp_reference: (N, 2) m.
        margin: (N,) the cart-table ZMP's signed distance to the active support polygon, m (NaN in
            flight). required: (N,) the margin the frame must keep, m (NaN in flight).
        polygons: N active support polygons (K_k, 2), counter-clockwise, m (None in flight).
        contacts: (N, 2) bool, the soles in stance.
    """

    com: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    com_height: float
    zmp: np.ndarray
    zmp_reference: np.ndarray
    margin: np.ndarray
    required: np.ndarray
    polygons: list
    contacts: np.ndarray


def support_margins(robot: Robot) -> tuple[float, float]:
    """The ZMP margins (single support, double support) of a robot, m: in single support
    :data:`SINGLE_SUPPORT_SHARE` of the narrowest sole's width, at most 20 mm (TALOS 20 mm, G1 10 mm);
    in double support :data:`DOUBLE_SUPPORT_MARGIN`."""
    width = min(s.y[1] - s.y[0] for s in robot.profile.soles.values())
    return min(0.02, SINGLE_SUPPORT_SHARE * width), DOUBLE_SUPPORT_MARGIN


def sole_schedule(robot: Robot, plan: SteppingPlan) -> tuple[list, np.ndarray, np.ndarray]:
    """Per frame of the plan: the active support polygon (None in flight), the sole rectangles'
    corners (N, 2, 4, 2) and centres (N, 2, 2), world, m (left, right)."""
    n = len(plan.contacts)
    local = np.stack([robot.profile.soles[side].corners()[:, :2] for side in ("left", "right")])
    c, s = np.cos(plan.sole_yaws), np.sin(plan.sole_yaws)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)             # (N, 2, 2, 2)
    corners = np.einsum("nsij,scj->nsci", rot, local) + plan.sole_positions[:, :, None, :2]
    polygons = []
    for k in range(n):
        soles = [corners[k, side] for side in (0, 1) if plan.contacts[k, side]]
        polygons.append(support_polygon(soles) if soles else None)
    return polygons, corners, corners.mean(axis=2)


def plan_com(robot: Robot, plan: SteppingPlan, fps: float, q_start: np.ndarray | None = None) -> ComPlan:
    """The CoM plan over ``plan``'s contact schedule: the reference ZMP on the stance sole's centre,
    moving across in double support (:func:`stabiliser.zmp_preview.zmp_reference`), the preview
    controller at the output rate with z_c the CoM height of ``q_start`` (default the standing
    configuration), from rest at its CoM."""
    q = robot.q_standing if q_start is None else q_start
    com0 = pin.centerOfMass(robot.model, robot.model.createData(), q)
    polygons, _, centres = sole_schedule(robot, plan)
    contacts = np.asarray(plan.contacts, dtype=bool)
    ref = zmp_reference(contacts, centres, fps)
    dt = 1.0 / fps
    gains = preview_gains(dt, float(com0[2]), r_input=PREVIEW_R * (dt / 0.005) ** 2)
    out = preview_com(ref, gains, com_start=com0[:2])
    single, double = support_margins(robot)
    count = contacts.sum(axis=1)
    required = np.where(count == 2, double, np.where(count == 1, single, np.nan))
    margin = np.array([signed_distance(out.zmp[k:k + 1], poly)[0] if poly is not None else np.nan
                       for k, poly in enumerate(polygons)])
    return ComPlan(out.com, out.velocity, out.acceleration, float(com0[2]), out.zmp, ref, margin, required,
                   polygons, contacts)
