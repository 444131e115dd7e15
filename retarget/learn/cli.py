"""Command line of the learning stage: ``retarget dmp``, ``retarget learn reach``, ``retarget learn sweep``.

Each command is a pair ``add_<name>_arguments(parser)`` / ``run_<name>(args) -> int`` (exit code);
:data:`COMMANDS` lists them by their command words, for the ``retarget`` entry point to wire in.
Errors a user can cause raise :class:`retarget.errors.RetargetError` subclasses (one-line messages).
``python -m retarget.learn.cli ...`` runs them on their own.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

from retarget.cli.learn_arguments import add_dmp_arguments, add_reach_arguments, add_sweep_arguments
from retarget.errors import OptionError, RetargetError
from retarget.files import atomic_write_bytes
from retarget.learn.cost import CostWeights
from retarget.learn.dmp import fit
from retarget.learn.pibb import PibbOptions
from retarget.learn.plots import plot_learning, plot_motion, plot_sweep
from retarget.learn.reach import ReachingTask, ReachOptions, learn_reach, select_joints
from retarget.learn.sweep import make_runs, parse_values, table
from retarget.learn.sweep import run_sweep as run_grid
from retarget.robot_record import robot_for, robot_record
from retarget.trajectory import load_trajectory


def _floats(text: str, n: int, what: str) -> np.ndarray:
    parts = text.replace(",", " ").split()
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        raise OptionError(f"{what}: expected {n} numbers, got {text!r}") from None
    if values.shape != (n,) or not np.all(np.isfinite(values)):
        raise OptionError(f"{what}: expected {n} finite numbers, got {text!r}")
    return values


def _frames(text: str | None) -> tuple[int | None, int | None] | None:
    if not text:
        return None
    start, sep, stop = text.partition(":")
    try:
        if not sep:
            raise ValueError
        return (int(start) if start.strip() else None, int(stop) if stop.strip() else None)
    except ValueError:
        raise OptionError(f"--frames: use START:STOP frame indices, got {text!r}") from None


def _load_demo(path: str, args: argparse.Namespace | None = None):
    """(robot, demonstration): the robot from --urdf/--profile, else the one the trajectory records
    or names (:func:`retarget.robot_record.robot_for`)."""
    demo = load_trajectory(path)
    urdf, profile = (getattr(args, "urdf", None), getattr(args, "profile", None)) if args else (None, None)
    return robot_for(demo, urdf=urdf, profile=profile), demo


def _robot_files(robot) -> dict:
    """{"profile", "urdf"} of a robot that is not bundled (for the sweep's worker processes), else {}."""
    record = robot_record(robot)
    return {} if record is None else {"profile": record["profile"], "urdf": record["urdf"]}


# -- retarget dmp ----------------------------------------------------------------------------------------
def run_dmp(args: argparse.Namespace) -> int:
    robot, demo = _load_demo(args.trajectory, args)
    window = _frames(args.frames)
    sl = slice(*window) if window else slice(None)
    names = select_joints(robot, args.joints)
    cols = robot.joints_of(names)
    positions = demo.joint_positions[sl][:, cols]
    times = np.arange(len(positions)) / demo.fps
    dmp = fit(positions, times, names, n_basis=args.basis, form=args.formulation, method=args.fit)
    reproduced = dmp.integrate(times).positions
    err = np.abs(reproduced - positions)
    figures = {"joints": len(names), "parameters": dmp.n_parameters, "basis": dmp.n_basis,
               "formulation": dmp.formulation.name, "duration_s": dmp.tau,
               "reproduction_rms_rad": float(np.sqrt(np.mean(err**2))),
               "reproduction_max_rad": float(err.max()),
               "worst_joint": names[int(np.argmax(err.max(axis=0)))]}
    out = Path(args.output) if args.output else Path(f"{Path(args.trajectory).stem}_dmp.json")
    dmp.save(out, extra={"source": str(args.trajectory), "robot": robot.name, "frames": window, **figures})
    if args.json:
        print(json.dumps({"output": str(out), **figures}, indent=2))
    else:
        print(f"wrote       {out}")
        print(f"DMPs        {figures['joints']} joints x ({dmp.n_basis} weights + goal) = "
              f"{dmp.n_parameters} parameters, {dmp.formulation.name}, {dmp.tau:.2f} s")
        print(f"fit         reproduction error rms {np.degrees(figures['reproduction_rms_rad']):.2f} deg, "
              f"max {np.degrees(figures['reproduction_max_rad']):.2f} deg ({figures['worst_joint']})")
    return 0


# -- retarget learn reach --------------------------------------------------------------------------------
def _reach_options(args: argparse.Namespace) -> ReachOptions:
    extra = {}
    if args.exploration is not None:
        if min(args.exploration) < 0:
            raise OptionError("--exploration values must be >= 0")
        extra["exploration_std"] = tuple(args.exploration)
    if args.rate <= 0 or args.basis < 1:
        raise OptionError("--rate must be > 0 and --basis >= 1")
    return ReachOptions(effector=args.effector, joints=args.joints, weights=CostWeights.parse(args.weights),
                        rate=args.rate, n_basis=args.basis, formulation=args.formulation,
                        lower_body=args.lower_body, frames=_frames(args.frames), **extra)


def _pibb_options(args: argparse.Namespace) -> PibbOptions:
    if args.updates < 0 or args.rollouts < 2:
        raise OptionError("--updates must be >= 0 and --rollouts >= 2")
    return PibbOptions(n_updates=args.updates, n_samples=args.rollouts, diagonal=args.diagonal)


def run_reach(args: argparse.Namespace) -> int:
    robot, demo = _load_demo(args.demo, args)
    options = _reach_options(args)
    task = ReachingTask(robot, demo, args.goal, args.goal_quat, options, goal_offset=args.goal_offset)
    out = Path(args.output)
    stem = Path(args.demo).stem

    def progress(u, history):
        if not args.quiet and (u % 10 == 0 or u == args.updates):
            i = history.mean_info[-1]
            print(f"update {u:4d}  cost {i['cost']:.4f}  position {i['position_error_mm']:.2f} mm  "
                  f"orientation {i['orientation_error_rad']:.4f} rad  "
                  f"ZMP from centre {i['zmp_centre_distance_mm']:.1f} mm, "
                  f"margin {i['zmp_margin_min_mm']:.1f} mm", file=sys.stderr, flush=True)

    result = learn_reach(task, _pibb_options(args), seed=args.seed, warm_start=args.warm_start,
                         callback=progress)
    traj_path = result.trajectory.save(out / f"{stem}_reach.npz")
    dmp_path = result.learnt_dmp().save(out / f"{stem}_reach_dmp.json",
                                        extra={"source": str(args.demo), "robot": robot.name,
                                               **result.trajectory.metadata["learning"]})
    curve = {"updates": len(result.history.mean_info) - 1, "mean": result.history.mean_info,
             "sample_costs": result.history.sample_costs.tolist()}
    atomic_write_bytes(out / "learning_curve.json", json.dumps(curve).encode())
    plot_learning(result.history, out / "learning.png",
                  title=f"{stem}: reach {task.effector}, weights {task.weights.as_dict()}")
    initial_q, _ = task.configurations(task.initial_parameters())
    paths = {"initial (demonstration DMP)": _effector_path(task, initial_q),
             "learnt": _effector_path(task, result.trajectory.configurations())}
    initial_zmp = task.evaluate(task.initial_parameters()).zmp[0]
    plot_motion(task.barrier.polygon, task.barrier.centre,
                {"initial": initial_zmp, "learnt": result.trajectory.zmp},
                paths, task.goal_position, out / "motion.png", title=f"{stem}: initial and learnt motion")
    s = result.trajectory.metadata["summary"]
    print(f"wrote       {traj_path}, {dmp_path.name}, learning.png, motion.png, learning_curve.json in {out}")
    print(f"learning    {args.updates} updates x {args.rollouts} rollouts in {result.seconds:.1f} s, "
          f"seed {args.seed}; within 5 mm / 0.02 rad from update {result.converged_update}")
    print(f"reach       position error {s['position_error_mm']:.2f} mm, orientation error "
          f"{s['orientation_error_rad']:.4f} rad ({task.effector})")
    where = "inside" if s["zmp_inside_all_frames"] else "OUTSIDE"
    print(f"ZMP         margin min {s['zmp_margin_min_mm']:.1f} mm ({where} the support polygon on every "
          f"frame); distance from centre mean {s['zmp_centre_distance_mean_mm']:.1f} mm")
    print(f"limits      {s['position_limit_violations']} position and "
          f"{s['velocity_limit_violations']} velocity violations")
    return 0


def _effector_path(task: ReachingTask, configurations: np.ndarray) -> np.ndarray:
    """(N, 3) the effector's positions (world, m) over configurations (N, nq)."""
    model = task.model
    data = model.createData()
    fid = task.frame_id
    out = np.empty((len(configurations), 3))
    for k, q in enumerate(configurations):
        pin.framesForwardKinematics(model, data, q)
        out[k] = data.oMf[fid].translation
    return out


# -- retarget learn sweep --------------------------------------------------------------------------------
def run_sweep(args: argparse.Namespace) -> int:
    axes = {t: parse_values(getattr(args, f"w_{t}")) for t in ("stab", "pos", "ori", "traj", "acc")
            if getattr(args, f"w_{t}") is not None}
    if not axes:
        raise OptionError("give at least one weight range to sweep, e.g. --w-stab 0:60:5")
    if args.seeds < 1 or (args.jobs is not None and args.jobs < 1):
        raise OptionError("--seeds and --jobs must be >= 1")
    robot, _ = _load_demo(args.demo, args)
    runs = make_runs(args.demo, robot.name, _reach_options(args), _pibb_options(args), axes,
                     list(range(args.seed, args.seed + args.seeds)), goal_offset=args.goal_offset,
                     goal_position=args.goal, goal_orientation=args.goal_quat, tail=args.tail,
                     warm_start=args.warm_start, **_robot_files(robot))

    def progress(done, count):
        print(f"run {done}/{count} done", file=sys.stderr, flush=True)

    rows = run_grid(runs, args.jobs, progress)
    out = Path(args.output)
    swept = list(axes)
    atomic_write_bytes(out / "sweep.json", json.dumps({"swept": swept, "runs": rows}, indent=1).encode())
    atomic_write_bytes(out / "sweep.csv", table(rows, swept).encode())
    for name in swept:
        plot_sweep(rows, name, out / f"sweep_{name}.png", title=f"{Path(args.demo).stem}: sweep of w_{name}")
    print(f"wrote       sweep.json, sweep.csv, {', '.join(f'sweep_{n}.png' for n in swept)} in {out}")
    print(table(rows, swept), end="")
    return 0


#: command words -> (add_arguments, run)
COMMANDS = {
    "dmp": (add_dmp_arguments, run_dmp),
    "learn reach": (add_reach_arguments, run_reach),
    "learn sweep": (add_sweep_arguments, run_sweep),
}


def build_parser() -> argparse.ArgumentParser:
    """A stand-alone parser with the three commands (``python -m retarget.learn.cli``)."""
    parser = argparse.ArgumentParser(prog="retarget", description="Learning stage: DMPs and PI^BB reaching.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    p = sub.add_parser("dmp", help="encode a trajectory's joints as DMPs (JSON)")
    add_dmp_arguments(p)
    p.set_defaults(handler=run_dmp)
    learn = sub.add_parser("learn", help="reinforcement learning from a stabilised demonstration")
    lsub = learn.add_subparsers(dest="learn_command", metavar="TASK", required=True)
    p = lsub.add_parser("reach", help="learn a balanced reach to a new goal (PI^BB)")
    add_reach_arguments(p)
    p.set_defaults(handler=run_reach)
    p = lsub.add_parser("sweep", help="grid search over cost weights (parallel)")
    add_sweep_arguments(p)
    p.set_defaults(handler=run_sweep)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except RetargetError as exc:
        print(f"retarget: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
