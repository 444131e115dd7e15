"""retarget.stream.protocol: the JSON datagram format; fuzzed decoding never raises anything but
ProtocolError."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retarget.stream.protocol import ProtocolError, decode_frame, encode_frame

POSE = (np.array([0.0, 0.1, 1.0]), np.array([0.0, 0.0, 0.0, 2.0]), True)


def test_round_trip_normalises_quaternions():
    frame = decode_frame(encode_frame(1.5, {"pelvis": POSE, "chest": POSE}))
    assert frame.time == 1.5 and set(frame.poses) == {"pelvis", "chest"}
    assert np.allclose(frame.poses["pelvis"][1], [0, 0, 0, 1])


@pytest.mark.parametrize("payload", [
    b"", b"{", b"[]", b'{"t": 1}', b'{"segments": {}}', b'{"t": "x", "segments": {}}',
    b'{"t": 1, "segments": {"elbow": {"p": [0,0,0], "q": [0,0,0,1]}}}',
    b'{"t": 1, "segments": {"pelvis": {"p": [0,0], "q": [0,0,0,1]}}}',
    b'{"t": 1, "segments": {"pelvis": {"p": [0,0,0], "q": [0,0,0,0]}}}',
    b'{"t": NaN, "segments": {}}', b'\\xff\\xfe',
])
def test_malformed(payload):
    with pytest.raises(ProtocolError):
        decode_frame(payload)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=300))
def test_fuzz_bytes(data):
    try:
        decode_frame(data)
    except ProtocolError:
        pass


json_values = st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
                           lambda c: (st.lists(c, max_size=4)
                                      | st.dictionaries(st.text(max_size=8), c, max_size=4)),
                           max_leaves=20)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(st.sampled_from(["t", "segments", "x"]), json_values, max_size=3))
def test_fuzz_json(msg):
    try:
        decode_frame(json.dumps(msg).encode())
    except ProtocolError:
        pass
