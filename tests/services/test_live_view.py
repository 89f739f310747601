"""`sapling up --serve-web`: a real run, Rerun's web viewer of it in headless Chromium, the live data on screen."""

from __future__ import annotations

import io
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from services.bus import free_tcp_endpoint

from .browser import CHROMIUM, Browser


def _free_port() -> int:
    return int(free_tcp_endpoint().rsplit(":", 1)[1])


def map_grey_pixels(png: bytes) -> int:
    """Pixels of the map's unknown-cell grey (128): the occupancy grid on screen (an empty viewer has none)."""
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    return int((np.abs(img - 128) <= 3).all(axis=2).sum())


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run installs it)")
def test_serve_web_shows_the_live_run_in_a_browser(tmp_path: Path) -> None:
    web = _free_port()
    proc = subprocess.Popen([sys.executable, "-m", "services.cli", "up", "--scenario", "tour", "--speed", "1",
                             "--max-sim-time", "120", "--record", str(tmp_path / "run"), "--endpoint",
                             free_tcp_endpoint(), "--serve-web", str(web), "--web-host", "127.0.0.1"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    try:
        url = None
        for line in proc.stdout:  # type: ignore[union-attr]
            lines.append(line)
            if "watch it live: " in line:
                url = line.split("watch it live: ", 1)[1].strip()
            if "every service is up" in line:
                break
        assert url and url.startswith(f"http://127.0.0.1:{web}/?url=rerun%2Bhttp"), "".join(lines)
        with Browser() as browser:
            browser.open(url)
            grey = 0
            end = time.monotonic() + 120  # the viewer's wasm starts in 20-30 s on the software rasterizer
            while time.monotonic() < end and grey < 20_000:
                time.sleep(1.0)  # a screenshot a second while the viewer starts (polling the screen itself)
                try:
                    grey = map_grey_pixels(browser.screenshot(tmp_path / "live.png"))
                except RuntimeError:  # the page is still loading: no frame to capture yet
                    continue
            assert grey >= 20_000, f"the map never showed in the web viewer (see {tmp_path / 'live.png'})"
    finally:
        proc.terminate()
        rest, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, "".join(lines) + rest
    assert (tmp_path / "run" / "run.rrd").stat().st_size > 0  # the file is written as always
