"""Loop timing with the browser view open versus headless.

    python benchmarks/bench_view_load.py MODEL_FILE [--seconds 20]

Runs the 1 kHz loop following a 2 mm, 2 Hz sinusoid (commanded from the view's
30 Hz thread in both runs), once without a browser and once with Debian's
chromium (headless, software WebGL) rendering the page, and prints the
lateness of both.
"""

import argparse
import math
import shutil
import socket
import threading
import time

import numpy as np

import ctrkit
from ctrkit.apps.teleop import TeleopApp
from ctrkit.model import load_model


def free_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    p = s.getsockname()[1]
    s.close()
    return p


def run(model, seconds, browser):
    port = free_port()
    app = TeleopApp(model, None, port=port)
    app.record = None
    lat = []
    orig = app._draw

    def draw(d):  # keep every cycle's lateness as the view drains it
        lat.append(d["lateness_us"].copy())
        orig(d)

    app._draw = draw
    q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])
    app.q_home = q0
    out = model.evaluate(q0)
    p0, t0 = out.position[0], out.tangent[0]
    app.start()
    stop = threading.Event()

    def wiggle():
        start = time.time()
        while not stop.is_set():
            t = time.time() - start
            app.gizmo.position = tuple(p0 + [0.002 * math.sin(2 * math.pi * 2 * t), 0, 0])
            time.sleep(1 / 60)

    app.gizmo.wxyz = ctrkit.apps.teleop._wxyz_from_tangent(t0)
    th = threading.Thread(target=wiggle)
    th.start()
    if browser:
        from playwright.sync_api import sync_playwright

        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=shutil.which("chromium"), headless=True,
                                   args=["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
            page = b.new_page(viewport={"width": 1200, "height": 800})
            page.goto(f"http://127.0.0.1:{port}")
            page.wait_for_selector("canvas", timeout=30000)
            time.sleep(seconds)
            b.close()
    else:
        time.sleep(seconds)
    stop.set()
    th.join()
    app.stop()
    lat = np.concatenate(lat[5:])
    return float(np.median(lat)), float(np.percentile(lat, 99)), float(lat.max()), len(lat)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--seconds", type=float, default=20.0)
    a = ap.parse_args()
    model = load_model(a.model, ctrkit.load_robot("dupont2010"))
    for name, browser in (("headless", False), ("browser open", True)):
        med, p99, mx, n = run(model, a.seconds, browser)
        print(f"{name:13s}: {n} cycles, lateness median {med:.1f} us, p99 {p99:.1f} us, max {mx:.1f} us")


if __name__ == "__main__":
    main()
