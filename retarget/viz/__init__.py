"""See a trajectory: a meshcat preview (live, or a self-contained HTML animation) and a visual report.

Library entry points::

    import retarget
    import retarget.viz
    traj = retarget.load_trajectory("clip_talos.npz")
    motion = retarget.load_motion("clip.bvh")               # optional: the person beside the robot
    retarget.viz.preview(traj, motion)                               # live meshcat viewer, until Ctrl-C
    retarget.viz.preview(traj, motion, html="clip_talos.html")       # one offline HTML file
    retarget.viz.write_report(traj, "report/", motion=motion)        # PNG plots + summary.md + summary.json

Modules: :mod:`retarget.viz.scene` (what is drawn, per frame), :mod:`retarget.viz.meshes` (robot meshes
for meshcat), :mod:`retarget.viz.skeleton` (the person placed beside the robot),
:mod:`retarget.viz.viewer` (meshcat server, live preview, HTML export), :mod:`retarget.viz.browser`
(headless Chromium screenshots), :mod:`retarget.viz.series` (derived time series),
:mod:`retarget.viz.plots` (figures), :mod:`retarget.viz.report` (the report folder),
:mod:`retarget.viz.cli` (commands).
Entry points are imported on first use (meshcat and matplotlib load only when needed).
"""

from importlib import import_module

_LAZY = {
    "preview": "retarget.viz.viewer",
    "export_html": "retarget.viz.viewer",
    "Preview": "retarget.viz.viewer",
    "build_scene": "retarget.viz.scene",
    "Scene": "retarget.viz.scene",
    "write_report": "retarget.viz.report",
    "Report": "retarget.viz.report",
    "screenshot": "retarget.viz.browser",
}

__all__ = list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        # the viewer and the report import meshcat and matplotlib (slow): loaded on first use
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'retarget.viz' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
