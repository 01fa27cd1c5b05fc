"""``ctrkit demo``: the paper's bead task on the simulated robot (apps/demo.py)."""

from __future__ import annotations

import argparse


def add_parser(sub) -> None:
    """Adds ``ctrkit demo`` to the command parsers ``sub``."""
    from ..control.loop import DEFAULT_DRIVER_LOST_AFTER_S

    p = sub.add_parser("demo", help="the paper's bead task on the simulated robot, in real time "
                                    "(writes demo-report/)")
    p.add_argument("robot_name", nargs="?", metavar="ROBOT",
                   help="a built-in robot's name or a robot file (default dupont2010)")
    p.add_argument("--robot", default=None, metavar="ROBOT", help="the same, as an option")
    p.add_argument("--model", metavar="FILE", help="model file (default: the robot's cached default model)")
    from .common import add_ik_argument

    add_ik_argument(p)
    p.add_argument("--scene", metavar="FILE", help="bead scene (default: the built-in one for the robot)")
    p.add_argument("--plant", metavar="FILE|external",
                   help="simulated actuators (default: the built-in plant file), or 'external': drive an actuator "
                        "driver process over UDP (docs/actuator-protocol.md)")
    p.add_argument("--actuator-port", type=int, default=0, metavar="N",
                   help="with --plant external: the loop's UDP port on 127.0.0.1 (default 0: any free port, printed)")
    p.add_argument("--driver-timeout", type=float, default=None, metavar="S",
                   help="with --plant external: seconds of silence from the driver after which the plant is lost "
                        f"and the robot held (default {DEFAULT_DRIVER_LOST_AFTER_S:g})")
    p.add_argument("--output", default="demo-report", metavar="DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit demo``; returns its exit status (docs/cli.md)."""
    from pathlib import Path

    from rich.console import Console

    from .. import _core
    from ..apps.bead_scene import default_scene
    from ..apps.demo import run_demo
    from ..apps.progress import ProgressReport
    from ..errors import PlantFileError, UsageError
    from ..ik import ik_solver_for
    from ..io.plant_file import load_plant
    from ..io.scene_file import load_scene
    from .common import kinematics_from_arg, scene_path

    if not 0 <= args.actuator_port <= 65535:
        raise UsageError("--actuator-port must be in [0, 65535]")
    if args.driver_timeout is not None:
        if args.plant != "external":
            raise UsageError("--driver-timeout needs --plant external")
        if not 0 < args.driver_timeout <= 10:  # also refuses NaN
            raise UsageError(f"--driver-timeout must be in (0, 10] s, got {args.driver_timeout}")
    if args.robot_name and args.robot and args.robot_name != args.robot:
        raise UsageError(f"two robots given: {args.robot_name} and --robot {args.robot}")
    robot_arg = args.robot_name or args.robot or "dupont2010"
    console = Console()
    scene = load_scene(scene_path(args.scene)) if args.scene else None
    if scene is not None:
        scene.check_bead_task("ctrkit demo", anatomy=True)
        if scene.anatomy and args.ik == "model":  # before a fit is started for nothing
            raise UsageError(f"{scene.source}: a scene with anatomy needs the exact model's IK (--ik exact or auto): "
                             "the fitted model knows the tip, not the backbone it keeps clear")
    kinematics = kinematics_from_arg(robot_arg, args.ik, args.model, say=console.print)
    robot = kinematics.robot
    settings = None
    if scene is not None:
        if scene.anatomy:
            kinematics, settings = _inside_anatomy(kinematics, scene, console)
    else:
        # Laying one out takes from seconds to minutes: its progress on stderr, as a fit's.
        with ProgressReport(f"bead scene {robot.name}") as report:
            scene, _ = default_scene(robot, kinematics, solver=ik_solver_for(kinematics), progress=report,
                                     on_make=lambda p: console.print(f"laying out a bead scene for {robot.name} once "
                                                                     f"(checked on the exact model; cached in {p}) ..."))
    external = args.plant == "external"
    plant = load_plant(None if external else args.plant)
    if plant.load.active:  # a tip load the robot cannot carry is bad input, named before the run
        try:
            _core.TipLoadModel(robot.core, plant.load)
        except ValueError as exc:
            raise PlantFileError(f"{args.plant}: {exc}") from None
    return run_demo(kinematics, scene, plant, Path(args.output), args.actuator_port if external else None, console,
                    settings=settings, driver_timeout_s=args.driver_timeout)


def _inside_anatomy(kinematics, scene, console):
    """The exact kinematics (the fitted model has no backbone to keep clear) and the loop's
    settings with the scene's anatomy, its distance grid built."""
    import time

    from ..clearance import loop_anatomy
    from ..control.loop import LoopSettings
    from ..ik import ExactKinematics

    if not isinstance(kinematics, ExactKinematics):
        console.print("--ik auto: the scene has anatomy: the exact model's IK (it keeps the backbone clear)")
        kinematics = ExactKinematics(kinematics.robot)
    started = time.perf_counter()
    settings = LoopSettings()
    settings.anatomy = loop_anatomy(scene)
    info = settings.anatomy.anatomy.field_info()
    console.print(f"anatomy: {settings.anatomy.anatomy.num_triangles} triangles, distance grid "
                  f"{info['bytes'] / 1e6:.1f} MB in {time.perf_counter() - started:.1f} s; clearance "
                  f"{scene.clearance * 1e3:.2f} mm")
    return kinematics, settings
