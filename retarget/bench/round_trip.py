"""The live round trip as a tracker meets it: a sender process sends the documented JSON datagrams
at the clip's rate to a ``retarget stream`` process and times each frame from its send to the
command that answers it.

Three processes, as in use: this one starts the server (``python -m retarget.cli stream``) and the
sender (:func:`send_and_time`, ``python -c``), and reads both reports. The sender encodes every
datagram before it starts, sends frame k at ``k / fps / rate`` seconds, and matches commands to
frames by their time ``t``; a frame whose command has not come back within ``grace`` seconds after
the last send counts as dropped. Latency is wall time on the sender's clock (``time.perf_counter``),
milliseconds.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ik.robot import Robot
from retarget.bench.usage import robot_arguments
from retarget.readers import load_motion
from retarget.stream.protocol import MAX_DATAGRAM, encode_frame

__all__ = ["round_trip", "send_and_time"]


def _datagrams(clip: str | Path) -> tuple[list[bytes], list[float], float]:
    """Every frame of the clip as a datagram, their times t (s) and the clip's rate (Hz)."""
    motion = load_motion(clip)
    times, out = [], []
    for k in range(motion.n_frames):
        t = k / motion.fps
        poses = {s: (motion.positions[k, i], motion.orientations[k, i], bool(motion.valid[k, i]))
                 for i, s in enumerate(motion.segments)}
        out.append(encode_frame(t, poses))
        times.append(t)
    return out, times, float(motion.fps)


def _receive(sock: socket.socket, until: float, arrived: dict[float, float]) -> None:
    """Commands until ``until`` (perf_counter s): each command's frame time -> when it arrived."""
    while True:
        left = until - time.perf_counter()
        if left <= 0:
            return
        sock.settimeout(left)
        try:
            data = sock.recv(MAX_DATAGRAM)
        except TimeoutError:
            return
        now = time.perf_counter()
        arrived.setdefault(float(json.loads(data)["t"]), now)


def _receive_one(sock: socket.socket, t: float, until: float, arrived: dict[float, float]) -> None:
    """Commands until the one of frame time ``t`` has come, or until ``until``."""
    while t not in arrived and time.perf_counter() < until:
        _receive(sock, min(until, time.perf_counter() + 0.01), arrived)


def send_and_time(clip: str | Path, to: tuple[str, int], reply: tuple[str, int], rate: float = 1.0,
                  grace: float = 1.0) -> dict:
    """The sender: every frame of ``clip`` to ``to`` at ``rate`` x real time, commands back on ``reply``.

    Returns:
        frames sent, commands received, dropped (frames without a command), latency_ms (per answered
        frame, in order, ms).
    """
    datagrams, times, fps = _datagrams(clip)
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
    rx.bind(reply)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sent: dict[float, float] = {}
    arrived: dict[float, float] = {}
    try:
        start = time.perf_counter()
        for data, t in zip(datagrams, times, strict=True):
            due = start + t / rate if rate > 0 else time.perf_counter()
            _receive(rx, due, arrived)              # the previous frames' commands, until this send
            sent[t] = time.perf_counter()
            tx.sendto(data, to)
            if rate <= 0:                           # as fast as possible: one frame in flight
                _receive_one(rx, t, time.perf_counter() + 0.5, arrived)
        _receive(rx, time.perf_counter() + grace, arrived)
    finally:
        rx.close()
        tx.close()
    latency = [1e3 * (arrived[t] - sent[t]) for t in times if t in arrived]
    return {"frames": len(times), "received": len(latency), "dropped": len(times) - len(latency),
            "fps": fps, "latency_ms": latency}


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def round_trip(clip: str | Path, robot: str | Robot = "talos", rate: float = 1.0,
               timeout: float = 300.0) -> dict:
    """Send ``clip`` from a sender process to a ``retarget stream`` process at ``rate`` x real time.

    Returns:
        frames, received, dropped, fps (the clip's), round-trip latency p50/p99/max (ms, the
        sender's clock) and the server's own receive-to-send p50/p99 (ms).
    """
    rx, tx = _free_port(), _free_port()
    motion = load_motion(clip)
    fps, n_frames = float(motion.fps), motion.n_frames
    server = subprocess.Popen(
        [sys.executable, "-m", "retarget.cli", "stream", "--listen", f"udp://127.0.0.1:{rx}",
         "--send", f"udp://127.0.0.1:{tx}", *robot_arguments(robot), "--fps", str(fps),
         "--idle-timeout", "10", "--max-frames", str(n_frames), "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = server.stderr.readline()              # "listening on ...": the socket is bound
        if "listening" not in line:
            raise RuntimeError(f"retarget stream did not start: {line.strip()}")
        code = (f"import json; from retarget.bench.round_trip import send_and_time; "
                f"print(json.dumps(send_and_time({str(clip)!r}, ('127.0.0.1', {rx}), ('127.0.0.1', {tx}), "
                f"rate={float(rate)!r})))")
        sender = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                timeout=timeout)
        out, _ = server.communicate(timeout=timeout)
    finally:
        if server.poll() is None:
            server.kill()
            server.wait()
    report = json.loads(sender.stdout)
    lat = np.array(report.pop("latency_ms") or [np.nan])
    served = json.loads(out)
    report.update({"clip": str(clip), "rate": float(rate), "latency_p50_ms": float(np.percentile(lat, 50)),
                   "latency_p99_ms": float(np.percentile(lat, 99)), "latency_max_ms": float(np.max(lat)),
                   "server_p50_ms": served["latency_p50_ms"], "server_p99_ms": served["latency_p99_ms"]})
    return report
