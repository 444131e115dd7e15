"""Benchmark of the conversion, stage by stage, against the kinematic floor, in one run.

Stages (single process, wall time with ``time.perf_counter``, best of ``repeat`` runs):

* ``read``: the capture file -> HumanMotion;
* ``map``: calibration and chain decomposition;
* ``smooth``: offline Kalman + RTS;
* ``limit``: lead-in and safety limiter;
* ``balance_qp`` / ``balance_pinv``: stabiliser + two-task IK per solver, on the compiled engine
  (``ik.native``) when it is built; ``balance_qp_python``: the Python reference engine (the same
  algorithm and result, for the speed-up);
* ``evaluate``: multibody ZMP, CoM, fidelity and the summary of the result (timed inside convert);
* ``write``: the NPZ trajectory file;
* ``convert``: the whole job, read + ``retarget.convert`` (default solver) + write.

The kinematic floor is what any IK needs at least, for the same frames: Pinocchio forward
kinematics with all joint Jacobians, the CoM Jacobian and both sole frame Jacobians, per frame --
in a Python loop (``kinematic_floor``) and, with the compiled engine, in a C++ loop
(``kinematic_floor_native``: Pinocchio alone, no interpreter).
Ratios measured in the same run are robust to this machine being shared; absolute frames per
second are not.

Beside the stages, the figures users meet (:func:`usage_figures`): the library call's clip frames
per second (:mod:`retarget.bench.usage`), the whole ``retarget convert`` process, and the live round
trip from a separate sender process to a ``retarget stream`` process
(:mod:`retarget.bench.round_trip`), each on a short and a long clip, each with its ratio to the
floor of that clip's frames. :func:`stream_latency` is the older in-process receive-to-send figure.
"""

from __future__ import annotations

import resource
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ik.balance import BalanceOptions, track
from ik.native import balance_module
from ik.robot import Robot, load_robot
from retarget.bench.round_trip import round_trip
from retarget.bench.usage import kinematic_floor, library_call, whole_process
from retarget.bench.usage_table import format_usage
from retarget.conversion import ConvertOptions, convert, map_motion
from retarget.conversion.timeline import smoothstep
from retarget.errors import RetargetError
from retarget.limiter import JointLimits, limit
from retarget.motion import HumanMotion
from retarget.readers import load_motion
from retarget.smoothing import smooth_offline
from retarget.stream.session import StreamingRetargeter
from retarget.stream.udp import serve


@dataclass
class BenchResult:
    """Per stage seconds and frames per second, the floor, the ratio, peak RSS (MiB)."""

    clip: str
    robot: str
    frames: int
    seconds: dict[str, float] = field(default_factory=dict)
    fps: dict[str, float] = field(default_factory=dict)
    floor_seconds: float = 0.0
    ratio_to_floor: float = 0.0
    floor_native_seconds: float = 0.0
    ratio_to_native_floor: float = 0.0
    engine: str = "python"
    peak_rss_mib: float = 0.0
    scaling: dict[str, float] = field(default_factory=dict)
    stream: dict[str, float] = field(default_factory=dict)
    library: list[dict] = field(default_factory=list)
    process: list[dict] = field(default_factory=list)
    round_trip: list[dict] = field(default_factory=list)

    def as_dict(self) -> dict:
        return asdict(self)


def _best(fn, repeat: int):
    best, out = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


def loop_motion(motion: HumanMotion, times: int) -> HumanMotion:
    """A clip ``times`` as long, played forwards then backwards alternately (continuous)."""
    parts = [motion.positions if i % 2 == 0 else motion.positions[::-1] for i in range(times)]
    quats = [motion.orientations if i % 2 == 0 else motion.orientations[::-1] for i in range(times)]
    valid = [motion.valid if i % 2 == 0 else motion.valid[::-1] for i in range(times)]
    return HumanMotion(motion.fps, motion.segments, np.concatenate(parts), np.concatenate(quats),
                       np.concatenate(valid), f"{motion.source} (x{times})", dict(motion.info))


