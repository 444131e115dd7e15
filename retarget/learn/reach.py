"""Reaching with balance: learn a stabilised demonstration's upper-body DMPs towards a new hand goal.

:func:`learn_reach` runs PI^BB-CMA (:mod:`retarget.learn.pibb`) on a :class:`ReachingTask`
(:mod:`retarget.learn.task`), by default from its warm start (:mod:`retarget.learn.adaptation`),
with the initial exploration shaped by the effector's Jacobian (:mod:`retarget.learn.exploration`),
and returns the history, the learnt parameters and the learnt trajectory. The task's names are
importable from here too. Design notes: ``docs/learning.md``.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from retarget.learn.dmp import Dmp
from retarget.learn.evaluation import Evaluation
from retarget.learn.pibb import History, PibbOptions, first_lasting, optimise
from retarget.learn.selection import EFFECTORS, JOINT_SETS, effector_frame, select_joints
from retarget.learn.task import LOWER_BODY_MODES, ReachingTask, ReachOptions
from retarget.trajectory import Trajectory

__all__ = ["EFFECTORS", "JOINT_SETS", "LOWER_BODY_MODES", "Evaluation", "ReachOptions", "ReachResult",
           "ReachingTask", "effector_frame", "learn_reach", "select_joints", "tolerance_update"]


@dataclass
class ReachResult:
    """A learning run: the task, the PI^BB history, the final parameters (P,), their figures
    (:meth:`ReachingTask.report`), the learnt trajectory, the run's wall time (s) and the first
    update within the reaching tolerances (:func:`tolerance_update`)."""

    task: ReachingTask
    history: History
    theta: np.ndarray
    final: dict[str, Any]
    trajectory: Trajectory
    seconds: float
    converged_update: int | None = None

    def learnt_dmp(self) -> Dmp:
        """The task's DMPs with the learnt parameters."""
        return self.task.dmp.with_parameters(self.theta)


def tolerance_update(history: History, position_mm: float = 5.0, orientation_rad: float = 0.02) -> int | None:
    """First update from which the mean stays within the reaching tolerances with the ZMP inside, or None."""
    ok = np.array([i.get("position_error_mm", np.inf) <= position_mm
                   and i.get("orientation_error_rad", np.inf) <= orientation_rad
                   and i.get("zmp_inside", False) for i in history.mean_info])
    return first_lasting(ok)


def learn_reach(task: ReachingTask, options: PibbOptions | None = None, seed: int = 0,
                warm_start: bool = True, callback=None) -> ReachResult:
    """Run PI^BB-CMA on a reaching task.

    Args:
        task: the task.
        options: PI^BB settings (default: 150 updates, 30 rollouts, h = 10, lambda = 0.3); goal
            bounds default to the task's (joint limits).
        seed: seed of the numpy Generator (the whole run is reproducible from it).
        warm_start: start from :meth:`ReachingTask.warm_start` (the demonstration's DMPs adapted to
            the new goal pose) instead of the demonstration's own parameters (the paper's start).
        callback: called with (update, history) after every update.
    """
    opts = options or PibbOptions()
    if opts.lower is None and opts.upper is None:
        lower, upper = task.parameter_bounds()
        opts = replace(opts, lower=lower, upper=upper)
    started = time.perf_counter()
    demo_figures = task.report(task.initial_parameters())[1]
    start = task.warm_start() if warm_start else task.initial_parameters()
    history = optimise(task.cost, start, task.initial_covariance(start), opts,
                       rng=np.random.default_rng(seed), evaluate_mean=task.report, callback=callback)
    seconds = time.perf_counter() - started
    theta = history.final
    final = history.mean_info[-1]
    conv = tolerance_update(history)
    meta = {
        "source": task.demo.metadata.get("source"), "tool": "humanoid-retarget learn reach",
        "learning": {"seed": seed, "updates": opts.n_updates, "rollouts": opts.n_samples,
                     "eliteness": opts.eliteness,
                     "covariance_rate": opts.covariance_rate, "diagonal": opts.diagonal, "seconds": seconds,
                     "converged_update": conv, "weights": task.weights.as_dict(), "warm_start": warm_start,
                     "demonstration": demo_figures,
                     "options": {k: v for k, v in asdict(task.options).items() if k != "weights"},
                     "initial": history.mean_info[0], "final": final},
    }
    traj = task.trajectory(theta, meta)
    return ReachResult(task=task, history=history, theta=theta, final=final, trajectory=traj, seconds=seconds,
                       converged_update=conv)
