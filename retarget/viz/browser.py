"""Headless Chromium screenshots of a preview (or of any page).

Chromium renders the meshcat page (WebGL falls back to its software rasteriser with
``--disable-gpu``) and, with a virtual time budget, runs the animation for that long before the
shot. The network is cut off (every request goes to a dead proxy; loopback and ``file:``/``data:``
still work), so a page that renders proves it needs nothing from outside.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

CHROMIUM_CANDIDATES = ("/usr/bin/chromium", "chromium", "chromium-browser", "google-chrome")


def find_chromium() -> str | None:
    """Path of a Chromium executable, or ``None``."""
    for name in CHROMIUM_CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(target: str | Path, png: str | Path, size: tuple[int, int] = (1024, 768),
               budget_ms: int = 3000, chromium: str | None = None, timeout_s: float = 120.0) -> Path:
    """Load a file or URL in headless Chromium and save a screenshot.

    Args:
        target: an HTML file or an ``http://`` URL.
        png: the screenshot to write.
        size: window (width, height) in pixels.
        budget_ms: virtual time the page runs before the shot (the animation advances by it).

    Raises:
        FileNotFoundError: no Chromium.
        RuntimeError: Chromium failed or wrote no image.
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise FileNotFoundError("chromium not found (apt-get install chromium)")
    is_url = str(target).startswith(("http://", "https://", "file://"))
    url = str(target) if is_url else Path(target).resolve().as_uri()
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="viz-chromium-") as profile:
        args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars",
                "--enable-unsafe-swiftshader", "--proxy-server=http://127.0.0.1:9",
                f"--user-data-dir={profile}", f"--screenshot={png}",
                f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={int(budget_ms)}", url]
        run = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s)
    if run.returncode != 0 or not png.is_file():
        tail = (run.stderr or run.stdout).strip().splitlines()[-3:]
        raise RuntimeError(f"chromium failed (exit {run.returncode}): {' | '.join(tail)}")
    return png

