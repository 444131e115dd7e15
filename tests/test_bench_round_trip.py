"""retarget.bench.round_trip: a sender process, a retarget stream process, every frame timed."""

from retarget.bench.round_trip import round_trip
from tests.conftest import DATA, require


def test_round_trip_answers_every_frame():
    clip = require(DATA / "trackers/kinect_v2/Ges01_wavehand.csv")
    report = round_trip(clip, "g1", rate=2.0)
    assert report["frames"] > 100 and report["dropped"] == 0 and report["received"] == report["frames"]
    assert 0 < report["latency_p50_ms"] <= report["latency_p99_ms"] <= report["latency_max_ms"]
    assert report["server_p50_ms"] > 0 and abs(report["fps"] - 30.3) < 0.1
