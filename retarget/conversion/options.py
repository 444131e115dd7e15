"""The options of a conversion, checked before any work starts."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ik.balance import BalanceOptions
from retarget.errors import OptionError
from retarget.limiter import DEFAULT_MARGIN, DEFAULT_VELOCITY_FACTOR, DEFAULT_ZONE
from retarget.smoothing import DEFAULT_MEASUREMENT_STD
from stabiliser.lipm import LipmGains

__all__ = ["CHUNK_FRAMES", "ConvertOptions", "balance_options", "make_options"]

#: Frames per chunk of the bounded-memory stages (mapping, smoothing, limiting, balance, evaluation).
CHUNK_FRAMES = 8192


@dataclass
class ConvertOptions:
    """Options of :func:`convert` (defaults are the documented ones).

    Attributes:
        solver: ``"qp"`` (default: limits by construction) or ``"pinv"`` (the paper's eq. 13).
        stabilise: run the balance stage; False gives the kinematic result (base placed so the lower
            sole rests on z = 0).
        calibration: ``"auto"`` (a T-pose frame at the start if there is one, else the first frame),
            ``"first"``, ``"tpose"`` or a frame index.
        smoothing: ``"offline"`` (Kalman + RTS) or ``"causal"``; kalman_model ``"cv"`` or ``"ca"``.
        measurement_std: Kalman measurement noise, rad.
        velocity_factor: limiter speed = this x URDF velocity limit.
        limit_zone: limiter deceleration zone, rad.  limit_margin: rad inside the URDF limits.
        lead_in: seconds of blend from the standing configuration into the first captured posture.
        output_fps: the trajectory's rate (default: the capture's). The capture is resampled first
            (positions linearly, orientations by slerp), so every stage runs at this rate; robot
            controllers usually want 100 Hz or more, and fast motion captured at 30 fps is tracked
            and balanced more accurately at a higher rate.
        lead_out: seconds the last captured posture is held at the end, so the robot comes to rest
            (a trajectory that stops mid-motion cannot be played to its end balanced).
        gamma, k_xi: stabiliser gains (1/s); variable_height: LIPM with variable CoM height.
        stepping: ``"auto"`` (default): when the person steps and ``stabilise`` is off, the robot
            steps too (:mod:`retarget.conversion.kinematic_stepping`: the person's footsteps, the
            stance soles fixed, the legs imitated); with the balance stage on, a stepping clip still
            holds both feet (balancing through contact changes is not built yet). ``"off"``: a
            stepping clip holds the legs at the standing posture in either case.
    """

    solver: str = "qp"
    stabilise: bool = True
    calibration: str | int = "auto"
    smoothing: str = "offline"
    kalman_model: str = "cv"
    measurement_std: float = DEFAULT_MEASUREMENT_STD
    velocity_factor: float = DEFAULT_VELOCITY_FACTOR
    limit_zone: float = DEFAULT_ZONE
    limit_margin: float = DEFAULT_MARGIN
    lead_in: float = 1.0
    lead_out: float = 0.5
    output_fps: float | None = None
    gamma: float = 0.5
    k_xi: float = 4.0
    variable_height: bool = False
    stepping: str = "auto"

    def validate(self) -> None:
        if self.solver not in ("qp", "pinv"):
            raise OptionError(f"unknown solver {self.solver!r} (use qp or pinv)")
        if self.smoothing not in ("offline", "causal"):
            raise OptionError(f"unknown smoothing {self.smoothing!r} (use offline or causal)")
        if self.stepping not in ("auto", "off"):
            raise OptionError(f"unknown stepping mode {self.stepping!r} (use auto or off)")
        if self.kalman_model not in ("cv", "ca"):
            raise OptionError(f"unknown Kalman model {self.kalman_model!r} (use cv or ca)")
        if not self.lead_in >= 0:
            raise OptionError(f"lead-in must be >= 0 s, got {self.lead_in}")
        if self.output_fps is not None and not (np.isfinite(self.output_fps)
                                                and 1.0 <= self.output_fps <= 2000.0):
            raise OptionError(f"output fps must be between 1 and 2000, got {self.output_fps}")
        if not self.lead_out >= 0:
            raise OptionError(f"lead-out must be >= 0 s, got {self.lead_out}")
        if not self.measurement_std > 0:
            raise OptionError(f"measurement noise must be > 0, got {self.measurement_std}")
        if not 0 < self.velocity_factor <= 1:
            raise OptionError(f"velocity factor must be in (0, 1], got {self.velocity_factor}")
        if not self.limit_zone > 0:
            raise OptionError(f"limit zone must be > 0 rad, got {self.limit_zone}")
        if self.gamma < 0 or self.k_xi < 0:
            raise OptionError("stabiliser gains must be >= 0")


def make_options(options: dict) -> ConvertOptions:
    """:class:`ConvertOptions` from keyword options, checked (an unknown or impossible one raises
    :class:`retarget.errors.OptionError`)."""
    try:
        opts = ConvertOptions(**options)
    except TypeError as exc:
        raise OptionError(str(exc)) from None
    opts.validate()
    return opts


def balance_options(opts: ConvertOptions, engine: str = "auto") -> BalanceOptions:
    """The balance stage's options for a conversion; ``engine``: which implementation of the balance
    step runs it (:data:`ik.balance_options.ENGINES`; the same result, so not a conversion option)."""
    return BalanceOptions(solver=opts.solver,
                          lipm=LipmGains(opts.gamma, opts.k_xi, variable_height=opts.variable_height),
                          engine=engine)
