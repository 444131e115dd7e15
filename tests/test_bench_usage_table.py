"""retarget.bench.usage_table: the usage figures as markdown tables."""

from retarget.bench.usage_table import format_usage


def test_tables_name_each_clip_and_ratio():
    library = [{"clip": "/x/wave.bvh", "engine": "auto", "clip_frames": 187, "seconds": 0.05, "fps": 3740.0,
                "first_seconds": 0.2, "ratio_to_floor": 25.0}]
    process = [{"clip": "/x/wave.bvh", "seconds": 1.2, "import_seconds": 0.9, "ratio_to_floor": 600.0}]
    trip = [{"clip": "/x/wave.bvh", "fps": 30.0, "frames": 187, "dropped": 0, "latency_p50_ms": 0.8,
             "latency_p99_ms": 1.5, "latency_max_ms": 3.0, "ratio_p50_to_floor": 80.0,
             "ratio_p99_to_floor": 150.0, "server_p50_ms": 0.7, "server_p99_ms": 1.4}]
    text = "\n".join(format_usage(library, process, trip))
    assert "| wave.bvh | auto | 187 | 0.0500 | 3740 | 0.200 | 25.0x |" in text
    assert "| wave.bvh | 1.200 | 0.900 | 600x |" in text
    assert "| wave.bvh | 30 | 187 | 0 | 0.80 | 1.50 | 3.00 | 80x | 150x | 0.70 / 1.40 |" in text
    assert format_usage([], [], []) == []
