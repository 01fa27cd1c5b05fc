"""``ctrkit demo``: the paper's bead task in real time, on the simulated robot or on an
external actuator driver (``--plant external``).

Loads (or fits once and caches) the real-time model, lays the bead scene (the
shipped one of a built-in robot, else one laid out for the robot by
``apps/bead_scene.py`` once and cached), runs the 1 kHz loop while a scripted operator touches the nine beads,
then prints a per-bead table and the loop's timing, and writes
``demo-report/``: tip_path.png, telemetry.csv and summary.json.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def run_demo(args: argparse.Namespace) -> int:
    """``ctrkit demo`` with its parsed options: runs the bead task, prints the table; 0 when all beads pass."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
    from rich.table import Table

    from .. import _core
    from ..errors import PlantFileError
    from ..fitting import cached_model
    from .progress import ProgressReport
    from ..io.plant_file import load_plant
    from ..io.scene_file import load_scene
    from ..model import load_model
    from ..robot import load_robot
    from .bead_scene import default_scene
    from .bead_task import run_bead_task

    console = Console()
    robot = load_robot(args.robot)
    mode = getattr(args, "ik", "model")
    if mode == "model" and not args.model:
        with ProgressReport(f"fit {robot.name}") as report:
            model = cached_model(robot, on_fit=lambda p: console.print(
                f"fitting the real-time model of {robot.name} once (cached in {p}) ..."), progress=report)
    elif mode == "model":
        model = load_model(args.model, robot)
    else:
        from ..ik import select_kinematics

        model = select_kinematics(args.robot, mode, args.model, say=console.print, loop=True)
    if args.scene:
        scene = load_scene(Path(args.scene))
        scene.check_bead_task("ctrkit demo")
    else:
        from ..ik import ik_solver_for

        scene, _ = default_scene(robot, model, solver=ik_solver_for(model), on_make=lambda p: console.print(
            f"laying out a bead scene for {robot.name} once (checked on the exact model; cached in {p}) ..."))
    external = args.plant == "external"
    plant = load_plant(None if external else args.plant)
    if plant.load.active:  # a tip load the robot cannot carry is bad input, named before the run
        try:
            _core.TipLoadModel(robot.core, plant.load)
        except ValueError as exc:
            raise PlantFileError(f"{args.plant}: {exc}") from None
    out = Path(args.output)
    with Progress(TextColumn("bead task, 1 kHz loop"), BarColumn(), TextColumn("{task.completed:.1f}/{task.total:.1f} s"),
                  TimeRemainingColumn(), console=console, transient=True) as progress:
        task = progress.add_task("run", total=1.0)

        def report(t, total):
            progress.update(task, completed=t, total=total)

        def waiting(port):
            console.print(f"waiting for the actuator driver on 127.0.0.1:{port} (docs/actuator-protocol.md; e.g. "
                          f"python examples/actuator_driver/emulate_motors.py --port {port})")

        summary = run_bead_task(model, scene, out, report, plant,
                                actuator_port=args.actuator_port if external else None, on_waiting=waiting)

    ik_name = "exact-model IK" if getattr(model, "kind", "model") == "exact" else "fitted-model IK"
    table = Table(title=f"{robot.name}: bead task ({len(summary['beads'])} beads, {ik_name}, "
                        f"errors on the exact model)")
    loaded = summary["load"] is not None
    for col in ("bead", "die", "position error mm", "tangent error deg", "time s") + (("tip force N",) if loaded else ()):
        table.add_column(col, justify="right")
    for b in summary["beads"]:
        table.add_row(str(b["bead"]), str(b["die"]), f"{b['position_error_mm']:.3f}",
                      f"{b['angle_error_deg']:.3f}", f"{b['time_s']:.2f}",
                      *((f"{b['tip_force_n']:.3f}",) if loaded else ()))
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
    ok = all(b["position_error_mm"] <= 1.0 and b["angle_error_deg"] <= 5.0 for b in summary["beads"])
    goal = all(b["position_error_mm"] <= 0.3 and b["angle_error_deg"] <= 0.5 for b in summary["beads"])
    console.print(f"all beads within 1 mm and 5 deg: {ok} (within 0.3 mm and 0.5 deg: {goal}); "
                  f"wrote {out}/ (tip_path.png, telemetry.csv, summary.json)")
    return 0 if ok else 1
