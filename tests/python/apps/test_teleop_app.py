"""The browser view in a real headless browser (Debian's chromium through
Playwright) and with a real WebSocket client: only its own origin with the run's
token may connect (issue 9 defect 2: any page could drive the robot); the page
loads, shows the robot, and moving the virtual master moves the tip; slider
values are clamped and NaN refused without killing the display. The
screenshot is kept in tests/python/output/ for a person to look at."""

import http.server
import math
import os
import shutil
import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from ports import free_port

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (apt-get install chromium)")
OUT = Path(os.environ.get("CTRKIT_TEST_OUTPUT", Path(__file__).parents[1] / "output"))


@pytest.fixture(scope="module")
def app(default_fit):
    from ctrkit.apps.teleop import TeleopApp
    from ctrkit.io.scene_file import builtin_scene_path, load_scene

    a = TeleopApp(default_fit.model, load_scene(builtin_scene_path("beads_dupont2010")), port=free_port())
    a.start()
    yield a
    a.stop()


def _browser(pw):
    return pw.chromium.launch(executable_path=CHROMIUM, headless=True,
                              args=["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])


def _ws(app, origin, cookie=None, host=None):
    """A real WebSocket handshake with the viewer: 'open' or the refusal status.
    `host`: the name in the URL (and so the Host header), the socket still goes
    to the viewer (as after a DNS rebinding)."""
    import viser
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    sock = socket.create_connection(("127.0.0.1", app.port))
    try:
        with connect(f"ws://{host or f'127.0.0.1:{app.port}'}/", sock=sock, origin=origin,
                     additional_headers={"Cookie": cookie} if cookie else {},
                     subprotocols=[f"viser-v{viser.__version__}"], open_timeout=10):
            return "open"
    except InvalidStatus as exc:
        return exc.response.status_code


def test_websocket_needs_its_own_origin_and_the_token(app):
    me = f"http://127.0.0.1:{app.port}"
    cookie = f"{app.guard.cookie_name(app.port)}={app.guard.token}"
    assert _ws(app, "http://evil.example", cookie) == 403                   # foreign Origin
    assert _ws(app, me) == 403                                               # no token
    assert _ws(app, me, f"{app.guard.cookie_name(app.port)}=guess") == 403   # wrong token
    assert _ws(app, "http://evil.example:80", cookie, host="evil.example:80") == 403  # DNS rebinding: foreign Host
    assert _ws(app, me, cookie) == "open"                                    # the page's own origin with the token
    assert app.guard.refused == {"foreign Origin": 1, "no token": 2, "foreign Host": 1}


@needs_chromium
@pytest.mark.realtime
def test_a_foreign_page_cannot_connect_and_the_right_one_can_drive(app):
    from playwright.sync_api import sync_playwright

    OUT.mkdir(parents=True, exist_ok=True)
    # A page on another origin (another port) that tries to open the viewer's WebSocket.
    evil_dir = OUT / "evil"
    evil_dir.mkdir(exist_ok=True)
    (evil_dir / "index.html").write_text(
        "<script>const ws = new WebSocket('ws://127.0.0.1:%d/');"
        "ws.onopen = () => document.title = 'open'; ws.onerror = () => document.title = 'refused';</script>"
        % app.port)
    handler = lambda *a, **k: http.server.SimpleHTTPRequestHandler(*a, directory=str(evil_dir), **k)  # noqa: E731
    evil = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=evil.serve_forever, daemon=True).start()
    refused_before = dict(app.guard.refused)
    try:
        with sync_playwright() as pw:
            browser = _browser(pw)
            page = browser.new_page(viewport={"width": 1200, "height": 800})
            page.goto(f"http://127.0.0.1:{evil.server_address[1]}/index.html")
            page.wait_for_function("document.title !== ''", timeout=15000)
            assert page.title() == "refused"
            # The viewer's page without the token: refused.
            resp = page.goto(f"http://127.0.0.1:{app.port}/")
            assert resp.status == 403
            # The URL printed on start: the page connects and drives the robot.
            page.goto(app.url)
            page.wait_for_selector("canvas", timeout=30000)
            deadline = time.time() + 20
            while not app.server.get_clients() and time.time() < deadline:
                time.sleep(0.2)
            assert app.server.get_clients(), "the page with the token connected"
            time.sleep(2.0)
            start = np.array(app._last["slave_position"])
            target = np.array(app.gizmo.position) + [0.0, 0.0, 0.004]  # l1 can do this from home
            app.gizmo.position = tuple(target)  # as a drag of the gizmo would
            app._set_mode("gizmo")
            time.sleep(2.0)
            end = np.array(app._last["slave_position"])
            page.screenshot(path=str(OUT / "teleop.png"))
            browser.close()
    finally:
        evil.shutdown()
    assert app.guard.refused.get("foreign Origin", 0) > refused_before.get("foreign Origin", 0)
    assert np.linalg.norm(end - start) > 0.003  # the tip followed the master
    assert np.linalg.norm(end - target) < 0.0005
    assert (OUT / "teleop.png").stat().st_size > 20000


@pytest.mark.realtime
def test_sliders_are_clamped_and_nan_refused_and_the_display_survives(app):
    lo, hi = app.robot.joint_limits[3]
    s = app.sliders[3]  # l1, shown in mm
    s.value = 1e6
    app._slider_moved(3)  # as an update from the page
    assert app._slider_q[3] == pytest.approx(hi)
    assert float(s.value) == pytest.approx(hi * 1000)
    s.value = float("nan")
    app._slider_moved(3)
    assert app._slider_q[3] == pytest.approx(hi) and math.isfinite(float(s.value))
    assert app.refused_values >= 2
    updates = app.updates
    time.sleep(1.0)
    assert app.updates > updates  # the display thread kept going
    assert np.all(np.isfinite(app._last["q_desired"]))
    app._slider_q[3] = 0.5 * (lo + hi)
    app._set_mode("gizmo")


def test_the_panel_names_units_and_the_scale(app):
    names = [s.label for s in app.sliders]
    assert names[0].endswith("[deg]") and names[3].endswith("[mm]")
    assert "3x their diameter" in app.status.content and "1 cm" in app.status.content


def test_a_bead_task_the_planner_refuses_is_said_and_the_app_goes_on(app, capsys):
    """Start bead task on a scene whose bead the robot cannot approach (1 m above it): the
    planner's SceneError is one line on stdout (it was a traceback in the button's thread)."""
    import numpy as np

    from ctrkit.io.scene_file import Die, Scene

    far = Scene("beads", "dupont2010", 0.002, (Die(np.array([0.0, 0.0, 1.0]), 0.005, np.eye(3), 1.05, (0,)),))
    saved, app.scene = app.scene, far
    try:
        app.bead_task()
    finally:
        app.scene = saved
    out = capsys.readouterr().out
    assert "ctrkit teleop: no bead task: bead 1 cannot be approached" in out
