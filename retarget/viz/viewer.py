"""Play a trajectory in meshcat: a live viewer in the browser, or a self-contained HTML file.

Both ways draw the same :class:`retarget.viz.scene.Scene` into a meshcat server (a subprocess this module
starts and stops) and hand the browser a meshcat animation (``meshcat.animation.Animation`` +
``set_animation``), so three.js plays it on its own clock: real time, looped with ``loop=True``
(otherwise once, holding the last frame; meshcat's "Animations" panel replays, pauses, scrubs and
changes the speed).

* live: :func:`preview` prints the viewer URL, opens it (unless ``open_browser=False``) and keeps the
  server until Ctrl-C (or returns at once with ``block=False``; call :meth:`Preview.close`).
* HTML: :func:`preview` with ``html=`` writes meshcat's static export (``static_html()``): the viewer
  JavaScript, every mesh and the animation inlined as ``data:`` URLs, nothing fetched from the
  network or disk. :func:`scene_commands` reads the embedded commands back;
  :func:`external_references` lists anything that would load from outside the file.
"""

from __future__ import annotations

import base64
import contextlib
import io
import re
import time
import warnings
import webbrowser
from dataclasses import dataclass, field
from pathlib import Path

import umsgpack

with warnings.catch_warnings():  # meshcat imports pyzmq's deprecated ioloop shim on the way
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat

from retarget.errors import OptionError
from retarget.files import atomic_write_bytes
from retarget.viz.scene import Progress, Scene, build_scene


class Viewer:
    """A meshcat server subprocess and a client connected to it (use as a context manager).

    Attributes:
        vis: the ``meshcat.Visualizer``.
        url: the viewer's web address.
    """

    def __init__(self) -> None:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
            self.vis = meshcat.Visualizer()
        self.url: str = self.vis.url()

    def close(self) -> None:
        """Stop the server and drop the connection."""
        window = self.vis.window
        proc = getattr(window, "server_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        with contextlib.suppress(Exception):
            window.zmq_socket.close(linger=0)

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class Preview:
    """What :func:`preview` did.

    Attributes:
        scene: the scene drawn.
        url: the live viewer's address (``None`` for an HTML export).
        html: the file written (``None`` for a live preview).
        size_bytes: size of the HTML file.
    """

    scene: Scene
    url: str | None = None
    html: Path | None = None
    size_bytes: int = 0
    viewer: Viewer | None = field(default=None, repr=False)

    def close(self) -> None:
        """Stop the live viewer's server (no-op for an export)."""
        if self.viewer is not None:
            self.viewer.close()
            self.viewer = None


def _load(vis, scene: Scene, loop: bool, max_fps: float, progress: Progress | None) -> None:
    scene.send(vis, progress)
    vis.set_animation(scene.animation(vis, max_fps=max_fps), play=True,
                      repetitions=float("inf") if loop else 1)


def _html_target(path: str | Path) -> Path:
    path = Path(path)
    if path.is_dir():
        raise OptionError(f"{path}: is a folder; --html takes a file name (e.g. clip.html)")
    return path


def export_html(scene: Scene, path: str | Path, loop: bool = False, max_fps: float = 30.0,
                progress: Progress | None = None) -> Path:
    """Write the scene and its animation as one self-contained HTML file (atomically).

    Args:
        scene: the :class:`Scene` to export.
        path: the output file.
        loop: repeat the animation forever (otherwise play once and hold the last frame).
        max_fps: key frames per second kept in the animation (three.js interpolates between them).
    """
    path = _html_target(path)
    with Viewer() as viewer:
        _load(viewer.vis, scene, loop, max_fps, progress)
        html = viewer.vis.static_html()
    atomic_write_bytes(path, html.encode("utf-8"))
    return path


def preview(trajectory, motion=None, html: str | Path | None = None, loop: bool = False,
            open_browser: bool = True, block: bool = True, robot=None, max_fps: float = 30.0,
            progress: Progress | None = None, announce=print, trajectory_path=None) -> Preview:
    """Show a trajectory in meshcat, live or as an HTML file.

    Args:
        trajectory: a :class:`retarget.trajectory.Trajectory`.
        motion: the capture it came from (:func:`retarget.load_motion`): draws the person beside
            the robot, scaled to its size.
        html: write a self-contained animation file there instead of serving it live.
        loop: repeat the animation forever.
        open_browser: open the live viewer in the default browser.
        block: keep serving until Ctrl-C (live only); ``False`` returns with the server running.
        robot: an :class:`ik.robot.Robot` or robot name (default ``trajectory.robot``).
        max_fps: key frames per second kept in the animation.
        progress: optional callback (stage, done, total).
        announce: where the live viewer's URL is reported (``print``; ``None`` for silence).
        trajectory_path: the file the trajectory came from, named in errors.

    Returns:
        A :class:`Preview`; close it when ``block=False``.

    Raises:
        InputError: the trajectory does not fit the robot, or ``motion`` is not its source.
        OptionError: ``html`` names a folder.
    """
    if html is not None:
        html = _html_target(html)
    scene = build_scene(trajectory, robot=robot, motion=motion, progress=progress,
                        trajectory_path=trajectory_path)
    if html is not None:
        out = export_html(scene, html, loop=loop, max_fps=max_fps, progress=progress)
        return Preview(scene=scene, html=out, size_bytes=out.stat().st_size)
    viewer = Viewer()
    try:
        _load(viewer.vis, scene, loop, max_fps, progress)
        if announce:
            announce(f"meshcat viewer: {viewer.url}")
        if open_browser:
            webbrowser.open(viewer.url, new=2)
        result = Preview(scene=scene, url=viewer.url, viewer=viewer)
        if not block:
            return result
        if announce:
            announce("playing; press Ctrl-C to stop")
        try:
            while viewer.vis.window.server_proc.poll() is None:
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
    except BaseException:
        viewer.close()
        raise
    result.close()
    return result


# -- reading an export back -----------------------------------------------------------------------
_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')


def scene_commands(html: str) -> list[dict]:
    """The meshcat commands (decoded msgpack dicts: type, path, object / animations...) in an export."""
    return [umsgpack.unpackb(base64.b64decode(m.group(1))) for m in _COMMAND.finditer(html)]


_EXTERNAL = (
    re.compile(r"<(?:script|img|iframe|embed|source|audio|video)\b[^>]*\bsrc\s*=", re.I),
    re.compile(r"<link\b[^>]*\bhref\s*=", re.I),
    re.compile(r"@import\b", re.I),
    re.compile(r"url\(\s*['\"]?(?!data:)(?:https?:|//)", re.I),
    re.compile(r"""(?:fetch|open|importScripts|import)\s*\(\s*['"`](?!data:)[a-z]+://""", re.I),
    re.compile(r"""\bsrc\s*=\s*['"`]https?://""", re.I),
)


def external_references(html: str) -> list[str]:
    """Snippets of the page that would load something from outside it (empty: self-contained).

    Looks for ``src``/``href`` attributes, CSS ``@import``/``url(...)`` and ``fetch``/``import`` of
    non-``data:`` URLs; XML namespace names (``http://www.w3.org/...``) are not loads and pass.
    """
    found = []
    for pattern in _EXTERNAL:
        for m in pattern.finditer(html):
            found.append(html[max(0, m.start() - 20):m.end() + 60])
    return found
