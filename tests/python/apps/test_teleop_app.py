"""The browser view in a real headless browser (Debian's chromium through
Playwright): the page loads, shows the robot, and moving the virtual master
moves the tip. The screenshot is kept in tests/python/output/ for a person to look at."""

import os
import shutil
import socket
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (apt-get install chromium)")


def _free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_page_shows_the_robot_and_the_virtual_master_moves_the_tip(default_fit):
    from playwright.sync_api import sync_playwright

    from ctrkit.io.scene_file import builtin_scene_path, load_scene
    from ctrkit.apps.teleop import TeleopApp

    port = _free_port()
    app = TeleopApp(default_fit.model, load_scene(builtin_scene_path("beads_dupont2010")), port=port)
    app.start()
    out_dir = Path(os.environ.get("CTRKIT_TEST_OUTPUT", Path(__file__).parents[1] / "output"))
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                                         args=["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
            page = browser.new_page(viewport={"width": 1200, "height": 800})
            page.goto(f"http://127.0.0.1:{port}")
            page.wait_for_selector("canvas", timeout=30000)
            time.sleep(3.0)
            assert app.server.get_clients(), "the page connected to the viewer"
            start = np.array(app._last["slave_position"])
            target = np.array(app.gizmo.position) + [0.0, 0.0, 0.004]  # l1 can do this from home
            app.gizmo.position = tuple(target)  # as a drag of the gizmo would
            app._set_mode("gizmo")
            time.sleep(2.0)
            end = np.array(app._last["slave_position"])
            page.screenshot(path=str(out_dir / "teleop.png"))
            browser.close()
        assert np.linalg.norm(end - start) > 0.003  # the tip followed the master
        assert np.linalg.norm(end - target) < 0.0005
        assert (out_dir / "teleop.png").stat().st_size > 20000
        assert app.updates > 30  # the view kept refreshing
    finally:
        app.stop()
