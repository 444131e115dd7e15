"""The user's options of the balanced tracking (:class:`BalanceOptions`), before they are turned into
the numbers of the step (:mod:`ik.balance_parameters`)."""

from __future__ import annotations

from dataclasses import dataclass, field

from stabiliser.lipm import LipmGains

#: the implementations of the balance step (:attr:`BalanceOptions.engine`)
ENGINES = ("auto", "native", "python")


@dataclass
class BalanceOptions:
    """Gains and limits of the balanced tracking (gains in 1/s unless stated). Why the defaults are
    what they are: docs/balance.md.

    Attributes:
        solver: ``"qp"`` or ``"pinv"``.
        lipm: stabiliser gains.
        sole_gain: sole placement error feedback (fraction of fps, so the error halves each frame).
        com_height_gain: feedback holding the CoM height.
        posture_gain: imitation posture feedback.
        base_gain: base orientation feedback (secondary).
        velocity_margin: fraction of the URDF velocity limit the QP may use.
        base_weight: QP weight of the base angular velocity in the imitation objective.
        zmp_margin: the QP keeps the multibody ZMP this far (m) inside the support polygon as a hard
            constraint, linearised per frame (:class:`ik.limits.ZmpLimit`); 0 disables it. The pinv
            solver has no such constraint (it is the paper's reference form).
        zmp_iterations: at most this many linearisations of the sequential QP per frame.
        friction: sole-floor friction coefficient the QP assumes (0 disables the constraint): the
            ground wrench's tangential force stays in the friction pyramid and its vertical moment
            about the polygon centre below ``friction x r x f_z`` (r: half the distance between the
            soles), so the feet can hold the motion without sliding or twisting.
        friction_model: ``"feet"`` (default: the contact wrench cone of the two soles,
            :mod:`stabiliser.wrench_cone`, with each sole shrunk by ``cop_margin``: the ground
            wrench can then be split between the soles with each sole's centre of pressure that far
            inside it and its own tangential force and twist within friction) or ``"total"`` (the
            bound above on the total wrench only).
        cop_margin: the distance (m) each sole's centre of pressure keeps from the sole's edges with
            ``friction_model="feet"``; ``"profile"`` (default): the profile's ``balance:
            cop_margin`` (else :data:`ik.contact_wrenches.DEFAULT_COP_MARGIN`).
        twist_radius: the lever (m) the QP first assumes the soles resist a twist with (the vertical
            moment bound ``friction x twist_radius x f_z``, tangential rows as above); frames where
            that cannot be met are solved again with the lever between the feet (half the distance
            between the sole centres). None: the lever between the feet only; ``"profile"``
            (default): the robot profile's ``balance: twist_radius`` (none when it has none).
        torque_limits: the QP keeps the motor torque of every joint the contacts do not load (arms,
            head, waist: outside the chains from the base to the soles) within ``torque_margin`` x
            its motor's limit (:func:`ik.torque_limits.torque_limits`): the rigid-body torque plus
            the joint's own damping and dry friction from the URDF (:mod:`ik.joint_friction`),
            linearised per frame like the ZMP (:class:`ik.limits.TorqueLimit`); where the imitation
            asks for more, it gives way.
        leg_torque_limits: with ``torque_limits``, the joints the contacts load (the legs) too: on
            the frames that need it the QP carries the soles' wrenches as variables
            (:mod:`ik.contact_torque_limit`); False leaves the legs unbounded (the live stream, whose
            latency it would raise).
        torque_margin: fraction of each torque limit the plan may use; the rest is left to the
            servo's feedback (a position-controlled joint tracking the plan needs some torque
            beyond the feed-forward to correct its errors).
        load_share: the least fraction of the weight each foot must carry (0: off): the ZMP stays
            within (1 - 2 load_share) of the half-distance between the sole centres, across the
            feet, so neither foot is unloaded and slides.
        sole_projection: after each step, one Gauss-Newton correction (minimal-norm, joints kept
            inside their limits) puts the soles back on their placements, removing the
            second-order drift of the velocity integration.
        engine: ``"auto"`` (the compiled step, :mod:`ik.native`, when it is built and matches the
            installed Pinocchio; else Python), ``"native"`` (the compiled step or an error) or
            ``"python"`` (:mod:`ik.balance_step`). Both run the same algorithm; the tests hold them
            equal on real clips.
    """

    solver: str = "qp"
    lipm: LipmGains = field(default_factory=LipmGains)
    sole_gain: float = 1.0
    com_height_gain: float = 5.0
    posture_gain: float = 10.0
    base_gain: float = 4.0
    velocity_margin: float = 0.95
    base_weight: float = 1.0
    zmp_margin: float = 0.025
    zmp_iterations: int = 8
    friction: float = 0.7
    friction_model: str = "feet"
    cop_margin: float | str = "profile"
    twist_radius: float | str | None = "profile"
    torque_limits: bool = True
    leg_torque_limits: bool = True
    torque_margin: float = 0.8
    load_share: float = 0.0
    sole_projection: bool = True
    engine: str = "auto"
