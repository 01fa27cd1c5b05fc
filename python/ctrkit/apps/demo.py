"""``ctrkit demo``: the paper's bead task in real time, on the simulated robot or on an
external actuator driver (``--plant external``).

Loads (or fits once and caches) the real-time model, lays the bead scene (the
shipped one of a built-in robot, else one laid out for the robot by
``apps/bead_scene.py`` once and cached), runs the 1 kHz loop while a scripted operator touches the nine beads,
then prints a per-bead table and the loop's timing, and writes
``demo-report/``: tip_path.png, telemetry.csv and summary.json.
"""

from __future__ import annotations

import shlex
import sys
from pathlib import Path
from typing import Optional


def driver_command(loop) -> str:
    """The command that starts the example actuator driver for `loop` (port, robot and
    the run's secret): what ``ctrkit demo --plant external`` prints after ``driver: ``."""
    robot = loop.robot
    root = Path(__file__).resolve().parents[3]
    script = root / "examples" / "actuator_driver" / "emulate_motors.py"
    script = script if script.is_file() else Path("examples/actuator_driver/emulate_motors.py")
    robot_arg = robot.builtin or robot.spec.source  # a built-in's name, else the robot file
    return " ".join(shlex.quote(a) for a in (sys.executable, str(script), "--port", str(loop.port),
                                              "--robot", robot_arg, "--secret", f"{loop.secret:016x}"))


def run_demo(kinematics, scene, plant_settings, output: Path, actuator_port: Optional[int] = None, console=None,
             settings=None, driver_timeout_s: Optional[float] = None) -> int:
    """The bead task on `kinematics` (a fitted model or the exact kinematics) with `scene`
    and a plant file's settings; the simulated robot, or with `actuator_port` (0: any free
    port) a motor-driver process; `settings`: the loop's (``LoopSettings``; with the
    scene's anatomy: ``clearance.loop_anatomy``); `driver_timeout_s`: the driver's silence
    after which the plant is lost (default ``DEFAULT_DRIVER_LOST_AFTER_S``). Prints the table; returns 0 when every bead
    passes and no fault held the robot (inside an anatomy: and the measured joints kept the
    clearance on every cycle), else 1."""
    from rich.console import Console
    from rich.table import Table

    from ..control.loop import DEFAULT_DRIVER_LOST_AFTER_S, ExternalActuators, Loop
    from .bead_task import run_bead_task
    from .progress import ProgressReport

    console = console or Console()
    robot = kinematics.robot
    actuators = None
    if actuator_port is not None:
        lost_after_s = DEFAULT_DRIVER_LOST_AFTER_S if driver_timeout_s is None else driver_timeout_s
        actuators = ExternalActuators(port=actuator_port, lost_after_s=lost_after_s)
    loop = Loop(kinematics, plant_settings, settings, actuators=actuators)
    out = Path(output)
    # Planning (about a second a bead) and the run itself each take long enough to show: a bar
    # on a terminal, a line every few seconds elsewhere (apps/progress.py).
    with ProgressReport(f"demo {robot.name}") as report:
        def waiting(lp):
            console.print(f"waiting for the actuator driver on 127.0.0.1:{lp.port} (docs/actuator-protocol.md); "
                          f"start it with the run's secret:")
            console.print(f"driver: {driver_command(lp)}", soft_wrap=True, highlight=False, markup=False)

        summary = run_bead_task(loop, scene, out, lambda t, total: report("bead task, 1 kHz loop", t / max(total, 1e-9)),
                                on_waiting=waiting, planning=lambda f: report("planning the visits", f))

    table = Table(title=f"{robot.name}: bead task ({len(summary['beads'])} beads, {kinematics.label} IK, "
                        f"errors on the exact model)")
    loaded = summary["load"] is not None
    for col in ("bead", "die", "position error mm", "tangent error deg", "time s") + (("tip force N",) if loaded else ()):
        table.add_column(col, justify="right")
    for b in summary["beads"]:
        reached = b["position_error_mm"] is not None
        table.add_row(str(b["bead"]), str(b["die"]), f"{b['position_error_mm']:.3f}" if reached else "not reached",
                      f"{b['angle_error_deg']:.3f}" if reached else "-", f"{b['time_s']:.2f}",
                      *((f"{b['tip_force_n']:.3f}" if reached else "-",) if loaded else ()))
    console.print(table)
    if loaded:
        ld = summary["load"]
        console.print(f"tip load (plant file): the slave tip is the exact model under it; largest modelled force "
                      f"on the tip {ld['max_tip_force_n']:.3f} N; force feedback: {ld['feedback']}")
    lp = summary["loop"]
    console.print(f"loop: {lp['cycles']} cycles at 1 kHz; lateness median {lp['lateness_median_us']:.1f} us, "
                  f"p99 {lp['lateness_p99_us']:.1f} us, max {lp['lateness_max_us']:.1f} us; "
                  f"deadline misses {lp['deadline_misses']}; SCHED_FIFO {'granted' if lp['sched_fifo'] else 'not granted'}; "
                  f"IK over budget {lp['ik_budget_exceeded']} cycles (p99 {lp['ik_us_p99']:.1f} us)")
    reached = [b for b in summary["beads"] if b["position_error_mm"] is not None]
    ok = len(reached) == len(summary["beads"]) and all(
        b["position_error_mm"] <= 1.0 and b["angle_error_deg"] <= 5.0 for b in reached)
    goal = ok and all(b["position_error_mm"] <= 0.3 and b["angle_error_deg"] <= 0.5 for b in reached)
    console.print(f"all beads within 1 mm and 5 deg: {ok} (within 0.3 mm and 0.5 deg: {goal}); "
                  f"wrote {out}/ (tip_path.png, telemetry.csv, summary.json)")
    an = summary.get("anatomy")
    clear = True
    if an is not None:
        low = an["min_clearance_m"]
        clear = low is not None and low >= an["margin_m"] and an["clearance_holds"] == 0

        def mm(v):
            return "-" if v is None else f"{v * 1e3:.3f}"

        console.print(f"anatomy: smallest clearance of the measured joints {mm(low)} mm (exact distances at "
                      f"{an['cycles_checked']} cycles: the loop's lowest, {mm(an['min_clearance_grid_m'])} mm, and a "
                      f"sample; margin {mm(an['margin_m'])} mm); clearance holds {an['clearance_holds']}; kept on "
                      f"every cycle: {clear}", highlight=False)
    for f in summary["faults"]:  # last: why the robot was held
        console.print(f"fault: {f['flag']} from t = {f['first_time_s']:.3f} s ({f['cycles']} cycles): {f['meaning']}",
                      highlight=False, markup=False)
    return 0 if ok and clear and not summary["faults"] else 1