def stream_latency(clip: str | Path, robot_name: str | Robot = "talos",
                   rate: float = 1.0) -> dict[str, float]:
    """Receive-to-send latency of the UDP stream on loopback, replaying ``clip`` at ``rate`` x real time."""
    def free_port() -> int:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.bind(("127.0.0.1", 0))
            return probe.getsockname()[1]

    rx, tx = free_port(), free_port()
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", tx))
    session = StreamingRetargeter(robot_name)
    ready = threading.Event()
    out: dict = {}
    server = threading.Thread(target=lambda: out.setdefault("report", serve(
        session, f"udp://127.0.0.1:{rx}", f"udp://127.0.0.1:{tx}", idle_timeout=2.0, ready=ready.set,
        first_timeout=60.0)))
    server.start()
    ready.wait(10)
    # the tracker replays from its own process, as a real one would: a replay thread here would share
    # the interpreter lock with the server and add its own work to the measured latency
    code = (f"from retarget.stream.udp import replay; "
            f"replay({str(clip)!r}, 'udp://127.0.0.1:{rx}', rate={float(rate)!r})")
    subprocess.run([sys.executable, "-c", code], check=True)
    server.join(60)
    sink.close()
    return out["report"].summary()


def run_benchmark(clip: str | Path, robot_name: str | Robot = "talos", repeat: int = 3, scaling: bool = True,
                  out_dir: str | Path | None = None, stream: bool = True, short: list | None = None,
                  usage: bool = True) -> BenchResult:
    """Time every stage on one clip; see the module docstring (``robot_name``: a bundled robot's name
    or a loaded :class:`ik.robot.Robot`). With ``usage``, the figures users meet
    (:func:`usage_figures`) on the ``short`` clips (if any) and ``clip``; ``stream`` adds their live
    round trips."""
    robot = robot_name if isinstance(robot_name, Robot) else load_robot(robot_name)
    t_read, motion = _best(lambda: load_motion(clip), repeat)
    opts = ConvertOptions()
    t_map, targets = _best(lambda: map_motion(motion, robot, opts.calibration), repeat)
    t_smooth, smoothed = _best(lambda: smooth_offline(targets.angles, motion.fps, targets.valid), repeat)
    standing = robot.joint_positions(robot.q_standing)
    n_lead = int(round(opts.lead_in * motion.fps))
    limits = JointLimits.from_model(robot.lower, robot.upper, robot.velocity_limit, opts.velocity_factor)

    def limiting():
        s = smoothstep(n_lead)[:, None]
        path = np.vstack([standing + s * (smoothed.positions[0] - standing), smoothed.positions])
        return limit(path, motion.fps, limits, zone=opts.limit_zone,
                     start=np.clip(standing, limits.lower, limits.upper))

    t_limit, limited = _best(limiting, repeat)
    result = BenchResult(str(clip), robot.name, int(limited.positions.shape[0]))
    native = balance_module()
    result.engine = "native" if native is not None else "python"
    balanced = None
    runs = [("qp", "auto", "balance_qp"), ("pinv", "auto", "balance_pinv")]
    if native is not None:
        runs.append(("qp", "python", "balance_qp_python"))
    for solver, engine, key in runs:
        t, balanced_s = _best(lambda s=solver, e=engine: track(robot, limited.positions, limited.velocities,
                                                               motion.fps,
                                                               options=BalanceOptions(solver=s, engine=e)),
                              repeat)
        result.seconds[key] = t
        if key == "balance_qp":
            balanced = balanced_s
    t_convert, traj = _best(lambda: convert(motion, robot), repeat)
    tmp = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix="retarget-bench-"))
    t_write, _ = _best(lambda: traj.save(tmp / "retarget.bench.npz"), repeat)
    result.seconds.update({"read": t_read, "map": t_map, "smooth": t_smooth, "limit": t_limit,
                           "evaluate": traj.metadata["summary"]["stage_seconds"]["evaluate"],
                           "write": t_write,
                           "convert": t_read + t_convert + t_write})
    result.fps = {k: result.frames / v if v > 0 else float("inf") for k, v in result.seconds.items()}
    floor = min(kinematic_floor(robot, balanced.configurations) for _ in range(repeat))
    result.floor_seconds = floor
    result.fps["kinematic_floor"] = result.frames / floor
    result.ratio_to_floor = result.seconds["convert"] / floor
    if native is not None:
        configurations = np.ascontiguousarray(balanced.configurations)
        frames = np.array(list(robot.sole_frame_ids.values()), dtype=np.int32)
        result.floor_native_seconds = min(native.kinematic_floor(robot.model, configurations, frames)
                                          for _ in range(max(repeat, 3)))
        result.fps["kinematic_floor_native"] = result.frames / result.floor_native_seconds
        result.ratio_to_native_floor = result.seconds["convert"] / result.floor_native_seconds
    if scaling:
        long = loop_motion(motion, 10)
        t1, _ = _best(lambda: convert(motion, robot), 1)
        t10, _ = _best(lambda: convert(long, robot), 1)
        result.scaling = {"frames_1x": motion.n_frames, "frames_10x": long.n_frames, "seconds_1x": t1,
                          "seconds_10x": t10, "ratio": t10 / t1}
    if usage:
        usage_figures(result, [*(short or []), clip], robot_name, repeat, stream,
                      python_engine=native is not None)
    result.peak_rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return result


