"""``ctrkit teleop``: the live 3D view in the browser (viser) with a virtual master.

The 1 kHz loop runs in C++; this module only reads its telemetry and feedback
at display rate (30 Hz) and sends master commands: the pose of a draggable
transform gizmo (the virtual master), or the model tip of the joint sliders.
The page shows the tubes (their diameters exaggerated DIAMETER_SCALE times, one
saturated colour each), the base, a 1 cm grid, the tip frame, the bead scene,
the master target, live readouts and every safety flag the loop raises; with a
scene's anatomy (the loop keeping the tubes clear of it, docs/clearance.md) the
meshes semi-transparent, the closest approach between the tubes and them (a line,
green when clear of the scene's clearance, red when not) and the clearance.

Only a page of the viewer's own origin that knows the run's secret token may
connect (web_guard.py); slider values are clamped to the joint limits and
non-finite ones refused. ``--record`` streams the session to disk as it runs:
one thread drains the loop and is the only writer of the recording (flushed
each drain, whole after SIGTERM); the drawing only reads what it drained, so a
slow display loses no cycle, and a cycle the loop dropped is counted and printed.
"""

from __future__ import annotations

import contextlib
import io
import math
import threading
import time
from pathlib import Path
from typing import Optional

import numpy as np

from .. import _core
from ..control.loop import Loop
from ..io.plant_file import load_plant
from ..io.scene_file import Scene
from ..model import Model
from .web_guard import WebGuard, guarded

# Saturated, distinguishable colours, tube 1 (outermost) first.
TUBE_COLORS = [(0, 114, 230), (230, 60, 30), (20, 170, 60), (200, 30, 200), (240, 170, 0), (0, 190, 200)]
DIAMETER_SCALE = 3.0  # the tubes are drawn at 3x their outer diameter so that a 1 mm tube is visible
GRID_CELL_M = 0.01    # 1 cm grid cells
DRAIN_RATE = 50.0     # Hz: the recording thread drains the loop's telemetry this often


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


class SessionSummary:
    """What a session did, accumulated from every drained telemetry batch by the one drain
    thread (the only writer; read once that thread has ended): printed when teleop stops,
    so a headless run (`--duration`, no browser) says how it went."""

    _BINS = 20_000  # lateness histogram, 1 us bins; later cycles count in the last

    def __init__(self):
        self.cycles = 0
        self.lateness = np.zeros(self._BINS, dtype=np.int64)
        self.lateness_max = 0.0
        self.tip_error_max = 0.0
        self.flag_cycles = {}
        self.clearance_min = math.inf

    def add(self, d) -> None:
        """Counts one drained telemetry batch (``Loop.drain``'s structured array)."""
        n = len(d["time"])
        if n == 0:
            return
        self.cycles += n
        lat = np.nan_to_num(np.asarray(d["lateness_us"], dtype=float), nan=0.0)
        self.lateness += np.bincount(np.clip(lat, 0, self._BINS - 1).astype(np.int64), minlength=self._BINS)
        self.lateness_max = max(self.lateness_max, float(lat.max()))
        err = np.linalg.norm(np.asarray(d["slave_position"]) - np.asarray(d["master_position"]), axis=1)
        commanded = (np.asarray(d["safety"]) & _core.SAFETY_NO_COMMAND) == 0
        if commanded.any():
            self.tip_error_max = max(self.tip_error_max, float(np.nanmax(err[commanded])))
        for name, bit in _core.SAFETY_FLAGS.items():
            k = int(np.count_nonzero(np.asarray(d["safety"]) & bit))
            if k:
                self.flag_cycles[name] = self.flag_cycles.get(name, 0) + k
        c = np.asarray(d["clearance"], dtype=float) if "clearance" in d.dtype.names else np.empty(0)
        c = c[np.isfinite(c)]
        if c.size:
            self.clearance_min = min(self.clearance_min, float(c.min()))

    def _percentile(self, q: float) -> float:
        """The lateness below which a share q of the cycles fell, us (1 us bins)."""
        cum = np.cumsum(self.lateness)
        return float(np.searchsorted(cum, q * cum[-1]))

    def text(self, seconds: float) -> str:
        """The one summary line, for a session of `seconds`."""
        if self.cycles == 0:
            return f"ctrkit teleop: session {seconds:.1f} s, no cycles ran"
        flags = ", ".join(f"{name} in {k} cycles" for name, k in sorted(self.flag_cycles.items())) or "none"
        clear = (f"; clearance min {self.clearance_min * 1e3:.2f} mm" if math.isfinite(self.clearance_min) else "")
        return (f"ctrkit teleop: session {seconds:.1f} s, {self.cycles} cycles; lateness median "
                f"{self._percentile(0.5):.0f} us, p99 {self._percentile(0.99):.0f} us, max {self.lateness_max:.0f} us; "
                f"tip error max {self.tip_error_max * 1e3:.2f} mm (master to slave, while commanded); "
                f"safety flags: {flags}{clear}")


