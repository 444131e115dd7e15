"""The conversion engine: a motion source -> mapping -> smoothing -> lead-in and held end -> safety
limiter -> balanced two-task IK (or the kinematic result) -> evaluation -> a trajectory sink.

Every stage runs chunk by chunk and carries its state across chunks (mapping continuity, the
Kalman filter, the limiter, the balance tracker, the finite differences), so the working memory is
bounded by the chunk and the result does not depend on the chunk size beyond rounding. The
in-memory conversion (:func:`convert`) and the file-to-file one (:func:`convert_file`) are this
one path with another source and sink.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ik.balance import sole_polygon
from ik.robot import Robot, load_robot
from retarget.conversion.evaluation import TrajectoryEvaluation
from retarget.conversion.kinematic_stepping import (
    NO_CONTACT_MESSAGE,
    ChunkedStepping,
    plan_figures,
    plan_stepping,
)
from retarget.conversion.options import CHUNK_FRAMES, ConvertOptions, make_options
from retarget.conversion.sinks import MemorySink
from retarget.conversion.sources import InMemorySource, MotionSource
from retarget.conversion.stages import ChunkedBalance, joint_path, kinematic_configurations, limit_chunk
from retarget.conversion.statistics import clip_statistics, reference_frame
from retarget.conversion.summary import FidelityErrors, SpooledFidelityErrors
from retarget.conversion.targets import TargetMapper, standing_base_rotation
from retarget.conversion.timeline import ClipBuffer, framed, smoothstep, timeline_piece
from retarget.limiter import JointLimits, Limiter
from retarget.motion import HumanMotion, resample
from retarget.readers import detect_format, load_motion
from retarget.readers.bvh_stream import open_bvh
from retarget.robot_record import robot_record
from retarget.trajectory import Trajectory, TrajectoryWriter
from retarget.version import __version__

__all__ = ["convert", "convert_file", "run_conversion", "streamable"]

Progress = Callable[[str, int, int], None]


def run_conversion(source: MotionSource, make_sink: Callable[[int], Any], robot: Robot, opts: ConvertOptions,
                   chunk: int, progress: Progress | None = None, spool: bool = False,
                   clock: dict | None = None, started: float | None = None,
                   engine: str = "auto") -> tuple[Any, dict[str, Any]]:
    """Convert a source into a sink (the one conversion path).

    Args:
        source: the clip. make_sink: ``make_sink(n_frames)`` -> where the trajectory's n_frames go
            (:mod:`retarget.conversion.sinks`). robot: the robot. opts: checked options.
        chunk: frames per chunk (>= 2). progress: optional callback (stage, done, total).
        spool: keep the per-frame fidelity errors in temporary files (long clips), not in memory.
        clock: seconds per stage, added to. started: ``time.perf_counter()`` when the work began.
        engine: the balance step's implementation (``"auto"``, ``"native"``, ``"python"``).

    Returns:
        What the sink's ``finish`` returns (a Trajectory, or the written path) and the summary
        (also in the metadata given to the sink).
    """
    started = time.perf_counter() if started is None else started
    clock = {} if clock is None else clock
    for stage in ("read", "map", "smooth", "limit", "balance" if opts.stabilise else "kinematic", "evaluate"):
        clock.setdefault(stage, 0.0)
    ref = reference_frame(source, opts.calibration)
    mark = time.perf_counter()
    stats = clip_statistics(source, ref, opts.calibration)
    clock["read"] += time.perf_counter() - mark
    drop, fps = stats.dropped_frames, source.fps
    n_clip = source.n_frames - drop
    n_lead, n_out = int(round(opts.lead_in * fps)), int(round(opts.lead_out * fps))
    n_total = n_lead + n_clip + n_out
    mapper, plan = _mapper_and_plan(robot, source, ref, stats, opts, (n_lead, n_clip, n_out))
    buffer = ClipBuffer()
    fill = _filler(source, mapper, buffer, drop, n_clip, clock)
    fill(1)
    while buffer.stop < n_clip and not buffer.get("valid", 0, buffer.stop).any(axis=0).all():
        fill(buffer.stop + 1)                          # until every joint has been measured once
    standing = robot.joint_positions(robot.q_standing)
    limits = JointLimits.from_model(robot.lower, robot.upper, robot.velocity_limit, opts.velocity_factor,
                                    opts.limit_margin)
    limiter = Limiter(np.clip(standing, limits.lower, limits.upper), fps, limits, opts.limit_zone)
    lead_rot, lead_pos = _lead_in(robot, buffer.get("base_rotation", 0, 1)[0], n_lead)
    errors = SpooledFidelityErrors() if spool else FidelityErrors()
    sink = make_sink(n_total)
    balancer = ChunkedBalance(robot, fps, opts, progress, n_total, engine)
    stepper = ChunkedStepping(robot, fps, plan) if plan is not None else None
    stage = "balance" if opts.stabilise else "kinematic"
    ev = TrajectoryEvaluation(robot, fps, n_total, n_lead, n_clip, chunk, sink, list(mapper.landmarks),
                              errors, contacts=None if stepper is None else stepper.contacts,
                              human_contacts=None if plan is None else plan.human_contacts,
                              track_soles=plan is not None)

    def piece(lead, key, a, b):
        return timeline_piece(lead, lambda idx: buffer.at(key, idx), a, b, n_lead, n_clip)

    for a, path in framed(joint_path(buffer, fill, n_clip, fps, opts, chunk, clock), standing, n_lead, n_out):
        mark = time.perf_counter()
        b = a + path.shape[0]
        positions, velocities = limit_chunk(limiter, path, a)
        rot = piece(lead_rot, "base_rotation", a, b)
        clock["limit"] += time.perf_counter() - mark
        if a == 0 and progress:
            progress("map", 1, 1)
        mark = time.perf_counter()
        if opts.stabilise:
            qs = balancer.run(a, positions, velocities, rot)
        elif stepper is not None:
            qs = stepper.run(a, positions, piece(lead_pos, "base_position", a, b), rot)
        else:
            qs = kinematic_configurations(robot, positions, piece(lead_pos, "base_position", a, b), rot)
        clock[stage] += time.perf_counter() - mark
        mark = time.perf_counter()
        if a == 0:
            ev.start(qs[0], balancer.tracker.polygon if opts.stabilise else sole_polygon(robot, qs[0]))
        ev.add(qs, buffer)
        clock["evaluate"] += time.perf_counter() - mark
        # clip frames that neither the smoothing, the held end nor the evaluation still needs
        buffer.drop_before(min(ev.next_frame - n_lead, b - n_lead - 1, n_clip - 1))
    mark = time.perf_counter()
    ev.add(np.zeros((0, robot.model.nq)), buffer, final=True)
    clock["evaluate"] += time.perf_counter() - mark
    summary = _summary(ev, balancer, limiter, mapper, opts, clock, started, n_lead, drop)
    if plan is not None:
        summary["stepping_figures"] = plan_figures(plan, ev, stats, fps, n_lead, n_clip, stepper)
    metadata = {"source": source.source, "tool": "humanoid-retarget", "tool_version": __version__,
                "options": asdict(opts), "lead_in_frames": n_lead, "lead_out_frames": n_out,
                "calibration_frame": ref, "summary": summary}
    record = robot_record(robot)
    if record is not None:  # a robot given by a profile: preview, report, export, simulate find it again
        metadata["robot_model"] = record
    mark = time.perf_counter()
    result = sink.finish(ev.polygon, metadata, None if plan is None else stepper.footsteps)
    clock["write"] = time.perf_counter() - mark
    return result, summary


def _mapper_and_plan(robot: Robot, source: MotionSource, ref: int, stats, opts: ConvertOptions,
                     frames: tuple[int, int, int]) -> tuple[TargetMapper, Any]:
    """The target mapper and, for a stepping clip converted without balance, the stepping plan
    (:func:`retarget.conversion.kinematic_stepping.plan_stepping`; None otherwise, or when the person's
    feet never rest on the ground: then the legs are held and the summary says why).
    ``frames``: lead-in, clip and held-end frames."""
    stepping = not opts.stabilise and opts.stepping == "auto" and stats.feet.stepping
    plan = (plan_stepping(robot, stats, robot.leg_length() / stats.leg_length, source.fps, *frames)
            if stepping else None)
    mapper = TargetMapper(robot, source, ref, stats, imitate_legs=plan is not None)
    if stepping and plan is None:
        mapper.warnings.insert(0, NO_CONTACT_MESSAGE)
    return mapper, plan


def _lead_in(robot: Robot, first_rotation: np.ndarray, n_lead: int) -> tuple[np.ndarray, np.ndarray]:
    """The lead-in's base orientations (n_lead, 3, 3) (slerp from standing to the clip's first, a
    quintic in time) and base positions (n_lead, 3) (standing)."""
    rotations = Rotation.from_matrix(np.stack([standing_base_rotation(robot), first_rotation]))
    return (Slerp([0.0, 1.0], rotations)(smoothstep(n_lead)).as_matrix(),
            np.tile(robot.q_standing[:3], (n_lead, 1)))


def _summary(ev: TrajectoryEvaluation, balancer: ChunkedBalance, limiter: Limiter, mapper: TargetMapper,
             opts: ConvertOptions, clock: dict, started: float, n_lead: int, drop: int) -> dict[str, Any]:
    """The conversion's summary: the evaluation's figures, then the stages' (limiter, QP, mapping)."""
    tracker = balancer.tracker
    relaxed, shortfalls = (tracker.relaxed_frames, tracker.margin_shortfalls) if opts.stabilise else (0, 0)
    summary = ev.builder.summary(limiter.limited_frames.copy(), time.perf_counter() - started, n_lead,
                                 relaxed)
    summary.update({"stage_seconds": clock, "zmp_margin_shortfall_frames": shortfalls,
                    "warnings": mapper.warnings, "held_chains": mapper.held, "stepping": mapper.stepping,
                    "dropped_leading_frames": drop})
    return summary


