"""LIPM balance controller: ZMP P-control towards the support-polygon centre, reference CoM dynamics.

The paper's law (Savevska & Ude 2024, eq. 1-6), horizontal axes x and y alike:

    x_zmp_ref'  = gamma (x_csp - x_zmp)            (P-control of the reference ZMP, integrated)
    x_com_ref'' = w2 (x_com - x_zmp_ref)            (LIPM, w2 = g / z_c: omega squared)

integrated to the CoM velocity reference for the inverse kinematics. Taken alone this loop does not
hold the CoM: once the robot realises x_com'' the measured ZMP equals x_zmp_ref, so nothing feeds
x_com back and the pendulum diverges at rate omega (a constant ZMP under a LIPM is an unstable
equilibrium). The controller therefore places the reference ZMP with divergent-component-of-motion
(capture point) feedback, xi = x_com + x_com' / omega:

    x_zmp_ref = xi + (k_xi / omega) (xi - x_target),   x_target = x_csp + e,   e' = gamma (x_csp - x_zmp)

so the CoM obeys x_com'' = w2 (x_com - x_zmp_ref) with closed-loop poles -omega and -k_xi (stable),
and the paper's integral P-control on the measured (multibody) ZMP shifts the CoM target until the
measured ZMP sits on the polygon centre, removing the offset that arm motion and angular momentum
cause. With ``k_xi = 0`` and the integral term alone this reduces to the paper's structure.

Gains (:class:`LipmGains`; how the defaults were chosen: docs/balance.md):
* ``gamma`` = 0.5 1/s: ZMP integral gain (time constant 2 s). The measured ZMP arrives one frame
  late (it needs the next configuration for its acceleration), so a brisk integral destabilises
  the loop;
* ``k_xi`` = 4.0 1/s: DCM convergence rate (time constant 0.25 s);
* ``com_height``: z_c, the standing CoM height (m), from the robot; ``variable_height`` uses
  w2 = (z_com'' + g) / (z_com - z_ground) instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from stabiliser.errors import OptionError
from stabiliser.zmp import GRAVITY


@dataclass
class LipmGains:
    """ZMP integral gain gamma (1/s), DCM gain k_xi (1/s), integral clamp (m)."""

    gamma: float = 0.5
    k_xi: float = 4.0
    integral_limit: float = 0.05
    variable_height: bool = False

    def __post_init__(self) -> None:
        if self.gamma < 0 or self.k_xi < 0 or self.integral_limit < 0:
            raise OptionError(f"LIPM gains must be >= 0, got gamma={self.gamma}, k_xi={self.k_xi}")


class LipmStep(NamedTuple):
    """One :meth:`LipmController.step`: the CoM velocity reference (2,) m/s for the next frame and
    the reference CoM acceleration (2,) m/s^2 (x, y, world)."""

    com_velocity: np.ndarray
    com_acceleration: np.ndarray


@dataclass
class LipmController:
    """Discrete-time balance controller; one :meth:`step` per frame.

    Attributes:
        centre: (2,) support-polygon centre x_csp, m.
        com_height: z_c above the ground, m.
        dt: frame period, s.
    """

    centre: np.ndarray
    com_height: float
    dt: float
    gains: LipmGains = field(default_factory=LipmGains)
    z_ground: float = 0.0
    integral: np.ndarray = field(default_factory=lambda: np.zeros(2))
    zmp_ref: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        if self.com_height <= 0:
            raise OptionError(f"CoM height must be positive, got {self.com_height}")
        self.centre = np.asarray(self.centre, dtype=float)
        self.zmp_ref = self.centre.copy()

    def w2(self, com: np.ndarray, com_acc_z: float = 0.0) -> float:
        if self.gains.variable_height:
            return (com_acc_z + GRAVITY) / max(com[2] - self.z_ground, 1e-3)
        return GRAVITY / self.com_height

    def step(self, com: np.ndarray, com_vel: np.ndarray, zmp_measured: np.ndarray | None,
             com_acc_z: float = 0.0) -> LipmStep:
        """Advance one frame.

        Args:
            com: (3,) current CoM, m.  com_vel: (3,) its velocity, m/s.
            zmp_measured: (2,) latest measured (multibody) ZMP, or None before one is known.

        Returns:
            the CoM velocity and acceleration references (:class:`LipmStep`).
        """
        g = self.gains
        w2 = self.w2(com, com_acc_z)
        omega = np.sqrt(w2)
        if zmp_measured is not None and g.gamma > 0:
            self.integral += g.gamma * (self.centre - zmp_measured) * self.dt
            self.integral = np.clip(self.integral, -g.integral_limit, g.integral_limit)
        target = self.centre + self.integral
        xi = com[:2] + com_vel[:2] / omega
        self.zmp_ref = xi + (g.k_xi / omega) * (xi - target)
        acc = w2 * (com[:2] - self.zmp_ref)
        return LipmStep(com_vel[:2] + acc * self.dt, acc)
