"""``ctrkit teleop``: the live 3D view in the browser (viser) with a virtual master.

The 1 kHz loop runs in C++; this module only reads its telemetry and feedback
at display rate (30 Hz) and sends master commands: the pose of a draggable
transform gizmo (the virtual master), or the model tip of the joint sliders.
The page shows the tubes at their real diameters, the tip frame, the bead
scene, the master target and live readouts.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Optional

import numpy as np

from .. import _core
from ..io.plant_file import load_plant
from ..io.scene_file import Scene
from ..model import Model

TUBE_COLORS = [(70, 110, 200), (220, 140, 40), (60, 170, 90), (190, 60, 160), (120, 120, 120)]


def _wxyz_from_tangent(t: np.ndarray) -> tuple:
    """A quaternion (w, x, y, z) turning +z onto t."""
    t = t / np.linalg.norm(t)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, t)
    s = np.linalg.norm(axis)
    angle = math.atan2(s, float(z @ t))
    if s < 1e-12:
        return (1.0, 0.0, 0.0, 0.0) if t[2] > 0 else (0.0, 1.0, 0.0, 0.0)
    axis /= s
    return (math.cos(angle / 2), *(axis * math.sin(angle / 2)))


def _tangent_from_wxyz(wxyz) -> np.ndarray:
    w, x, y, z = wxyz
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


class TeleopApp:
    """The loop, an optional UDP master input, and the browser view."""

    def __init__(self, model: Model, scene: Optional[Scene] = None, port: int = 8080, udp_port: Optional[int] = None,
                 host: str = "127.0.0.1", record: Optional[str] = None, udp_address: str = "127.0.0.1",
                 allow_remote: bool = False):
        import viser

        self.model = model
        self.robot = model.robot
        self.scene = scene
        self.loop = _core.ControlLoop(model.core, _core.LoopSettings(), load_plant())
        self.udp = (_core.UdpMaster(self.loop, udp_address, udp_port, allow_remote)
                    if udp_port is not None else None)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.q_home = self.robot.home()
        self.mode = "gizmo"  # gizmo, sliders, hold, clutch
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self.display_rate = 30.0
        self.updates = 0
        self.record = record
        self._recorded: list = []
        self._build()

    # --- scene and widgets ----------------------------------------------------
    def _build(self) -> None:
        sc = self.server.scene
        # Frame the robot: it is a few centimetres across, in metres.
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.server.initial_camera.position = (0.22, -0.22, 0.26)
        self.server.initial_camera.look_at = (0.0, 0.01, 0.13)
        sc.add_grid("/ground", width=0.3, height=0.3, cell_size=0.01, position=(0.0, 0.0, 0.0))
        if self.scene is not None:
            for k, d in enumerate(self.scene.dice):
                sc.add_icosphere(f"/scene/die{k}", radius=d.inradius * 1.15, color=(235, 220, 180),
                                 position=tuple(d.center), opacity=0.6)
                top = d.post_top - d.center[2]
                sc.add_cylinder(f"/scene/post{k}", radius=0.0008, height=top, color=(40, 40, 40),
                                position=tuple(d.center + [0, 0, top / 2]))
            for j, b in enumerate(self.scene.beads):
                sc.add_icosphere(f"/scene/bead{j}", radius=self.scene.bead_diameter / 2, color=(200, 200, 210),
                                 position=tuple(b.center))
        out = self.model.evaluate(self.q_home)
        p0, t0 = out.position[0], out.tangent[0]
        self.gizmo = sc.add_transform_controls("/master", scale=0.02, position=tuple(p0), wxyz=_wxyz_from_tangent(t0))
        self.tip_frame = sc.add_frame("/tip", axes_length=0.008, axes_radius=0.0004)
        self.force_arrow = None
        self.tubes = []
        gui = self.server.gui
        with gui.add_folder("Teleoperation"):
            self.status = gui.add_markdown("starting ...")
            b_home = gui.add_button("Home")
            b_hold = gui.add_button("Hold")
            b_clutch = gui.add_button("Clutch (re-register)")
            b_beads = gui.add_button("Start bead task")
        with gui.add_folder("Joints"):
            self.sliders = []
            lim = self.robot.joint_limits
            for j, name in enumerate(self.robot.joint_names):
                lo, hi = (-math.pi, math.pi) if not np.isfinite(lim[j]).all() else (lim[j, 0], lim[j, 1])
                step = 0.001 if j < self.robot.num_tubes else 0.0001
                s = gui.add_slider(name, min=float(lo), max=float(hi), step=step, initial_value=float(self.q_home[j]))
                s.on_update(lambda _e: self._set_mode("sliders"))
                self.sliders.append(s)
        self.gizmo.on_update(lambda _e: self._set_mode("gizmo"))
        b_home.on_click(lambda _e: self.home())
        b_hold.on_click(lambda _e: self._set_mode("hold"))
        b_clutch.on_click(lambda _e: self.clutch())
        b_beads.on_click(lambda _e: threading.Thread(target=self.bead_task, daemon=True).start())

    def _set_mode(self, mode: str) -> None:
        with self._lock:
            self.mode = mode

    # --- actions ----------------------------------------------------------------
    def home(self) -> None:
        """Joint sliders back to the home configuration (slider mode)."""
        for s, v in zip(self.sliders, self.q_home):
            s.value = float(v)
        self._set_mode("sliders")

    def clutch(self) -> None:
        """Re-registers master and slave: the gizmo jumps to the slave tip."""
        fb = self._feedback()
        if fb is not None:
            p, t = fb
            self.gizmo.position = tuple(p)
            self.gizmo.wxyz = _wxyz_from_tangent(t)
        self._set_mode("gizmo")

    def bead_task(self) -> None:
        """Drives the gizmo through the bead visits (the scripted operator, at display rate)."""
        if self.scene is None:
            return
        from .bead_task import plan_visits

        plan = plan_visits(self.scene, self.model, self.latest_joints())
        self._set_mode("gizmo")
        start = time.time()
        while not self._stop.is_set():
            t = time.time() - start
            if t > plan.times[-1]:
                break
            k = int(np.searchsorted(plan.times, t)) - 1
            k = max(0, min(k, len(plan.times) - 2))
            u = (t - plan.times[k]) / (plan.times[k + 1] - plan.times[k])
            u = u * u * u * (10 - 15 * u + 6 * u * u)
            p = plan.positions[k] + u * (plan.positions[k + 1] - plan.positions[k])
            tt = plan.tangents[k] + u * (plan.tangents[k + 1] - plan.tangents[k])
            self.gizmo.position = tuple(p)
            self.gizmo.wxyz = _wxyz_from_tangent(tt)
            time.sleep(1 / 60)

    # --- the display loop ---------------------------------------------------------
    def _feedback(self):
        tel = self._last
        if tel is None:
            return None
        return tel["slave_position"], tel["slave_tangent"]

    def latest_joints(self) -> np.ndarray:
        """The measured joints of the last telemetry record (home before the first)."""
        return self._last["q_measured"] if self._last is not None else self.q_home

    def start(self) -> None:
        """Starts the loop, the UDP master input (if any) and the display thread."""
        self._last = None
        self.loop.start(self.model.core, self.q_home)
        if self.udp is not None:
            self.udp.start()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stops everything started, and writes the recording (``record``)."""
        self._stop.set()
        if hasattr(self, "_thread"):
            self._thread.join(timeout=2)
        if self.udp is not None:
            self.udp.stop()
        self.loop.stop()
        self.server.stop()
        if self.record:
            self._save_recording()

    def _save_recording(self) -> None:
        from pathlib import Path

        from ..control.scripted import concat_telemetry
        from ..io.telemetry_file import write_telemetry_csv
        from ..io.trajectory_file import write_master_csv

        tel = concat_telemetry(self._recorded + [self.loop.drain(self.model.core)])
        out = Path(self.record)
        out.mkdir(parents=True, exist_ok=True)
        write_master_csv(out / "master.csv", tel)
        write_telemetry_csv(out / "telemetry.csv", tel, self.robot)

    def _command(self) -> None:
        with self._lock:
            mode = self.mode
        if mode == "gizmo":
            p = np.array(self.gizmo.position, dtype=float)
            t = _tangent_from_wxyz(self.gizmo.wxyz)
            self.loop.command(p, t)
        elif mode == "sliders":
            q = np.array([s.value for s in self.sliders], dtype=float)
            out = self.model.evaluate(q)
            self.loop.command(out.position[0], out.tangent[0])
        # hold: no command; the loop's watchdog holds the robot

    def _run(self) -> None:
        period = 1.0 / self.display_rate
        while not self._stop.is_set():
            t0 = time.time()
            if self.udp is None or self.mode != "gizmo":
                self._command()
            d = self.loop.drain(self.model.core)
            if self.record:
                self._recorded.append(d)
            if len(d["time"]):
                self._last = {k: v[-1] for k, v in d.items()}
                self._draw(d)
            time.sleep(max(0.0, period - (time.time() - t0)))

    def _draw(self, d) -> None:
        last = self._last
        q = last["q_measured"]
        try:
            shape = self.robot.shape(q, num=60, check_limits=False)
        except ValueError:
            return
        sc = self.server.scene
        for i in range(self.robot.num_tubes):
            pts = shape.position[shape.present[:, i]]
            if len(pts) < 2:
                continue
            od = self.robot.spec.canonical["tubes"][i]["outer_diameter"] or 0.001
            sc.add_spline_catmull_rom(f"/robot/tube{i}", points=pts, thickness=od, thickness_units="world",
                                      color=TUBE_COLORS[i % len(TUBE_COLORS)])
        self.tip_frame.position = tuple(last["slave_position"])
        self.tip_frame.wxyz = _wxyz_from_tangent(np.asarray(last["slave_tangent"]))
        f = np.asarray(last["force"])
        err = np.linalg.norm(np.asarray(last["slave_position"]) - np.asarray(last["master_position"])) * 1e3
        flags = [_core.SAFETY_MEANINGS[name] for name, bit in _core.SAFETY_FLAGS.items() if int(last["safety"]) & bit]
        lat = d["lateness_us"]
        self.status.content = (
            f"**tip error** {err:.2f} mm  \n**force** ({f[0]:.2f}, {f[1]:.2f}, {f[2]:.2f}) N  \n"
            f"**loop** {int(self.loop.cycles)} cycles, lateness median {np.median(lat):.0f} us, "
            f"max {lat.max():.0f} us, SCHED_FIFO {'yes' if self.loop.realtime_granted else 'no'}  \n"
            f"**IK** {_core.IK_STATUS[int(last['ik_status'])]}, {int(last['ik_iterations'])} iterations, "
            f"{float(last['ik_us']):.0f} us  \n**mode** {self.mode}" + (f"  \n**safety** {', '.join(flags)}" if flags else ""))
        self.updates += 1


def run_teleop(model: Model, scene: Optional[Scene], port: int, udp_port: Optional[int],
               record: Optional[str] = None, udp_address: str = "127.0.0.1", allow_remote: bool = False) -> None:
    """``ctrkit teleop``: runs the app until Ctrl-C."""
    app = TeleopApp(model, scene, port, udp_port, record=record, udp_address=udp_address,
                    allow_remote=allow_remote)
    app.start()
    print(f"ctrkit teleop: open http://127.0.0.1:{port} (Ctrl-C to stop)"
          + (f"; UDP master input on {udp_address}:{app.udp.port}" if app.udp is not None else ""))
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        app.stop()