def _filler(source: MotionSource, mapper: TargetMapper, buffer: ClipBuffer, drop: int, n_clip: int,
            clock: dict):
    """``fill(stop)``: map source chunks into the buffer until it holds clip frames up to ``stop``
    (clip frames: the source's after the ``drop`` leading ones)."""
    chunks = source.chunks()

    def fill(stop: int) -> None:
        while buffer.stop < min(stop, n_clip):
            mark = time.perf_counter()
            a, part = next(chunks)
            clock["read"] += time.perf_counter() - mark
            mark = time.perf_counter()
            arrays = mapper.map(a, part)
            if a < drop:
                arrays = {k: v[drop - a:] for k, v in arrays.items()}
            buffer.add(arrays)
            clock["map"] += time.perf_counter() - mark
    return fill


def _robot(robot: str | Robot, urdf: str | None, profile: str | None) -> Robot:
    return robot if isinstance(robot, Robot) else load_robot(robot, urdf=urdf, profile=profile)


def convert(motion: HumanMotion, robot: str | Robot = "talos", progress: Progress | None = None,
            urdf: str | None = None, profile: str | None = None, chunk_frames: int = CHUNK_FRAMES,
            engine: str = "auto", **options: Any) -> Trajectory:
    """Convert captured human motion into a balanced, limit-safe robot trajectory.

    Args:
        motion: the clip (:func:`retarget.load_motion`).
        robot: a bundled robot name (``talos``, ``g1``) or a loaded :class:`ik.robot.Robot`.
        progress: optional callback (stage, done, total).
        urdf, profile: any other robot (``--urdf/--profile``).
        chunk_frames: frames per chunk: the working memory beyond the clip, its mapped targets and
            the result is bounded by it; the result equals the whole-clip computation to rounding.
        engine: the balance step's implementation: ``"auto"`` (the compiled one when it is built),
            ``"native"`` or ``"python"`` (the reference; the same trajectory to 1e-11, slower).
        **options: fields of :class:`retarget.conversion.options.ConvertOptions`.

    Returns:
        The :class:`Trajectory`; ``trajectory.metadata["summary"]`` holds the figures.
    """
    opts = make_options(options)
    chunk = max(int(chunk_frames), 2)
    started = time.perf_counter()
    rob = _robot(robot, urdf, profile)
    clock = {"load_robot": time.perf_counter() - started}
    if opts.output_fps is not None:
        motion = resample(motion, opts.output_fps)

    def make_sink(n: int) -> MemorySink:
        return MemorySink(motion.fps, rob.name, list(rob.joint_names), n)

    traj, _ = run_conversion(InMemorySource(motion, chunk), make_sink, rob, opts, chunk, progress,
                             clock=clock, started=started, engine=engine)
    return traj