class TeleopApp:
    """The loop, an optional UDP master input, and the browser view."""

    def __init__(self, model: Model, scene: Optional[Scene] = None, port: int = 8080, udp_port: Optional[int] = None,
                 host: str = "127.0.0.1", record: Optional[str] = None, udp_address: str = "127.0.0.1",
                 allow_remote: bool = False, token: Optional[str] = None, source: Optional[str] = None,
                 settings=None):
        import viser

        self.model = model
        self.robot = model.robot
        self.scene = scene
        # `settings`: the loop's (with a scene's anatomy: clearance.loop_anatomy).
        self.loop = Loop(model, load_plant(), settings)
        self.anatomy = self.loop.settings.anatomy.anatomy
        # The closest approach drawn at display rate: the grid's clearance of the measured joints.
        self._approach = (_core.BackboneClearance(self.robot.core, self.anatomy, False) if self.anatomy is not None
                          else None)
        # An address or port it cannot listen on: RuntimeError "cannot bind ..." (cli/teleop.py: one line).
        self.udp = self.loop.udp_master(udp_address, udp_port, allow_remote) if udp_port is not None else None
        self.guard = WebGuard(token)
        # viser prints a banner with its own URL, which lacks the token (a page
        # opened from it is refused): keep it off the terminal; run_teleop prints
        # the URL to open, with the token.
        with guarded(self.guard), contextlib.redirect_stdout(io.StringIO()) as banner:
            self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.viser_banner = banner.getvalue()
        self.port = self.server.get_port()
        self.url = self.guard.url(self.port)
        self.q_home = self.robot.home()
        self.mode = "gizmo"  # gizmo, sliders, hold, clutch
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self.display_rate = 30.0
        self.updates = 0
        self.display_errors = 0
        self.refused_values = 0
        self.record = record
        #: how the command line named the robot or model (recorded with a session: replay uses it)
        self.source = source
        self._recorder = None
        self._last = None
        self._recent = None  # the last drained chunk, for the display
        self._loop_stopped = threading.Event()
        self.recorded_rows = 0
        self.lost_cycles = 0
        self.summary = SessionSummary()  # written by the drain thread only
        self._build()

    # --- scene and widgets ----------------------------------------------------
    def _joint_units(self, j: int):
        """(label unit, display scale): rotations in degrees, translations in millimetres."""
        return ("deg", 180.0 / math.pi) if j < self.robot.num_tubes else ("mm", 1000.0)

    def _build(self) -> None:
        # The panel first, so that it is drawn at once; the scene follows.
        gui = self.server.gui
        with gui.add_folder("Teleoperation"):
            self.status = gui.add_markdown(
                f"**{self.robot.name}**: loop starting; drag the gizmo (the virtual master) or move the sliders.  \n"
                f"Tubes drawn at {DIAMETER_SCALE:g}x their diameter; grid cells {GRID_CELL_M * 100:g} cm.")
            b_home = gui.add_button("Home")
            b_hold = gui.add_button("Hold")
            b_clutch = gui.add_button("Clutch (re-register)")
            b_beads = gui.add_button("Start bead task") if self.scene is not None and self.scene.beads else None
        with gui.add_folder("Joints"):
            self.sliders = []
            self._slider_limits = []
            lim = self.robot.joint_limits
            for j, name in enumerate(self.robot.joint_names):
                lo, hi = (-math.pi, math.pi) if not np.isfinite(lim[j]).all() else (lim[j, 0], lim[j, 1])
                unit, k = self._joint_units(j)
                step = 0.1 if unit == "deg" else 0.1
                s = gui.add_slider(f"{name} [{unit}]", min=float(lo * k), max=float(hi * k), step=step,
                                   initial_value=float(self.q_home[j] * k))
                s.on_update(lambda _e, j=j: self._slider_moved(j))
                self.sliders.append(s)
                self._slider_limits.append((float(lo), float(hi)))
        self._slider_q = np.array(self.q_home, dtype=float)  # the last accepted slider joints (SI units)

        sc = self.server.scene
        # Frame the robot: it is a few centimetres across, in metres.
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        self.server.initial_camera.position = (0.22, -0.22, 0.26)
        self.server.initial_camera.look_at = (0.0, 0.01, 0.13)
        sc.add_grid("/ground", width=0.3, height=0.3, cell_size=GRID_CELL_M, section_size=0.1,
                    position=(0.0, 0.0, 0.0))
        # The base: the plate the tubes leave, with its frame.
        sc.add_box("/base/plate", color=(90, 90, 100), dimensions=(0.04, 0.04, 0.006), position=(0.0, 0.0, -0.003))
        sc.add_frame("/base/frame", axes_length=0.02, axes_radius=0.0008)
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
        if self.anatomy is not None:  # the meshes, semi-transparent: lumens reddish, obstacles grey
            for k in range(self.anatomy.num_meshes):
                m = self.anatomy.mesh(k)
                sc.add_mesh_simple(f"/anatomy/mesh{k}", vertices=np.asarray(m.vertices(), dtype=np.float32),
                                   faces=np.asarray(m.triangles(), dtype=np.uint32),
                                   color=(220, 120, 110) if m.side == "inside" else (140, 140, 150), opacity=0.25,
                                   side="double")
            self.approach_line = sc.add_spline_catmull_rom("/anatomy/closest", points=np.zeros((2, 3)),
                                                           thickness=0.0006, thickness_units="world",
                                                           color=(20, 160, 40))
        out = self.model.evaluate(self.q_home)
        p0, t0 = out.position[0], out.tangent[0]
        self.gizmo = sc.add_transform_controls("/master", scale=0.02, position=tuple(p0), wxyz=_wxyz_from_tangent(t0))
        self.tip_frame = sc.add_frame("/tip", axes_length=0.008, axes_radius=0.0004)
        self._draw_tubes(self.q_home)
        self.gizmo.on_update(lambda _e: self._set_mode("gizmo"))
        b_home.on_click(lambda _e: self.home())
        b_hold.on_click(lambda _e: self._set_mode("hold"))
        b_clutch.on_click(lambda _e: self.clutch())
        if b_beads is not None:
            b_beads.on_click(lambda _e: threading.Thread(target=self.bead_task, daemon=True).start())

    def _slider_moved(self, j: int) -> None:
        """A slider changed (from the page or from code): refuse non-finite values, clamp to the limits."""
        s = self.sliders[j]
        _, k = self._joint_units(j)
        lo, hi = self._slider_limits[j]
        try:
            v = float(s.value) / k
        except (TypeError, ValueError):
            v = float("nan")
        if not math.isfinite(v):
            self.refused_values += 1
            s.value = float(self._slider_q[j] * k)  # back to the last good value
            return
        c = min(max(v, lo), hi)
        if c != v:
            self.refused_values += 1
            s.value = float(c * k)
        self._slider_q[j] = c
        self._set_mode("sliders")

    def _set_mode(self, mode: str) -> None:
        with self._lock:
            self.mode = mode

    # --- actions ----------------------------------------------------------------
    def home(self) -> None:
        """Joint sliders back to the home configuration (slider mode)."""
        for j, (s, v) in enumerate(zip(self.sliders, self.q_home)):
            s.value = float(v * self._joint_units(j)[1])
            self._slider_q[j] = v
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
        """Drives the gizmo through the bead visits (the scripted operator, at display rate); a scene
        the planner refuses (bead_task.plan_visits: SceneError) is said on stdout, nothing moves."""
        if self.scene is None:
            return
        from ..errors import SceneError
        from .bead_task import plan_visits

        try:
            plan = plan_visits(self.scene, self.model, self.latest_joints(), self.loop.settings)
        except SceneError as exc:  # e.g. a bead the loop's IK would lose: said, and the app goes on
            print(f"ctrkit teleop: no bead task: {exc}", flush=True)
            return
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
        """Starts the loop, the UDP master input (if any), the drain (and recording) thread and the display."""
        self._last = None
        self._recent = None
        self._loop_stopped.clear()
        if self.record:
            self._recorder = Recorder(Path(self.record), self.robot, self.source)
        self.loop.start(self.q_home)
        if self.udp is not None:
            self.udp.start()
        self._drainer = threading.Thread(target=self._drain_loop, name="ctrkit-recorder", daemon=True)
        self._drainer.start()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        self._commander = threading.Thread(target=self._command_loop, daemon=True)
        self._commander.start()

    def stop(self) -> None:
        """Stops everything started; the recording (``record``) is closed whole, with every
        cycle the loop ran (``lost_cycles``: those it dropped, counted, never hidden)."""
        self._stop.set()
        if hasattr(self, "_thread"):
            self._thread.join(timeout=2)  # the display and the master write no file: not waited for
            self._commander.join(timeout=2)
        if self.udp is not None:
            self.udp.stop()
        self.loop.stop()
        self._loop_stopped.set()
        if hasattr(self, "_drainer"):
            self._drainer.join()  # its last drain follows the loop's stop: every cycle
        self.server.stop()
        self.lost_cycles = int(self.loop.dropped)

    def _drain_loop(self) -> None:
        """The one reader of the loop's telemetry and the one writer of the recording, at
        DRAIN_RATE: the drawing, however slow, only reads what this drained."""
        period = 1.0 / DRAIN_RATE
        errors = 0
        while True:
            final = self._loop_stopped.is_set()  # read before the drain: the last one has every cycle
            try:
                d = self.loop.drain()
                self.summary.add(d)
                if self._recorder is not None:
                    self._recorder.write(d)
                    self.recorded_rows = self._recorder.rows
                if len(d["time"]):
                    self._last = d[-1]
                    self._recent = d
            except Exception as exc:  # noqa: BLE001 - a full disk must not stop the draining
                errors += 1
                if errors <= 3:
                    print(f"ctrkit teleop: recording error (the loop is unaffected): {exc}", flush=True)
            if final:
                break
            self._loop_stopped.wait(period)
        if self._recorder is not None:
            self._recorder.close()

    def _command(self) -> None:
        with self._lock:
            mode = self.mode
        if mode == "gizmo":
            p = np.array(self.gizmo.position, dtype=float)
            t = _tangent_from_wxyz(np.asarray(self.gizmo.wxyz, dtype=float))
            if np.all(np.isfinite(p)) and np.all(np.isfinite(t)):
                self.loop.command(p, t)  # the loop refuses implausible poses itself
            else:
                self.refused_values += 1
        elif mode == "sliders":
            out = self.model.evaluate(self._slider_q)  # clamped, finite joints only
            self.loop.command(out.position[0], out.tangent[0])
        # hold: no command; the loop's watchdog holds the robot

    def _run(self) -> None:
        period = 1.0 / self.display_rate
        shown = None
        while not self._stop.is_set():
            t0 = time.time()
            try:
                d = self._recent  # drained by _drain_loop: the display never drains
                if d is not None and d is not shown:
                    shown = d
                    self._draw(d)
            except Exception as exc:  # noqa: BLE001 - the display must outlive any bad value
                self.display_errors += 1
                if self.display_errors <= 3:
                    print(f"ctrkit teleop: display error (the loop is unaffected): {exc}")
            time.sleep(max(0.0, period - (time.time() - t0)))

    def _command_loop(self) -> None:
        """The virtual master at 100 Hz, apart from the drawing (which may take longer
        than the loop's 50 ms watchdog on a busy machine)."""
        while not self._stop.is_set():
            try:
                if self.udp is None or self.mode != "gizmo":
                    self._command()
            except Exception as exc:  # noqa: BLE001 - a bad value must not stop the master
                self.display_errors += 1
                if self.display_errors <= 3:
                    print(f"ctrkit teleop: master command error (the loop holds): {exc}")
            time.sleep(0.01)

    def _draw_approach(self, last) -> str:
        """The closest approach of the measured joints' tubes to the anatomy as a line, and
        the readout: the loop's own clearance of the cycle (telemetry) and the wall's force."""
        margin = self.loop.settings.anatomy.clearance
        out = self._approach.evaluate(np.ascontiguousarray(last["q_measured"], dtype=float))
        if out["converged"] and out["valid"]:
            c = out["closest"]
            ok = c["clearance"] >= margin
            self.approach_line = self.server.scene.add_spline_catmull_rom(
                "/anatomy/closest", points=np.vstack([c["surface_point"], c["anatomy_point"]]), thickness=0.0006,
                thickness_units="world", color=(20, 160, 40) if ok else (220, 30, 30))
        measured = float(last["clearance"])
        wall = float(np.linalg.norm(last["wall_force"]))
        shown = f"{measured * 1e3:.2f} mm" if math.isfinite(measured) else "-"
        return (f"**clearance** {shown} (the scene's {margin * 1e3:.2f} mm), wall force {wall:.2f} N  \n")

    def _draw_tubes(self, q) -> None:
        try:
            shape = self.robot.shape(q, num=60, check_limits=False)
        except ValueError:
            return
        sc = self.server.scene
        present = np.asarray(shape.present, dtype=bool)
        for i in range(self.robot.num_tubes):
            # Where a tube runs inside the one around it, only the outer one shows: draw each
            # tube where it is the outermost (one sample earlier, so that the tubes join).
            shown = present[:, i] & (~present[:, i - 1] if i > 0 else True)
            first = np.flatnonzero(shown)
            if len(first) and first[0] > 0 and present[first[0] - 1, i]:
                shown[first[0] - 1] = True
            pts = shape.position[shown]
            if len(pts) < 2:
                sc.add_spline_catmull_rom(f"/robot/tube{i}", points=np.zeros((2, 3)), thickness=0.0,
                                          thickness_units="world", visible=False)
                continue
            od = self.robot.spec.canonical["tubes"][i]["outer_diameter"] or 0.001
            sc.add_spline_catmull_rom(f"/robot/tube{i}", points=pts, thickness=od * DIAMETER_SCALE,
                                      thickness_units="world", color=TUBE_COLORS[i % len(TUBE_COLORS)])

    def _draw(self, d) -> None:
        last = self._last
        self._draw_tubes(last["q_measured"])
        self.tip_frame.position = tuple(last["slave_position"])
        self.tip_frame.wxyz = _wxyz_from_tangent(np.asarray(last["slave_tangent"]))
        f = np.asarray(last["force"])
        err = np.linalg.norm(np.asarray(last["slave_position"]) - np.asarray(last["master_position"])) * 1e3
        bits = int(last["safety"])
        flags = [_core.SAFETY_MEANINGS[name] for name, bit in _core.SAFETY_FLAGS.items() if bits & bit]
        if not self.loop.running and self.loop.fault:
            flags.append(f"LOOP STOPPED: {self.loop.fault_message}")
        lat = d["lateness_us"]
        clearance = ""
        if self._approach is not None:
            clearance = self._draw_approach(last)
        self.status.content = clearance + (
            f"**tip error** {err:.2f} mm  \n**force** ({f[0]:.2f}, {f[1]:.2f}, {f[2]:.2f}) N  \n"
            f"**loop** {int(self.loop.cycles)} cycles, lateness median {np.median(lat):.0f} us, "
            f"max {lat.max():.0f} us, SCHED_FIFO {'yes' if self.loop.realtime_granted else 'no'}  \n"
            f"**IK** {_core.IK_STATUS[int(last['ik_status'])]}, {int(last['ik_iterations'])} iterations, "
            f"{float(last['ik_us']):.0f} us  \n**mode** {self.mode}  \n"
            f"**safety** {'; '.join(flags) if flags else 'ok'}  \n"
            f"tubes drawn at {DIAMETER_SCALE:g}x their diameter; grid cells {GRID_CELL_M * 100:g} cm")
        self.updates += 1


