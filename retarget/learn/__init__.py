"""Learning stage: stabilised demonstrations -> DMPs -> PI^BB -> precise, balanced reaching motions.

Method: Savevska & Ude, Appl. Sci. 2024, 14(1), 39, sections 3-4; ``shared/design/method.md`` section 5;
design notes: ``docs/learning.md``.

Modules (one concept each):

* :mod:`retarget.learn.dmp` -- Dynamical Movement Primitives: fit, integrate, parameter vector, JSON.
* :mod:`retarget.learn.pibb` -- PI^BB with covariance adaptation, generic over a batched cost.
* :mod:`retarget.learn.dtw` -- dynamic time warping distance.
* :mod:`retarget.learn.cost` -- the paper's cost terms (eq. 14-21) as pure functions.
* :mod:`retarget.learn.selection` -- the learnt joint sets and the effector frames.
* :mod:`retarget.learn.demonstration` -- the demonstration on the rollout time grid.
* :mod:`retarget.learn.task` -- the reaching-with-balance task: settings and set-up.
* :mod:`retarget.learn.motion` -- what a rollout moves: DMP joints into a held (balanced) lower body.
* :mod:`retarget.learn.evaluation` -- rollouts and their cost (multibody ZMP, effector pose).
* :mod:`retarget.learn.exploration` -- the initial exploration covariance.
* :mod:`retarget.learn.adaptation` -- the warm start: the DMPs adapted to the new goal pose.
* :mod:`retarget.learn.summary` -- the summary of a learnt trajectory.
* :mod:`retarget.learn.reach` -- :func:`~retarget.learn.reach.learn_reach`: PI^BB on a reaching task.
* :mod:`retarget.learn.sweep` -- grid search over cost weights, in parallel processes.
* :mod:`retarget.learn.plots` -- figures 5, 6 and 11 of the paper as PNG files.
* :mod:`retarget.learn.cli` -- ``retarget dmp``, ``retarget learn reach``, ``retarget learn sweep``.

Typical use::

    import retarget
    from ik.robot import load_robot
    from retarget.learn.reach import ReachingTask, learn_reach

    demo = retarget.load_trajectory("raise_talos.npz")
    task = ReachingTask(load_robot("talos"), demo, goal_offset=[0.05, 0.0, 0.0])
    result = learn_reach(task, seed=0)
    result.trajectory.save("reach_talos.npz")
"""

from retarget.learn.cost import CostWeights
from retarget.learn.dmp import Dmp, fit, load_dmp
from retarget.learn.pibb import PibbOptions, optimise

__all__ = ["CostWeights", "Dmp", "PibbOptions", "fit", "load_dmp", "optimise"]
