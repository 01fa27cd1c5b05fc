"""``ctrkit teleop``: live teleoperation in the browser (apps/teleop.py)."""

from __future__ import annotations

import argparse
import ipaddress
import math

from ..errors import Error
from .common import UsageError, add_ik_argument, kinematics_from_arg


def add_parser(sub) -> None:
    """Adds ``ctrkit teleop`` to the command parsers ``sub``."""
    p = sub.add_parser("teleop", help="live teleoperation in the browser (viser): virtual master, 1 kHz loop")
    p.add_argument("model", metavar="ROBOT|MODEL", nargs="?", default="dupont2010",
                   help="a robot or a model file (see --ik); default dupont2010")
    add_ik_argument(p)
    p.add_argument("--port", type=int, default=8080, help="web page port on 127.0.0.1 (default 8080)")
    p.add_argument("--udp-port", type=int, metavar="N",
                   help="also take a network master on 127.0.0.1:N (docs/teleop-protocol.md; 0: any free port)")
    p.add_argument("--udp-address", default="127.0.0.1", metavar="ADDR",
                   help="address of the network master input (default loopback; others need --allow-remote)")
    p.add_argument("--allow-remote", action="store_true", help="allow --udp-address off the loopback")
    p.add_argument("--record", metavar="DIR", help="record the session: DIR/master.csv (replayable), "
                                                    "DIR/telemetry.csv and DIR/recording.json (the robot)")
    p.add_argument("--scene", metavar="FILE|none",
                   help="bead scene of the bead task (docs/scene-format.md); default: the robot's built-in one, else "
                        "one laid out once and cached, as ctrkit demo does; 'none': no bead task")
    p.add_argument("--duration", type=float, metavar="S",
                   help="stop after S seconds, as on SIGTERM (a headless run; default: until Ctrl-C or SIGTERM)")
    p.set_defaults(func=run)


def _check_udp_address(text: str, allow_remote: bool) -> None:
    try:
        address = ipaddress.IPv4Address(text)
    except ValueError:
        raise UsageError(f"--udp-address: not an IPv4 address: {text!r}") from None
    if not address.is_loopback and not allow_remote:
        raise UsageError(f"--udp-address {text} is off the loopback: add --allow-remote to listen there")


def _scene_for(model, scene_arg=None):
    """The bead scene: the file `scene_arg` ('none': no scene), else the robot's (shipped, or laid out once
    and cached); None, said on stderr, when none can be laid out."""
    import sys
    from pathlib import Path

    from ..apps.bead_scene import default_scene
    from ..errors import SceneError
    from ..io.scene_file import load_scene

    if scene_arg is not None:
        if scene_arg == "none":
            return None
        from .common import scene_path

        scene = load_scene(scene_path(scene_arg))
        if scene.dice:  # a scene of anatomy alone is for teleoperation inside it, without the bead task
            scene.check_bead_task("ctrkit teleop", anatomy=True)
        return scene
    try:
        from ..apps.progress import ProgressReport
        from ..ik import ik_solver_for

        # Laying one out takes from seconds to minutes: its progress on stderr, as a fit's.
        with ProgressReport(f"bead scene {model.robot.name}") as report:
            return default_scene(model.robot, model, solver=ik_solver_for(model), progress=report,
                                 on_make=lambda p: print(f"laying out a bead scene for {model.robot.name} once "
                                                         f"(cached in {p}) ...", file=sys.stderr))[0]
    except SceneError as exc:
        print(f"no bead task: {exc}", file=sys.stderr)
        return None


class _Say:
    """A console that says on stderr (teleop's stdout carries the URL line)."""

    @staticmethod
    def print(text: str) -> None:
        import sys

        print(f"ctrkit: {text}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit teleop``; returns its exit status (docs/cli.md)."""
    from ..apps.teleop import run_teleop

    if not 1 <= args.port <= 65535:
        raise UsageError("--port must be in [1, 65535]")
    if args.udp_port is not None:
        if not 0 <= args.udp_port <= 65535:
            raise UsageError("--udp-port must be in [0, 65535]")
        _check_udp_address(args.udp_address, args.allow_remote)
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"--duration must be a number of seconds > 0, got {args.duration}")
    settings = None
    if args.scene not in (None, "none") and args.ik == "model":
        from ..io.scene_file import load_scene
        from .common import scene_path

        if load_scene(scene_path(args.scene)).anatomy:  # refused before a fit is started for nothing
            raise UsageError(f"{args.scene}: a scene with anatomy needs the exact model's IK (--ik exact or auto): "
                             "the fitted model knows the tip, not the backbone it keeps clear")
    model = kinematics_from_arg(args.model, args.ik)
    scene = _scene_for(model, args.scene)
    if scene is not None and scene.anatomy:
        from .demo import _inside_anatomy

        model, settings = _inside_anatomy(model, scene, _Say())
    try:
        run_teleop(model, scene, args.port, args.udp_port, args.record,
                   args.udp_address, args.allow_remote, duration=args.duration, source=args.model,
                   settings=settings)
    except RuntimeError as exc:
        if str(exc).startswith("cannot bind"):  # the machine (a port in use), not a bug
            raise Error(f"--udp-port: {exc}") from None
        raise
    return 0
