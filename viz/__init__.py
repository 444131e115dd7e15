"""viz: see a trajectory. A meshcat preview (live, or a self-contained HTML animation) and a visual report.

Library entry points::

    import retarget, viz
    traj = retarget.load_trajectory("clip_talos.npz")
    motion = retarget.load_motion("clip.bvh")               # optional: the person beside the robot
    viz.preview(traj, motion)                               # live meshcat viewer, until Ctrl-C
    viz.preview(traj, motion, html="clip_talos.html")       # one offline HTML file
    viz.write_report(traj, "report/", motion=motion)        # PNG plots + summary.md + summary.json

Modules: :mod:`viz.scene` (what is drawn, per frame), :mod:`viz.meshes` (robot meshes for meshcat),
:mod:`viz.skeleton` (the person placed beside the robot), :mod:`viz.viewer` (meshcat server, live preview, HTML
export), :mod:`viz.browser` (headless Chromium screenshots), :mod:`viz.series` (derived time series),
:mod:`viz.plots` (figures), :mod:`viz.report` (the report folder), :mod:`viz.cli` (commands).
Entry points are imported on first use (meshcat and matplotlib load only when needed).
"""

from importlib import import_module

_LAZY = {
    "preview": "viz.viewer",
    "export_html": "viz.viewer",
    "Preview": "viz.viewer",
    "build_scene": "viz.scene",
    "Scene": "viz.scene",
    "write_report": "viz.report",
    "Report": "viz.report",
    "screenshot": "viz.browser",
}

__all__ = list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'viz' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
