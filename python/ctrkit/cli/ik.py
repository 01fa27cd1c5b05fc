"""``ctrkit ik``: joints for a desired tip position and tangent."""

from __future__ import annotations

import argparse
import math
import sys

from ..io import json_text
from .common import UsageError, add_ik_argument, kinematics_from_arg, parse_numbers, scene_path


def add_parser(sub) -> None:
    """Adds ``ctrkit ik`` to the command parsers ``sub``."""
    p = sub.add_parser("ik", help="inverse kinematics: joints for a tip position and tangent")
    p.add_argument("model", metavar="ROBOT|MODEL",
                   help="a robot (built-in name or YAML) or a model file; with --ik model a robot's "
                        "cached default model is fitted on first use")
    p.add_argument("--position", required=True, metavar="X,Y,Z", help="desired tip position, m")
    p.add_argument("--tangent", metavar="TX,TY,TZ",
                   help="desired tip tangent (omitted: the position alone, on the exact model; the tangent is free)")
    p.add_argument("--scene", metavar="SCENE",
                   help="a scene with anatomy: the backbone keeps the scene's clearance from it (exact model)")
    p.add_argument("--null-space-steps", type=int, metavar="N",
                   help="null-space steps for the secondary goals of a redundant robot (clearance, stability, "
                        "joint limits; default 20 with --scene or without --tangent, else 0)")
    p.add_argument("--seed", metavar="Q1,...", help="start joints (default: the robot's home, with restarts)")
    p.add_argument("--exact", action="store_true",
                   help="with the fitted model: finish on the exact model (no approximation error)")
    add_ik_argument(p)
    p.add_argument("--max-iterations", type=int, default=50, metavar="N",
                   help="model IK: iterations; exact IK: 8 N exact FK evaluations (default 50: 400; with "
                        "--scene 40 N)")
    p.add_argument("--json", action="store_true",
                   help="print {joints, position, tangent, position_error, angle_error, iterations, evaluations, "
                        "status, ik} (and clearance, clearance_at with --scene; null_space with its steps)")
    p.set_defaults(func=run)


