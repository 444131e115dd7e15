"""retarget.viz.viewer / viz.browser: the self-contained HTML animation, its rendering in headless
Chromium, the live server."""

from __future__ import annotations

import asyncio
import re

import numpy as np
import pytest

from tests.conftest import DATA, converted, require

WAVE = DATA / "mocap" / "bandai" / "dataset-2_wave-right-hand_normal_001.bvh"


def read_png(path) -> np.ndarray:
    """(H, W, 3) uint8 pixels of a PNG, rows top to bottom."""
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def changed_mask(image: np.ndarray, reference: np.ndarray, threshold: float = 24.0) -> np.ndarray:
    """(H, W) bool: pixels whose colour differs from the reference by more than ``threshold``
    (0-255, max channel)."""
    assert image.shape == reference.shape
    return np.max(np.abs(image.astype(np.int16) - reference.astype(np.int16)), axis=2) > threshold


def coverage(mask: np.ndarray) -> dict[str, float]:
    """Share of the image a mask (H, W) covers and its bounding box (fractions of width and height)."""
    share = float(mask.mean())
    if not mask.any():
        return {"share": share, "left": 0.0, "right": 0.0, "top": 0.0, "bottom": 0.0}
    rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
    h, w = mask.shape
    return {"share": share, "left": cols[0] / w, "right": (cols[-1] + 1) / w, "top": rows[0] / h,
            "bottom": (rows[-1] + 1) / h}