class Recorder:
    """``--record DIR``: DIR/telemetry.csv (every cycle) and DIR/master.csv (the
    commands the loop followed, replayable) written as the session runs, one
    drained chunk at a time and flushed each time: memory stays flat and a
    killed session leaves complete rows up to its last drain. DIR/recording.json
    says which robot made it (io/recording_file.py: replay uses it). One thread
    writes it (TeleopApp._drain_loop)."""

    def __init__(self, out: Path, robot, source: Optional[str] = None):
        out.mkdir(parents=True, exist_ok=True)
        from ..io.recording_file import write_recording_info
        from ..io.telemetry_file import TelemetryWriter
        from ..io.trajectory_file import MasterWriter

        write_recording_info(out, robot, source)
        self._tel_f = (out / "telemetry.csv").open("w", newline="")
        self._master_f = (out / "master.csv").open("w", newline="")
        self._tel = TelemetryWriter(self._tel_f, robot)
        self._master = MasterWriter(self._master_f)
        self.rows = 0

    def write(self, tel: dict) -> None:
        """Append a drained telemetry batch to telemetry.csv and its commanded master poses to master.csv; flushed, so a killed run keeps every row written."""
        if self._tel_f.closed:
            return
        self.rows += self._tel.write(tel)
        self._master.write(tel)
        self._tel_f.flush()
        self._master_f.flush()

    def close(self) -> None:
        """Close both CSV files (idempotent)."""
        for f in (self._tel_f, self._master_f):
            if not f.closed:
                f.close()