def usage_figures(result: BenchResult, clips: list, robot: str | Robot, repeat: int, stream: bool,
                  python_engine: bool) -> None:
    """Into ``result``: per clip the library call (:func:`retarget.bench.usage.library_call`), the
    whole ``retarget convert`` process and, with ``stream``, the live round trip from a sender
    process (:func:`retarget.bench.round_trip.round_trip`, real time), each with its ratio to the
    floor of that clip's frames; the Python engine's library call on the last (longest) clip."""
    # as a user's script names it: a bundled robot by name (the process's cached model)
    named = robot.name if isinstance(robot, Robot) and _bundled(robot) else robot
    for clip in clips:
        call = library_call(clip, named, repeat)
        result.library.append(call)
        result.process.append(whole_process(clip, robot, repeat, call["floor_seconds"]))
        if stream:
            trip = round_trip(clip, robot)
            per_frame_ms = 1e3 * call["floor_seconds"] / call["output_frames"]
            trip["ratio_p50_to_floor"] = trip["latency_p50_ms"] / per_frame_ms
            trip["ratio_p99_to_floor"] = trip["latency_p99_ms"] / per_frame_ms
            result.round_trip.append(trip)
    if python_engine and clips:
        result.library.append(library_call(clips[-1], named, 1, engine="python"))


def _bundled(robot: Robot) -> bool:
    try:
        return load_robot(robot.name) is robot
    except RetargetError:
        return False


def format_table(result: BenchResult) -> str:
    """Markdown table of a benchmark result."""
    lines = [f"clip {result.clip}, robot {result.robot}, {result.frames} output frames, "
             f"balance engine {result.engine}",
             "", "| stage | seconds | frames/s |", "|---|---|---|"]
    order = ["read", "map", "smooth", "limit", "balance_qp", "balance_pinv", "balance_qp_python", "evaluate",
             "write", "convert"]
    for key in order:
        if key in result.seconds:
            lines.append(f"| {key} | {result.seconds[key]:.4f} | {result.fps[key]:.0f} |")
    lines.append(f"| kinematic floor (FK + Jacobians) | {result.floor_seconds:.4f} | "
                 f"{result.fps['kinematic_floor']:.0f} |")
    if result.floor_native_seconds:
        lines.append(f"| kinematic floor, C++ loop | {result.floor_native_seconds:.4f} | "
                     f"{result.fps['kinematic_floor_native']:.0f} |")
    lines += ["", f"whole conversion / kinematic floor: {result.ratio_to_floor:.1f}x"
              + (f" (C++ floor: {result.ratio_to_native_floor:.1f}x)" if result.floor_native_seconds else ""),
              f"peak RSS: {result.peak_rss_mib:.0f} MiB"]
    if result.scaling:
        s = result.scaling
        lines.append(f"scaling: {s['frames_1x']} frames {s['seconds_1x']:.2f} s, {s['frames_10x']} frames "
                     f"{s['seconds_10x']:.2f} s: {s['ratio']:.1f}x time for 10x frames")
    lines += format_usage(result.library, result.process, result.round_trip)
    if result.stream:
        st = result.stream
        lines.append(f"stream (UDP loopback, real time): {st['frames']} frames, "
                     f"latency p50 {st['latency_p50_ms']:.2f} ms, "
                     f"p99 {st['latency_p99_ms']:.2f} ms")
    return "\n".join(lines)