def _check_reach(robot, position) -> None:
    """A target no joints can reach (beyond ``Robot.max_reach``) is refused at once, not
    searched for: usually millimetres given for metres."""
    distance = math.hypot(*position)
    reach = robot.max_reach()
    if not distance <= reach:
        raise UsageError(f"--position is {distance:.6g} m from the base; {robot.name} reaches at most "
                         f"{reach:.4g} m (positions are in metres)")


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit ik``; returns its exit status (docs/cli.md)."""
    import numpy as np

    from ..ik import ExactIKSolver, ExactKinematics, IKSettings, IKSolver, exact_ik_settings

    if not 1 <= args.max_iterations <= 10000:
        raise UsageError("--max-iterations must be in [1, 10000]")
    if args.null_space_steps is not None and not 0 <= args.null_space_steps <= 1000:
        raise UsageError("--null-space-steps must be in [0, 1000]")
    position = parse_numbers(args.position, "--position")
    tangent = parse_numbers(args.tangent, "--tangent") if args.tangent is not None else None
    if len(position) != 3 or (tangent is not None and len(tangent) != 3):
        raise UsageError("--position and --tangent take 3 values each")
    if tangent is not None and math.hypot(*tangent) < 1e-9:
        raise UsageError("--tangent must not be zero")
    if args.scene is not None or tangent is None:
        return _run_exact_task(args, position, tangent)
    model = kinematics_from_arg(args.model, args.ik, loop=False)  # auto falls back to exact per target
    robot = model.robot
    _check_reach(robot, position)
    exact_ik = isinstance(model, ExactKinematics)
    seed = _seed(args, robot)
    if exact_ik:
        solver = ExactIKSolver(robot, exact_ik_settings(max_evaluations=8 * args.max_iterations,
                                                        null_space=_null_space(args, robot, False)))
    else:
        settings = IKSettings()
        settings.max_iterations = args.max_iterations
        solver = IKSolver(model, settings)
    res = solver.solve(np.array(position), np.array(tangent), seed, exact=args.exact)
    if args.ik == "auto" and not exact_ik:
        # auto keeps the fitted model only where it claims validity: a converged
        # answer inside its fitted domain. Else the exact model's IK (it says why).
        inside = bool(model.in_domain(res.joints)[0])
        if not inside or res.status != "converged":
            why = ("its answer lies outside the model's fitted domain" if not inside
                   else f"the model IK ended {res.status}")
            print(f"ctrkit: --ik auto: {why}: the exact model's IK", file=sys.stderr)
            exact_ik = True
            solver = ExactIKSolver(robot, exact_ik_settings(max_evaluations=8 * args.max_iterations,
                                                            null_space=_null_space(args, robot, False)))
            res = solver.solve(np.array(position), np.array(tangent), seed)
    if args.json:
        out = res.to_json()
        out["ik"] = "exact" if exact_ik else "model"
        if res.null_space is not None:
            out["null_space"] = res.null_space
        print(json_text.dumps(out))
    else:
        _print(robot, res, "exact model" if (args.exact or exact_ik) else "real-time model", exact_ik)
    return 0 if res.status == "converged" else 1


def _seed(args, robot):
    """--seed as a list of joint values (None without it)."""
    if not args.seed:
        return None
    seed = parse_numbers(args.seed, "--seed")
    if len(seed) != robot.num_joints:
        raise UsageError(f"--seed: {robot.name} has {robot.num_joints} joints "
                         f"({', '.join(robot.joint_names)}), got {len(seed)} values")
    return seed


def _null_space(args, robot, default_on: bool):
    """The NullSpaceSettings of --null-space-steps (default 20 when `default_on`, else 0)."""
    from ..ik import NullSpaceSettings

    ns = NullSpaceSettings()
    ns.max_steps = args.null_space_steps if args.null_space_steps is not None else (20 if default_on else 0)
    return ns


def _print(robot, res, on: str, exact_ik: bool) -> None:
    how = "exact-model IK" if exact_ik else "model IK"
    cost = f"{res.iterations} iterations, {res.evaluations} {'exact FK solves' if exact_ik else 'model evaluations'}"
    print(f"{robot.name}: {res.status} after {cost} ({res.microseconds:.0f} us, {how})")
    for name, v in zip(robot.joint_names, res.joints):
        unit = "rad" if name in robot.joint_names[:robot.num_tubes] else "m"
        print(f"  {name:8s} = {v: .6f} {unit}")
    print(f"tip on the {on} (mm): {res.position[0] * 1e3:.4f} {res.position[1] * 1e3:.4f} "
          f"{res.position[2] * 1e3:.4f}")
    angle = "free (position only)" if math.isnan(res.angle_error) else f"{math.degrees(res.angle_error):.6f} deg"
    print(f"errors: position {res.position_error * 1e3:.6f} mm, tangent {angle}")


def _run_exact_task(args, position, tangent) -> int:
    """The IK with a scene's anatomy and/or a position alone: the exact model's IK (the
    backbone and the free tangent are the exact model's), seeded by the fitted model's
    answer where --ik picks a model; the answer checked for clearance with exact mesh
    distances over the whole backbone."""
    from pathlib import Path

    import numpy as np

    from ..clearance import Clearance
    from ..errors import SceneError
    from ..ik import ExactIKSolver, ExactKinematics, IKSolver, exact_ik_settings
    from ..io.anatomy import load_anatomy
    from ..io.scene_file import load_scene

    model = kinematics_from_arg(args.model, args.ik, loop=False)
    robot = model.robot
    _check_reach(robot, position)
    seed = _seed(args, robot)
    how = "exact"
    if not isinstance(model, ExactKinematics) and tangent is not None:
        # The fitted model's answer (no anatomy: it has no backbone) starts the exact IK.
        first = IKSolver(model).solve(np.array(position), np.array(tangent), seed)
        if first.status == "converged":
            seed, how = list(first.joints), "model+exact"
    elif not isinstance(model, ExactKinematics):
        print("ctrkit: no --tangent: the exact model's IK (the model IK needs a tangent)", file=sys.stderr)
    scene = anatomy = measure = None
    # Inside an anatomy a cold solve screens seeds and may start several times: 40 N
    # evaluations (2000 by default) against 8 N without.
    settings = exact_ik_settings(max_evaluations=(40 if args.scene is not None else 8) * args.max_iterations,
                                 null_space=_null_space(args, robot, True))
    if args.scene is not None:
        scene = load_scene(scene_path(args.scene))
        if not scene.anatomy:
            raise SceneError(f"{args.scene}: the scene has no anatomy (an 'anatomy:' list of meshes)")
        anatomy = load_anatomy(scene)
        settings.clearance = scene.clearance
        measure = Clearance(robot, scene, anatomy=anatomy)
    solver = ExactIKSolver(robot, settings, anatomy=anatomy)
    target_t = None if tangent is None else np.array(tangent)
    res = solver.solve(np.array(position), target_t, seed)
    if how == "model+exact" and anatomy is not None and res.status != "converged":
        res = solver.solve(np.array(position), target_t, None)  # the model's start could not be made clear
        how = "exact"
    status = res.status
    report = measure(res.joints) if measure is not None else None
    if report is not None and (status == "converged" and not report.meets):
        status = "no_clear_solution"
    elif report is not None and status != "converged":
        status = "no_clear_solution"
    if args.json:
        out = res.to_json()
        out["status"] = status
        out["ik"] = how
        if tangent is None:
            out["tangent_free"] = True
        if report is not None:
            out["clearance"] = report.clearance
            out["clearance_at"] = {k: v for k, v in report.to_json().items()
                                   if k in ("arc_length", "tube", "point", "surface_point", "anatomy_point", "mesh")}
            out["margin"] = report.margin
        if res.null_space is not None:
            out["null_space"] = res.null_space
        print(json_text.dumps(out))
    else:
        _print(robot, res, "exact model", True)
        if status == "no_clear_solution":
            print(f"no_clear_solution: no clear backbone reaches the target; the closest clear approach is above "
                  f"({res.position_error * 1e3:.3f} mm from it)")
        if report is not None:
            print(f"clearance {report.clearance * 1e3:.4f} mm (scene's {report.margin * 1e3:.3f} mm) at s = "
                  f"{report.arc_length * 1e3:.2f} mm on {report.tube}, nearest anatomy point "
                  + "(" + ", ".join(f"{x * 1e3:.3f}" for x in report.anatomy_point) + f") mm on {report.mesh}")
        if res.null_space is not None and res.null_space["steps"] > 0:
            n = res.null_space
            print(f"null space: {n['steps']} steps ({n['evaluations']} evaluations): clearance term "
                  f"{n['clearance_term_before']:.4f} -> {n['clearance_term_after']:.4f}, stability "
                  f"{n['stability_term_before']:.4f} -> {n['stability_term_after']:.4f}, limits "
                  f"{n['limits_term_before']:.4f} -> {n['limits_term_after']:.4f}")
    return 0 if status == "converged" else 1