def run_teleop(model: Model, scene: Optional[Scene], port: int, udp_port: Optional[int],
               record: Optional[str] = None, udp_address: str = "127.0.0.1", allow_remote: bool = False,
               duration: Optional[float] = None, source: Optional[str] = None, settings=None) -> None:
    """``ctrkit teleop``: runs the app until Ctrl-C or SIGTERM, or for `duration` seconds (then stops as on
    SIGTERM: the recording closed whole). `settings`: the loop's (a scene's anatomy)."""
    import signal

    app = TeleopApp(model, scene, port, udp_port, record=record, udp_address=udp_address,
                    allow_remote=allow_remote, source=source, settings=settings)

    def terminate(_signum, _frame):  # SIGTERM stops as Ctrl-C does: the recording is closed whole
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminate)
    app.start()
    started = time.monotonic()
    print(f"ctrkit teleop: open {app.url} ("
          + (f"stops after {duration:g} s; " if duration is not None else "") + "Ctrl-C to stop)"
          + (f"; UDP master input on {udp_address}:{app.udp.port}" if app.udp is not None else ""), flush=True)
    end = None if duration is None else time.monotonic() + duration
    try:
        while end is None or time.monotonic() < end:
            time.sleep(0.5 if end is None else max(0.0, min(0.5, end - time.monotonic())))
    except KeyboardInterrupt:
        pass
    finally:
        # A second Ctrl-C or SIGTERM must not cut the stop short: the recording closes whole.
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        app.stop()
        print(app.summary.text(time.monotonic() - started), flush=True)
        if record:
            lost = (f"{app.lost_cycles} cycles lost: the loop's telemetry buffer overflowed before they were "
                    "drained" if app.lost_cycles else "none lost")
            print(f"ctrkit teleop: recorded {app.recorded_rows} cycles in {record} ({lost})", flush=True)
