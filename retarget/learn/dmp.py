"""Dynamical Movement Primitives (DMPs) for joint trajectories: fit, integrate, parameter vector, JSON.

One DMP per joint j, all sharing the movement duration ``tau`` (s) and one phase and gate. Time t
in seconds, t = 0 at the start; s = t / tau the normalised time. Per joint (angles in rad):

    tau * z' = k * (g_d(t) - y) - d * z + f(t)        (transformation system, critically damped)
    tau * y' = z
    f(t)     = gate(t) * a_j * sum_i psi_i(p(t)) w_ji / sum_i psi_i(p(t))

``g_d`` is the attractor: the goal ``g`` itself, or a *delayed goal* that moves from ``y0`` to ``g``
(tau * g_d' = alpha_g (g - g_d), g_d(0) = y0). ``psi_i`` are Gaussian basis functions of the phase
p(t); ``a_j`` is the forcing-term scale: ``g_j - y0_j`` (Ijspeert's goal scaling, so a new goal
rescales the shape), or a constant fixed when the DMP is fitted.

Two formulations (:data:`FORMULATIONS`):

``ijspeert2013`` (default; Ijspeert et al., Neural Computation 25, 2013)
    k = alpha_z beta_z with alpha_z = 25, beta_z = alpha_z / 4 (k = 156.25, d = 25); exponential
    phase p = x = exp(-alpha_x s), alpha_x = alpha_z / 3; gate = x (the forcing term fades out, so
    the motion ends on the goal); a_j = g_j - y0_j. Where a joint's fitted goal is (almost) its
    start (|g - y0| below 10 % of its range in the demonstration, or below ``min_amplitude``,
    default 1 mrad), the goal scale
    would make the forcing term vanish, so that joint's scale is fixed to its range instead (stored
    per joint as ``scale``). ``scaling="amplitude"`` fixes every joint's scale that way (DmpBbo's
    AMPLITUDE_SCALING): the forcing term is then linear in the parameters, which learning needs
    (see :mod:`retarget.learn.adaptation`).
``kulvicius2012`` (the variant the paper's authors used, DmpBbo's KULVICIUS_2012_JOINING)
    k = 100, d = 20; linear phase p = s (0 -> 1); delayed goal, alpha_g = 15; gate = a slowly
    decaying sigmoid 1 / (1 + exp(rate (s - inflection))) with rate 15, inflection 0.85, so the
    forcing term is still active at the end (gate(1) = 0.095) and the final posture depends on the
    weights as well as the goal; a_j = 1 (no scaling).

Integration is exact for a forcing term that is linear between samples (first-order hold on the
2-state linear system, matrix exponential), vectorised over joints and any leading batch of
parameter sets. Positions, velocities and accelerations come out at the sample times.

Parameter vector (:meth:`Dmp.parameters`): joint-major, per joint the N weights then the goal,
shape (J * (N + 1),); TALOS upper body, 18 joints x (20 + 1) = 378.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.linalg import expm

from retarget.errors import InputError, OptionError
from retarget.files import atomic_write_bytes

FORMAT = "humanoid-retarget/dmp"
SCALINGS = ("goal", "amplitude", "none")
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Formulation:
    """The constants of a DMP formulation (see the module docstring).

    Attributes:
        name: label stored in files.
        stiffness: k (1/s^2 once divided by tau^2); damping: d.
        phase: ``"exponential"`` (x = exp(-alpha_x s)) or ``"linear"`` (s).
        alpha_x: decay rate of the exponential phase (per unit normalised time).
        goal_alpha: rate of the delayed goal system, or None for a fixed attractor at the goal.
        gate: ``"phase"`` (gate = x) or ``"sigmoid"``.
        gate_rate, gate_inflection: the sigmoid gate 1 / (1 + exp(rate (s - inflection))).
        scaling: ``"goal"`` (a_j = g_j - y0_j), ``"amplitude"`` (a_j fixed at the fit: the joint's
            range in the demonstration) or ``"none"`` (a_j = 1).
        basis_overlap: height at which neighbouring basis functions intersect (0 < h < 1).
    """

    name: str
    stiffness: float
    damping: float
    phase: str
    alpha_x: float = 0.0
    goal_alpha: float | None = None
    gate: str = "phase"
    gate_rate: float = 15.0
    gate_inflection: float = 0.85
    scaling: str = "goal"
    basis_overlap: float = 0.5

    def __post_init__(self):
        if self.phase not in ("exponential", "linear"):
            raise OptionError(f"DMP phase must be exponential or linear, got {self.phase!r}")
        if self.gate not in ("phase", "sigmoid"):
            raise OptionError(f"DMP gate must be phase or sigmoid, got {self.gate!r}")
        if self.scaling not in SCALINGS:
            raise OptionError(f"DMP scaling must be one of {', '.join(SCALINGS)}, got {self.scaling!r}")
        if not 0.0 < self.basis_overlap < 1.0:
            raise OptionError(f"basis_overlap must be in (0, 1), got {self.basis_overlap}")

    # -- time functions, all of the normalised time s (array) -----------------------------------
    def phase_of(self, s: np.ndarray) -> np.ndarray:
        """Phase p(s): exp(-alpha_x s) or s."""
        return np.exp(-self.alpha_x * s) if self.phase == "exponential" else np.asarray(s, dtype=float)

    def gate_of(self, s: np.ndarray) -> np.ndarray:
        """Gate of the forcing term at normalised times s."""
        if self.gate == "phase":
            return self.phase_of(s)
        return 1.0 / (1.0 + np.exp(self.gate_rate * (np.asarray(s, dtype=float) - self.gate_inflection)))

    def goal_decay(self, s: np.ndarray) -> np.ndarray:
        """e(s) with g_d = g + (y0 - g) e(s): exp(-alpha_g s), or zeros without a goal system."""
        s = np.asarray(s, dtype=float)
        return np.zeros_like(s) if self.goal_alpha is None else np.exp(-self.goal_alpha * s)

    def basis(self, n_basis: int) -> tuple[np.ndarray, np.ndarray]:
        """Centres (N,) and widths (N,) of the Gaussians psi_i(p) = exp(-h_i (p - c_i)^2).

        Centres are equally spaced in normalised time over [0, 1]; each width makes a basis function
        meet its neighbour at height ``basis_overlap``.
        """
        if n_basis < 1:
            raise OptionError(f"a DMP needs at least one basis function, got {n_basis}")
        centres = self.phase_of(np.linspace(0.0, 1.0, n_basis))
        if n_basis == 1:
            return centres, np.array([1.0])
        gaps = np.abs(np.diff(centres))
        gaps = np.append(gaps, gaps[-1])
        widths = -np.log(self.basis_overlap) / (0.5 * gaps) ** 2
        return centres, widths


IJSPEERT_2013 = Formulation(name="ijspeert2013", stiffness=25.0 * 25.0 / 4.0, damping=25.0,
                            phase="exponential",
                            alpha_x=25.0 / 3.0, goal_alpha=None, gate="phase", scaling="goal")
KULVICIUS_2012 = Formulation(name="kulvicius2012", stiffness=100.0, damping=20.0, phase="linear",
                             goal_alpha=15.0,
                             gate="sigmoid", gate_rate=15.0, gate_inflection=0.85, scaling="none")
FORMULATIONS = {"ijspeert2013": IJSPEERT_2013, "kulvicius2012": KULVICIUS_2012}
ALIASES = {"ijspeert": "ijspeert2013", "variant": "kulvicius2012", "dmpbbo": "kulvicius2012"}


def formulation(name: str | Formulation) -> Formulation:
    """A formulation by name (``ijspeert2013``/``ijspeert``, ``kulvicius2012``/``variant``)."""
    if isinstance(name, Formulation):
        return name
    key = ALIASES.get(name, name)
    if key not in FORMULATIONS:
        raise OptionError(f"unknown DMP formulation {name!r} (use {', '.join(FORMULATIONS)})")
    return FORMULATIONS[key]


@dataclass(frozen=True)
class Rollout:
    """An integrated DMP: times (T,) s; positions, velocities, accelerations (..., T, J) in rad, rad/s,
    rad/s^2."""

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray


@dataclass
class Dmp:
    """DMPs for J joints sharing duration and phase.

    Attributes:
        formulation: the constants.
        joint_names: (J,) names.
        tau: duration, s.
        y0: (J,) start positions, rad; yd0: (J,) start velocities, rad/s.
        goal: (J,) goals, rad.
        weights: (J, N) forcing-term weights (units of rad: the forcing term is tau^2 times an
            acceleration).
        scale: (J,) fixed forcing-term scale per joint, or NaN where the scale is g - y0.
    """

    formulation: Formulation
    joint_names: list[str]
    tau: float
    y0: np.ndarray
    goal: np.ndarray
    weights: np.ndarray
    scale: np.ndarray
    yd0: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self):
        self.y0 = np.asarray(self.y0, dtype=float)
        self.goal = np.asarray(self.goal, dtype=float)
        self.weights = np.atleast_2d(np.asarray(self.weights, dtype=float))
        self.scale = np.asarray(self.scale, dtype=float)
        self.yd0 = np.zeros_like(self.y0) if self.yd0 is None else np.asarray(self.yd0, dtype=float)
        j = len(self.joint_names)
        if any(a.shape != (j,) for a in (self.y0, self.goal, self.scale, self.yd0)):
            raise OptionError(f"DMP arrays must have one entry per joint ({j})")
        if self.weights.shape[0] != j:
            raise OptionError(f"DMP weights must be (J, N) with J = {j}, got {self.weights.shape}")
        if not self.tau > 0:
            raise OptionError(f"DMP duration must be > 0, got {self.tau}")

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def n_basis(self) -> int:
        return int(self.weights.shape[1])

    @property
    def n_parameters(self) -> int:
        return self.n_joints * (self.n_basis + 1)

    # -- parameter vector --------------------------------------------------------------------------
    def parameters(self) -> np.ndarray:
        """theta (J * (N + 1),): per joint its N weights then its goal."""
        return np.hstack([self.weights, self.goal[:, None]]).ravel()

    def split(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Weights (..., J, N) and goals (..., J) of parameter vectors theta (..., J * (N + 1))."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-1] != self.n_parameters:
            raise OptionError(f"expected {self.n_parameters} DMP parameters, got {theta.shape[-1]}")
        block = theta.reshape(theta.shape[:-1] + (self.n_joints, self.n_basis + 1))
        return block[..., :-1], block[..., -1]

    def with_parameters(self, theta: np.ndarray) -> Dmp:
        """A copy with weights and goals from the parameter vector (J * (N + 1),)."""
        weights, goal = self.split(theta)
        return replace(self, weights=weights.copy(), goal=goal.copy())

    def goal_mask(self) -> np.ndarray:
        """(P,) True where the parameter is a goal."""
        mask = np.zeros((self.n_joints, self.n_basis + 1), dtype=bool)
        mask[:, -1] = True
        return mask.ravel()

    # -- integration -------------------------------------------------------------------------------
    def times(self, fps: float, duration: float | None = None) -> np.ndarray:
        """Uniform sample times 0 .. duration (default tau), the step as close to 1 / fps as divides it."""
        duration = self.tau if duration is None else float(duration)
        n = int(round(duration * fps)) + 1
        return np.linspace(0.0, duration, max(n, 2))

    def forcing_scale(self, goal: np.ndarray) -> np.ndarray:
        """a_j (..., J) for goals (..., J)."""
        live = goal - self.y0
        return np.where(np.isnan(self.scale), live, np.nan_to_num(self.scale))

    def integrate(self, times: np.ndarray, theta: np.ndarray | None = None) -> Rollout:
        """Integrate at uniform times (T,) from t = 0, for this DMP or for parameter vectors.

        Args:
            times: (T,) uniform, times[0] = 0, s; they may run past tau.
            theta: (..., P) parameter vectors (default: this DMP's own).

        Returns:
            :class:`Rollout` with arrays (..., T, J).
        """
        if theta is None:
            weights, goal = self.weights, self.goal
        else:
            weights, goal = self.split(theta)
        return integrate(self.formulation, self.tau, self.y0, self.yd0, goal, weights,
                         self.forcing_scale(goal), times)

    def rollout(self, fps: float, theta: np.ndarray | None = None) -> Rollout:
        """Integrate over 0 .. tau at (about) ``fps`` samples per second."""
        return self.integrate(self.times(fps), theta)

    def weight_sensitivity(self, times: np.ndarray) -> np.ndarray:
        """(J, N): the largest |change of y| (rad) over ``times`` per unit change of each weight.

        The forcing term is linear in the weights, so this is exact for a weight step of any size
        (for the current goal); used to scale exploration noise so that every parameter moves the
        joint by a comparable angle.
        """
        n = self.n_basis
        probe = np.zeros((n, self.n_joints, n))
        probe[np.arange(n), :, np.arange(n)] = 1.0
        scale = self.forcing_scale(self.goal)
        base = integrate(self.formulation, self.tau, self.y0, self.yd0, self.goal,
                         np.zeros_like(self.weights), scale, times).positions
        moved = integrate(self.formulation, self.tau, self.y0, self.yd0, self.goal, probe, scale,
                          times).positions
        return np.abs(moved - base).max(axis=-2).T  # (N, J) -> (J, N)

    # -- JSON -----------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT, "format_version": FORMAT_VERSION, "formulation": asdict(self.formulation),
            "tau": float(self.tau), "n_basis": self.n_basis,
            "joints": [{"name": n, "y0": float(self.y0[j]), "yd0": float(self.yd0[j]),
                        "goal": float(self.goal[j]),
                        "scale": None if np.isnan(self.scale[j]) else float(self.scale[j]),
                        "weights": [float(w) for w in self.weights[j]]}
                       for j, n in enumerate(self.joint_names)],
        }

    def save(self, path: str | Path, extra: dict[str, Any] | None = None) -> Path:
        """Write the DMP as JSON (atomically); ``extra`` goes under the key ``"metadata"``."""
        doc = self.to_dict()
        if extra:
            doc["metadata"] = extra
        path = Path(path)
        atomic_write_bytes(path, (json.dumps(doc, indent=1) + "\n").encode())
        return path


def dmp_from_dict(doc: dict[str, Any], source: str | Path | None = None) -> Dmp:
    """The DMP a :meth:`Dmp.to_dict` document describes."""
    try:
        if doc.get("format") != FORMAT:
            raise InputError(source, None,
                             f"not a DMP file (format {doc.get('format')!r}, expected {FORMAT!r})")
        form = Formulation(**doc["formulation"])
        joints = doc["joints"]
        return Dmp(
            formulation=form, joint_names=[str(j["name"]) for j in joints], tau=float(doc["tau"]),
            y0=np.array([j["y0"] for j in joints], dtype=float),
            goal=np.array([j["goal"] for j in joints], dtype=float),
            weights=np.array([j["weights"] for j in joints], dtype=float).reshape(len(joints),
                                                                                  int(doc["n_basis"])),
            scale=np.array([np.nan if j.get("scale") is None else j["scale"] for j in joints], dtype=float),
            yd0=np.array([j.get("yd0", 0.0) for j in joints], dtype=float))
    except InputError:
        raise
    except (KeyError, TypeError, ValueError, OptionError) as exc:
        raise InputError(source, None, f"malformed DMP file ({type(exc).__name__}: {exc})") from None


def load_dmp(path: str | Path) -> Dmp:
    """Read a DMP JSON file written by :meth:`Dmp.save`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, None, "no such file")
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(path, None, f"cannot read DMP JSON ({exc})") from None
    return dmp_from_dict(doc, path)


