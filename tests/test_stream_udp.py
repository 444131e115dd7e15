"""retarget.stream.udp: a replayed real clip through the UDP stream on loopback, end to end."""

import json
import socket
import threading

import numpy as np

from retarget.stream.session import StreamingRetargeter
from retarget.stream.udp import parse_address, replay, serve
from tests.conftest import DATA, require

CLIP = DATA / "mocap/bandai/dataset-2_raise-up-right-hand_normal_001.bvh"


def free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_replay_through_the_stream_on_loopback():
    clip = require(CLIP)
    rx_port, tx_port = free_port(), free_port()
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", tx_port))
    sink.settimeout(10)
    session = StreamingRetargeter("talos", fps=30.0)
    ready = threading.Event()
    result = {}

    def server():
        result["report"] = serve(session, f"udp://127.0.0.1:{rx_port}", f"udp://127.0.0.1:{tx_port}",
                                 idle_timeout=3.0, ready=ready.set)

    thread = threading.Thread(target=server)
    thread.start()
    assert ready.wait(10)
    # a malformed datagram in the middle of the stream is counted and skipped
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    junk.sendto(b"{not json", ("127.0.0.1", rx_port))
    sent = replay(str(clip), f"udp://127.0.0.1:{rx_port}", rate=4.0)
    thread.join(30)
    report = result["report"].summary()
    assert report["malformed"] == 1 and report["frames"] == sent
    commands = []
    for _ in range(sent):
        commands.append(json.loads(sink.recvfrom(65507)[0]))
    assert "joint_names" in commands[0] and "joint_names" not in commands[1]
    q = np.array([c["q"] for c in commands])
    robot = session.robot
    assert np.all(q >= robot.lower) and np.all(q <= robot.upper)
    assert report["latency_p50_ms"] > 0


def test_bad_addresses():
    import pytest

    from retarget.errors import OptionError

    for bad in ("tcp://127.0.0.1:1", "udp://127.0.0.1", "127.0.0.1:80"):
        with pytest.raises(OptionError):
            parse_address(bad)