def colour_spread(image: np.ndarray) -> float:
    """Standard deviation of the pixel values (0 for a blank image)."""
    return float(image.astype(float).std())


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The wave clip on TALOS with the person, exported twice: as is, and with the robot hidden."""
    from retarget.viz.scene import build_scene
    from retarget.viz.viewer import export_html

    motion, traj = converted(require(WAVE), "talos")
    scene = build_scene(traj, motion=motion)
    folder = tmp_path_factory.mktemp("viewer")
    shown = export_html(scene, folder / "wave_talos.html")
    scene.hidden = {"robot"}
    empty = export_html(scene, folder / "wave_talos_empty.html")
    scene.hidden = set()
    return traj, scene, shown, empty


def test_export_embeds_meshes_and_the_animation(exported):
    from ik.robot import load_robot
    from retarget.viz.meshes import visual_model
    from retarget.viz.viewer import external_references, scene_commands

    traj, scene, html_path, _ = exported
    html = html_path.read_text()
    commands = scene_commands(html)
    kinds = [c["type"] for c in commands]
    assert kinds.count("set_animation") == 1
    assert kinds.count("set_object") == len(scene.objects)
    # every URDF mesh travels inside the page, byte for byte
    _, visuals = visual_model(load_robot("talos").profile.urdf)
    sizes = sorted(len(g["data"].data) for c in commands if c["type"] == "set_object"
                   for g in c["object"]["geometries"] if g["type"] == "_meshfile_geometry")
    files = sorted(len(open(g.meshPath, "rb").read()) for g in visuals.geometryObjects
                   if g.meshPath.lower().endswith(".stl"))
    assert sizes == files and len(files) == 47
    # the animation: one clip per moving node, keyed on every frame (30 fps clip), at the clip's rate
    anim = next(c for c in commands if c["type"] == "set_animation")
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert len(clips) == len(scene.tracks)
    for path, track in scene.tracks.items():
        clip = clips[f"/meshcat/retarget/{path}"]
        assert clip["fps"] == traj.fps
        positions = next(t for t in clip["tracks"] if t["name"] == ".position")
        assert [k["time"] for k in positions["keys"]] == list(range(traj.n_frames))
        np.testing.assert_allclose([k["value"] for k in positions["keys"]], track.position, atol=1e-12)
    assert anim["options"] == {"play": True, "repetitions": 1}
    # nothing outside the file: no src/href/fetch of a URL, and no URL but XML namespace names
    assert external_references(html) == []
    urls = set(re.findall(r"https?://[^\s\"'<>)\\]+", html))
    assert all(u.startswith("http://www.w3.org/") for u in urls), urls
    assert html.count('fetch("data:application/octet-binary;base64,') == len(commands)


@pytest.fixture(scope="module")
def shots(exported, tmp_path_factory):
    """Chromium screenshots: the robot at 0.3 s (lead-in) and 2.0 s (waving), and the robot-less scene
    at 2.0 s."""
    from retarget.viz.browser import find_chromium, screenshot

    if find_chromium() is None:
        pytest.skip("chromium not installed (apt-get install chromium)")
    _, _, shown, empty = exported
    folder = tmp_path_factory.mktemp("shots")
    jobs = {"early": (shown, 300), "late": (shown, 2000), "empty": (empty, 2000)}
    return {k: read_png(screenshot(html, folder / f"{k}.png", (1024, 768), budget))
            for k, (html, budget) in jobs.items()}


def test_headless_chromium_draws_the_robot_offline(shots):
    late, empty = shots["late"], shots["empty"]
    assert late.shape == (768, 1024, 3)
    assert colour_spread(late) > 20 and colour_spread(empty) > 5  # neither blank
    robot = coverage(changed_mask(late, empty))
    # the robot covers a sensible share of the picture, framed inside it, not cut by the edges
    assert 0.04 < robot["share"] < 0.5, robot
    assert (robot["top"] > 0.02 and robot["bottom"] < 0.98
            and robot["left"] > 0.02 and robot["right"] < 0.98), robot
    assert robot["bottom"] - robot["top"] > 0.5, robot  # a whole standing robot: more than half the height


def test_the_animation_plays(shots):
    # 0.3 s: standing in the lead-in, arms down; 2.0 s: the right hand up, waving. The poses differ visibly.
    moved = changed_mask(shots["late"], shots["early"]).mean()
    assert moved > 0.01, moved


def test_live_viewer_serves_the_scene():
    """preview() starts a meshcat server; a websocket client (what the browser runs) receives the
    whole scene."""
    import umsgpack
    from tornado.websocket import websocket_connect

    from retarget.viz import preview

    _, traj = converted(require(WAVE), "talos")
    lines = []
    result = preview(traj, open_browser=False, block=False, announce=lines.append, loop=True)
    try:
        assert lines == [f"meshcat viewer: {result.url}"] and result.url.startswith("http://127.0.0.1:")
        scene = result.scene

        async def receive():
            ws = await websocket_connect(result.url.replace("http://", "ws://").replace("/static/", "/"))
            seen = []
            while sum(c["type"] == "set_object" for c in seen) < len(scene.objects) or not any(
                    c["type"] == "set_animation" for c in seen):
                message = await asyncio.wait_for(ws.read_message(), timeout=20)
                assert message is not None
                seen.append(umsgpack.unpackb(message))
            ws.close()
            return seen

        seen = asyncio.run(receive())
        anim = next(c for c in seen if c["type"] == "set_animation")
        assert anim["options"]["repetitions"] == float("inf")  # --loop
        assert len(anim["animations"]) == len(scene.tracks)
        proc = result.viewer.vis.window.server_proc
    finally:
        result.close()
    assert proc.poll() is not None  # the server is gone


WALK = DATA / "mocap" / "bandai" / "dataset-1_walk_normal_001.bvh"


def test_export_draws_the_footsteps(tmp_path):
    """A stepping trajectory's footsteps reach the page: a flat box per footstep, placed as the scene says."""
    from retarget.viz.scene import build_scene
    from retarget.viz.viewer import export_html, scene_commands

    _, traj = converted(require(WALK), "talos", stabilise=False)
    scene = build_scene(traj)
    commands = scene_commands(export_html(scene, tmp_path / "walk_talos.html").read_text())
    prefix = "/meshcat/retarget/markers/footsteps/"
    objects = {c["path"]: c["object"] for c in commands
               if c["type"] == "set_object" and c["path"].startswith(prefix)}
    placed = {c["path"]: c["matrix"] for c in commands
              if c["type"] == "set_transform" and c["path"].startswith(prefix)}
    assert len(objects) == len(placed) == len(traj.footsteps)
    for path, obj in objects.items():
        (geometry,) = obj["geometries"]
        assert geometry["type"] == "BoxGeometry" and geometry["depth"] <= 0.005
        matrix = np.asarray(placed[path]).reshape(4, 4).T  # three.js matrices are column-major
        np.testing.assert_allclose(matrix, scene.placements[path.removeprefix("/meshcat/retarget/")],
                                   atol=1e-6)
