"""The usage figures of ``retarget bench`` as markdown tables (:mod:`retarget.bench.usage`,
:mod:`retarget.bench.round_trip`)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["format_usage"]


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return ["", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + [
        "| " + " | ".join(row) + " |" for row in rows]


def format_usage(library: list[dict], process: list[dict], round_trip: list[dict]) -> list[str]:
    """Lines of up to three tables: library calls, whole processes, live round trips (ratios to the
    kinematic floor of the same clip's frames, measured in the same run)."""
    lines: list[str] = []
    if library:
        lines += _table(["library call (load_motion + convert)", "engine", "clip frames", "seconds",
                         "clip frames/s", "first call s", "/ floor"],
                        [[Path(c["clip"]).name, c["engine"], str(c["clip_frames"]), f"{c['seconds']:.4f}",
                          f"{c['fps']:.0f}", f"{c['first_seconds']:.3f}", f"{c['ratio_to_floor']:.1f}x"]
                         for c in library])
    if process:
        lines += _table(["whole process (retarget convert -o OUT.npz)", "seconds", "of which import",
                         "/ floor"],
                        [[Path(p["clip"]).name, f"{p['seconds']:.3f}", f"{p['import_seconds']:.3f}",
                          f"{p.get('ratio_to_floor', float('nan')):.0f}x"] for p in process])
    if round_trip:
        lines += _table(["live round trip (sender process, real time)", "Hz", "frames", "dropped", "p50 ms",
                         "p99 ms", "max ms", "p50 / floor", "p99 / floor", "server p50 / p99 ms"],
                        [[Path(r["clip"]).name, f"{r['fps']:.0f}", str(r["frames"]), str(r["dropped"]),
                          f"{r['latency_p50_ms']:.2f}", f"{r['latency_p99_ms']:.2f}",
                          f"{r['latency_max_ms']:.2f}", f"{r['ratio_p50_to_floor']:.0f}x",
                          f"{r['ratio_p99_to_floor']:.0f}x",
                          f"{r['server_p50_ms']:.2f} / {r['server_p99_ms']:.2f}"] for r in round_trip])
    return lines
