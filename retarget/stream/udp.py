"""UDP transport: serve a retargeting session, and replay a capture file as a tracker would.

Addresses are ``udp://HOST:PORT``. The server answers each valid tracker datagram with one command
datagram to the ``send`` address; malformed, out-of-order and late datagrams are counted and
skipped, so the stream never stops on bad input.
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass, field
from urllib.parse import urlparse

import numpy as np

from retarget.errors import OptionError
from retarget.readers import load_motion
from retarget.stream.protocol import MAX_DATAGRAM, ProtocolError, decode_frame, encode_command, encode_frame
from retarget.stream.session import StreamingRetargeter


def parse_address(text: str) -> tuple[str, int]:
    """``udp://host:port`` -> (host, port)."""
    url = urlparse(text)
    if url.scheme != "udp" or not url.hostname or url.port is None:
        raise OptionError(f"address must look like udp://127.0.0.1:9870, got {text!r}")
    return url.hostname, url.port


@dataclass
class ServeReport:
    """What a served stream did: counters and receive-to-send latency percentiles (ms)."""

    frames: int = 0
    malformed: int = 0
    out_of_order: int = 0
    gap_frames: int = 0
    latency_ms: list[float] = field(default_factory=list)

    def summary(self) -> dict:
        lat = np.array(self.latency_ms) if self.latency_ms else np.zeros(1)
        return {"frames": self.frames, "malformed": self.malformed, "out_of_order": self.out_of_order,
                "gap_frames": self.gap_frames, "latency_p50_ms": float(np.percentile(lat, 50)),
                "latency_p99_ms": float(np.percentile(lat, 99)), "latency_max_ms": float(lat.max())}


def serve(session: StreamingRetargeter, listen: str, send: str, max_frames: int | None = None,
          idle_timeout: float = 5.0, on_command=None, ready=None,
          first_timeout: float | None = None) -> ServeReport:
    """Receive tracker frames on ``listen``, send commands to ``send``.

    Stops after ``max_frames`` commands, or when nothing arrives for ``idle_timeout`` seconds
    (after the first frame; before it, it waits ``first_timeout``, default ``idle_timeout``).

    Args:
        on_command: optional callback(command) for every command sent (tests, logging).
        ready: optional callable invoked once the socket is bound.
    """
    host, port = parse_address(listen)
    out = parse_address(send)
    report = ServeReport()
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)  # absorb bursts while a frame is solved
        rx.bind((host, port))
        rx.settimeout(idle_timeout if first_timeout is None else first_timeout)
        if ready is not None:
            ready()
        names_sent = False
        while max_frames is None or report.frames < max_frames:
            try:
                data, _ = rx.recvfrom(MAX_DATAGRAM)
            except TimeoutError:
                break
            received = time.perf_counter()
            rx.settimeout(idle_timeout)
            try:
                frame = decode_frame(data)
            except ProtocolError:
                report.malformed += 1
                continue
            command = session.push(frame)
            if command is None:
                report.out_of_order = session.stats.out_of_order
                continue
            tx.sendto(encode_command(command, None if names_sent else session.joint_names), out)
            names_sent = True
            report.latency_ms.append(1e3 * (time.perf_counter() - received))
            report.frames += 1
            report.gap_frames = session.stats.gap_frames
            if on_command is not None:
                on_command(command)
    finally:
        rx.close()
        tx.close()
    return report


def replay(path: str, to: str, rate: float = 1.0, **overrides) -> int:
    """Send a capture file's frames to ``to`` as a tracker would (``rate`` x real time; 0 = no waiting).

    Returns the number of datagrams sent.
    """
    if rate < 0:
        raise OptionError(f"rate must be >= 0, got {rate}")
    motion = load_motion(path, **overrides)
    host, port = parse_address(to)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    start = time.perf_counter()
    try:
        for k in range(motion.n_frames):
            t = k / motion.fps
            poses = {s: (motion.positions[k, i], motion.orientations[k, i], bool(motion.valid[k, i]))
                     for i, s in enumerate(motion.segments)}
            if rate > 0:
                delay = start + t / rate - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
            tx.sendto(encode_frame(t, poses), (host, port))
    finally:
        tx.close()
    return motion.n_frames
