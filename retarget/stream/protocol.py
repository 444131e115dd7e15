"""The stream's wire format: one JSON object per UDP datagram.

Tracker -> retargeter (one frame)::

    {"t": 12.345, "segments": {"pelvis": {"p": [x, y, z], "q": [qx, qy, qz, qw], "valid": true}, ...}}

``t`` seconds (increasing); ``segments`` keyed by canonical segment name (the generic segment-pose
format: world z up, metres, quaternion x, y, z, w; ``valid`` optional, default true).

Retargeter -> robot (one command)::

    {"t": 12.345, "frame": 371, "q": [...], "qd": [...], "base": {"p": [x, y, z], "q": [x, y, z, w]},
     "com": [x, y, z], "joint_names": [...]}

``joint_names`` is sent with the first command only; angles rad, velocities rad/s, metres.
"""

from __future__ import annotations

import json
import math

import numpy as np

from retarget.motion import SEGMENT_PARENT
from retarget.stream.session import TrackerFrame

MAX_DATAGRAM = 65507


class ProtocolError(ValueError):
    """A datagram that is not a valid tracker frame (the stream counts and skips it)."""


def encode_frame(time: float, poses: dict[str, tuple[np.ndarray, np.ndarray, bool]]) -> bytes:
    """One tracker frame as a datagram."""
    segments = {s: {"p": [float(v) for v in p], "q": [float(v) for v in q], "valid": bool(ok)}
                for s, (p, q, ok) in poses.items()}
    return json.dumps({"t": float(time), "segments": segments}, separators=(",", ":")).encode()


def decode_frame(data: bytes) -> TrackerFrame:
    """Parse and validate a tracker datagram.

    Raises:
        ProtocolError: not JSON, missing fields, unknown segments, non-finite numbers, zero quaternion.
    """
    try:
        msg = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ProtocolError(f"not JSON: {exc}") from None
    if not isinstance(msg, dict) or "t" not in msg or not isinstance(msg.get("segments"), dict):
        raise ProtocolError("a frame needs 't' and 'segments'")
    t = msg["t"]
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
        raise ProtocolError("'t' must be a finite number")
    poses = {}
    # plain Python per segment (numpy per small list cost ~8 us a segment, most of the decode)
    for name, seg in msg["segments"].items():
        if name not in SEGMENT_PARENT:
            raise ProtocolError(f"unknown segment {name!r}")
        if not isinstance(seg, dict):
            raise ProtocolError(f"segment {name}: not an object")
        try:
            p, q = seg["p"], seg["q"]
            if not isinstance(p, list) or not isinstance(q, list):
                raise TypeError
            p = [float(v) for v in p]
            q = [float(v) for v in q]
        except (KeyError, TypeError, ValueError):
            raise ProtocolError(f"segment {name}: 'p' and 'q' must be number lists") from None
        valid = seg.get("valid", True)
        if not isinstance(valid, bool):
            raise ProtocolError(f"segment {name}: 'valid' must be true or false")
        if len(p) != 3 or len(q) != 4:
            raise ProtocolError(f"segment {name}: 'p' needs 3 numbers and 'q' 4")
        if valid:
            norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
            if not (all(map(math.isfinite, p)) and math.isfinite(norm) and norm >= 1e-9):
                raise ProtocolError(f"segment {name}: non-finite pose or zero quaternion")
            q = [v / norm for v in q]
        poses[name] = (np.array(p), np.array(q), valid)
    return TrackerFrame(float(t), poses)


def encode_command(command, joint_names: list[str] | None = None) -> bytes:
    """One robot command as a datagram."""
    return json.dumps(command.as_dict(joint_names), separators=(",", ":")).encode()