# ------------------------------------------------------------------------------------------------
def normalised_basis(form: Formulation, s: np.ndarray, n_basis: int) -> np.ndarray:
    """psi_i / sum_j psi_j (T, N) at normalised times s (T,), computed stably (also far past s = 1)."""
    centres, widths = form.basis(n_basis)
    exponent = -widths * (form.phase_of(np.asarray(s, dtype=float))[:, None] - centres) ** 2
    psi = np.exp(exponent - exponent.max(axis=1, keepdims=True))
    return psi / psi.sum(axis=1, keepdims=True)


@lru_cache(maxsize=64)
def _discretise(form: Formulation, tau: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold step of x = [y, z]: x+ = F x + G0 u_k + G1 (u_{k+1} - u_k).

    Continuous system: y' = z / tau, z' = (-k y - d z + u) / tau, u = k g_d + f.
    """
    a = np.array([[0.0, 1.0 / tau], [-form.stiffness / tau, -form.damping / tau]])
    b = np.array([0.0, 1.0 / tau])
    m = np.zeros((4, 4))
    m[:2, :2] = a * dt
    m[:2, 2] = b * dt
    m[2, 3] = 1.0
    e = expm(m)
    return e[:2, :2], e[:2, 2], e[:2, 3]


def integrate(form: Formulation, tau: float, y0: np.ndarray, yd0: np.ndarray, goal: np.ndarray,
              weights: np.ndarray, scale: np.ndarray, times: np.ndarray) -> Rollout:
    """Integrate DMPs (pure function; see :meth:`Dmp.integrate`).

    Args:
        y0, yd0: (J,) start position and velocity.
        goal: (..., J); weights: (..., J, N); scale: (..., J) forcing-term scale a_j.
        times: (T,) uniform, starting at 0, s.

    Returns:
        :class:`Rollout` with (B..., T, J) arrays, B... the broadcast batch shape of the inputs.
    """
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or len(times) < 2 or abs(times[0]) > 1e-12:
        raise OptionError("DMP integration needs at least two sample times starting at 0")
    dt = float(times[1] - times[0])
    if not dt > 0 or np.max(np.abs(np.diff(times) - dt)) > 1e-9 * max(1.0, times[-1]):
        raise OptionError("DMP integration needs uniform, increasing sample times")
    goal = np.asarray(goal, dtype=float)
    weights = np.asarray(weights, dtype=float)
    batch = np.broadcast_shapes(goal.shape[:-1], weights.shape[:-2], np.shape(scale)[:-1])
    n_joints = len(y0)
    s = times / tau
    basis = normalised_basis(form, s, weights.shape[-1])               # (T, N)
    gate = form.gate_of(s)                                             # (T,)
    decay = form.goal_decay(s)                                         # (T,)
    # forcing term and attractor, flattened to (T, M) with M = prod(B...) * J
    shape = batch + (n_joints,)
    w = np.broadcast_to(weights, shape + (weights.shape[-1],)).reshape(-1, weights.shape[-1])   # (M, N)
    amp = np.broadcast_to(scale, shape).reshape(-1)
    forcing = (basis @ w.T) * (gate[:, None] * amp)                     # (T, M)
    g = np.broadcast_to(goal, shape).reshape(-1)
    start = np.broadcast_to(np.asarray(y0, dtype=float), shape).reshape(-1)
    u = form.stiffness * (g + (start - g) * decay[:, None]) + forcing   # (T, M)
    step, g0, g1 = _discretise(form, tau, dt)
    du = np.diff(u, axis=0)
    drive_y = g0[0] * u[:-1] + g1[0] * du
    drive_z = g0[1] * u[:-1] + g1[1] * du
    n = len(times)
    ys = np.empty((n, len(g)))
    zs = np.empty((n, len(g)))
    y = start.copy()
    z = tau * np.broadcast_to(np.asarray(yd0, dtype=float), shape).reshape(-1)
    ys[0], zs[0] = y, z
    (f00, f01), (f10, f11) = step
    for k in range(n - 1):
        y, z = f00 * y + f01 * z + drive_y[k], f10 * y + f11 * z + drive_z[k]
        ys[k + 1], zs[k + 1] = y, z
    acc = (u - form.stiffness * ys - form.damping * zs) / tau**2

    def unflatten(a: np.ndarray) -> np.ndarray:                        # (T, M) -> (B..., T, J)
        return np.moveaxis(a.reshape((n,) + shape), 0, -2)

    return Rollout(times=times, positions=unflatten(ys), velocities=unflatten(zs / tau),
                   accelerations=unflatten(acc))


# ------------------------------------------------------------------------------------------------
def fit(positions: np.ndarray, times: np.ndarray, joint_names: list[str] | None = None,
        n_basis: int = 20, form: str | Formulation = "ijspeert2013", method: str = "batch",
        velocities: np.ndarray | None = None, regularisation: float = 1e-9,
        min_amplitude: float = 1e-3) -> Dmp:
    """Fit DMPs to a sampled joint trajectory.

    Args:
        positions: (T, J) joint angles, rad, at ``times``.
        times: (T,) increasing sample times, s (shifted so that the first is 0).
        joint_names: (J,) names (default ``joint_0``...).
        n_basis: Gaussians per joint.
        form: formulation (name or :class:`Formulation`).
        method: ``"batch"`` (least squares over all samples, all basis functions jointly) or
            ``"lwr"`` (locally weighted regression, one weighted least-squares fit per basis function).
        velocities: (T, J) rad/s; default from a cubic spline of the positions (accelerations always are).
        regularisation: ridge factor of the batch fit, relative to the mean diagonal of the normal matrix.
        min_amplitude: with goal scaling, joints whose |g - y0| is below this (rad) or below 10 % of
            their range get a fixed forcing-term scale (their range) instead.

    Returns:
        The :class:`Dmp`: tau = duration, y0 and goal = first and last sample, weights fitted to the
        forcing term the demonstration needs, f = tau^2 y'' + d tau y' - k (g_d - y).
    """
    form = formulation(form)
    positions = np.asarray(positions, dtype=float)
    if positions.ndim == 1:
        positions = positions[:, None]
    times = np.asarray(times, dtype=float) - float(times[0])
    n, n_joints = positions.shape
    if len(times) != n or n < 4:
        raise OptionError("a DMP fit needs at least 4 samples with one time each "
                          f"(got {n} samples, {len(times)} times)")
    if not np.all(np.isfinite(positions)):
        raise OptionError("a DMP fit needs finite joint positions")
    if method not in ("batch", "lwr"):
        raise OptionError(f"DMP fit method must be batch or lwr, got {method!r}")
    names = list(joint_names) if joint_names is not None else [f"joint_{j}" for j in range(n_joints)]
    tau = float(times[-1])
    spline = CubicSpline(times, positions, axis=0)
    vel = spline(times, 1) if velocities is None else np.asarray(velocities, dtype=float)
    acc = spline(times, 2)
    y0, goal = positions[0].copy(), positions[-1].copy()
    if form.scaling == "goal":
        span = np.ptp(positions, axis=0)
        dead = np.abs(goal - y0) < np.maximum(0.1 * span, min_amplitude)
        scale = np.where(dead, np.maximum(span, 1e-3), np.nan)
    elif form.scaling == "amplitude":
        scale = np.maximum(np.ptp(positions, axis=0), 1e-3)
    else:
        scale = np.ones(n_joints)
    s = times / tau
    attractor = goal + (y0 - goal) * form.goal_decay(s)[:, None]
    target = tau**2 * acc + form.damping * tau * vel - form.stiffness * (attractor - positions)   # (T, J)
    centres, widths = form.basis(n_basis)
    psi = np.exp(-widths * (form.phase_of(s)[:, None] - centres) ** 2)
    basis = normalised_basis(form, s, n_basis)
    gate = form.gate_of(s)
    amp = np.where(np.isnan(scale), goal - y0, scale)
    weights = np.zeros((n_joints, n_basis))
    for j in range(n_joints):
        regressor = gate * amp[j]                                       # (T,)
        if method == "batch":
            design = basis * regressor[:, None]
            normal = design.T @ design
            ridge = regularisation * max(np.trace(normal) / n_basis, 1e-12)
            weights[j] = np.linalg.solve(normal + ridge * np.eye(n_basis), design.T @ target[:, j])
        else:
            num = psi.T @ (regressor * target[:, j])
            den = psi.T @ (regressor**2)
            weights[j] = num / np.maximum(den, 1e-12)
    return Dmp(formulation=form, joint_names=names, tau=tau, y0=y0, goal=goal, weights=weights, scale=scale,
               yd0=vel[0].copy())