def streamable(path: str | Path, options: dict[str, Any]) -> bool:
    """Whether :func:`convert_file` reads this input in chunks (a BVH file, no resampling); other
    inputs are loaded whole first."""
    return detect_format(path) == "bvh" and options.get("output_fps") is None


def convert_file(path: str | Path, output: str | Path, robot: str | Robot = "talos", urdf: str | None = None,
                 profile: str | None = None, overrides: dict[str, Any] | None = None,
                 chunk_frames: int = CHUNK_FRAMES, progress: Progress | None = None,
                 **options: Any) -> dict[str, Any]:
    """Convert a capture file into a trajectory NPZ, in memory that does not grow with the clip.

    A BVH file is read in chunks (:func:`retarget.readers.bvh_stream.open_bvh`) and the trajectory
    written chunk by chunk (:class:`retarget.trajectory.TrajectoryWriter`), the per-frame figures
    behind the summary's percentiles spooled to temporary files; other inputs (and resampling) load
    the clip whole. The trajectory equals ``convert(load_motion(path))``.

    Args:
        path: the capture file; output: the NPZ to write (atomically).
        overrides: reader options (``unit``, ``up``, ``mapping``, ``convention``, ``fps``).
        robot, urdf, profile, chunk_frames, progress, **options: as :func:`convert`.

    Returns:
        The summary (also in the file's metadata).
    """
    overrides = dict(overrides or {})
    opts = make_options(options)
    chunk = max(int(chunk_frames), 2)
    if not streamable(path, options):
        traj = convert(load_motion(path, **overrides), robot, progress=progress, urdf=urdf, profile=profile,
                       chunk_frames=chunk, **options)
        traj.save(output, format="npz")
        return traj.metadata["summary"]
    started = time.perf_counter()
    rob = _robot(robot, urdf, profile)
    clock = {"load_robot": time.perf_counter() - started}
    with open_bvh(path, chunk=chunk, **overrides) as stream:
        writer = TrajectoryWriter(output, stream.fps, rob.name, list(rob.joint_names))
        try:
            _, summary = run_conversion(stream, lambda n: writer, rob, opts, chunk, progress, spool=True,
                                        clock=clock, started=started)
        except BaseException:
            writer.close()
            raise
    return summary
