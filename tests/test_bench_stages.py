"""retarget.bench.stages: the benchmark runs and reports every stage, the floor and the ratio."""

from retarget.bench.stages import format_table, loop_motion, run_benchmark
from tests.conftest import REPO

SAMPLE = REPO / "data" / "samples" / "reach.bvh"


def test_benchmark_reports_every_stage():
    result = run_benchmark(SAMPLE, "g1", repeat=1, scaling=False, stream=False, usage=False)
    for stage in ("read", "map", "smooth", "limit", "balance_qp", "balance_pinv", "write", "convert"):
        assert result.seconds[stage] > 0 and result.fps[stage] > 0
    assert result.floor_seconds > 0 and result.ratio_to_floor > 1
    assert result.peak_rss_mib > 0
    assert "kinematic floor" in format_table(result)


def test_loop_motion_is_continuous():
    import numpy as np

    import retarget

    motion = retarget.load_motion(SAMPLE)
    long = loop_motion(motion, 3)
    assert long.n_frames == 3 * motion.n_frames
    jumps = np.abs(np.diff(long.positions, axis=0)).max()
    assert jumps <= np.abs(np.diff(motion.positions, axis=0)).max() + 1e-12


def test_stream_latency_on_loopback():
    from retarget.bench.stages import stream_latency
    from tests.conftest import DATA, require

    clip = require(DATA / "mocap/bandai/dataset-2_raise-up-right-hand_normal_001.bvh")
    report = stream_latency(clip, "talos", rate=4.0)
    assert report["frames"] > 0 and report["malformed"] == 0
    assert 0 < report["latency_p50_ms"] <= report["latency_p99_ms"]


def test_usage_figures_come_with_their_ratio_to_the_floor():
    from retarget.bench.stages import BenchResult, usage_figures

    result = BenchResult(str(SAMPLE), "g1", 0)
    usage_figures(result, [SAMPLE], "g1", 1, stream=False, python_engine=True)
    engines = [c["engine"] for c in result.library]
    assert engines == ["auto", "python"]
    assert all(c["fps"] > 0 and c["ratio_to_floor"] > 0 for c in result.library)
    assert result.process[0]["seconds"] > 0 and result.process[0]["import_seconds"] > 0
    from retarget.bench.usage_table import format_usage

    text = "\n".join(format_usage(result.library, result.process, result.round_trip))
    assert "library call" in text and "whole process" in text
