"""``ctrkit fk``: forward kinematics of one configuration."""

from __future__ import annotations

import argparse
import math

from ..errors import InputError
from ..io import json_text
from .common import UsageError, parse_numbers


def add_parser(sub) -> None:
    """Adds ``ctrkit fk`` to the command parsers ``sub``."""
    p = sub.add_parser("fk", help="forward kinematics of one configuration")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("--joints", required=True, metavar="V1,V2,...",
                   help="joint values, comma separated, SI units")
    p.add_argument("--force", metavar="FX,FY,FZ",
                   help="tip force, N, base frame (needs a robot with absolute stiffness)")
    p.add_argument("--moment", metavar="MX,MY,MZ",
                   help="tip moment about the tip, N m, base frame")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: position, tangent, rotation, converged, iterations, "
                        "stable, stability, status (stable_branches after the cold search; under "
                        "load also compliance, force, moment)")
    p.set_defaults(func=run)


def _load(text, what: str):
    if text is None:
        return None
    v = parse_numbers(text, what)
    if len(v) != 3:
        raise UsageError(f"{what}: give 3 components x,y,z, got {len(v)}")
    return v


def run(args: argparse.Namespace) -> int:
    """Runs ``ctrkit fk``; returns its exit status (docs/cli.md)."""
    from ..robot import load_robot

    robot = load_robot(args.robot)
    q = parse_numbers(args.joints, "--joints")
    if len(q) != robot.num_joints:
        raise UsageError(
            f"--joints: {robot.name} has {robot.num_joints} joints "
            f"({', '.join(robot.joint_names)}), got {len(q)} values"
        )
    force, moment = _load(args.force, "--force"), _load(args.moment, "--moment")
    loaded = force is not None or moment is not None
    if loaded and robot.core.description.relative_stiffness:
        raise UsageError(
            f"--force/--moment: robot {robot.name!r} gives relative stiffnesses (relative_EI); "
            "a load needs the bending stiffness in N m^2 (EI, or E with the tube diameters)"
        )
    try:
        if loaded:
            res = robot.fk(q, force=force, moment=moment, compliance=True, stability=True)
        else:
            res = robot.fk(q)
    except InputError as exc:
        raise UsageError(f"--joints: {exc}") from None
    # Success is a converged, stable solution: one on an unstable branch (no stable
    # one found) exits 1 with its status.
    ok = bool(res.converged and res.stable and not getattr(res, "overstrained", False))
    if args.json:
        print(json_text.dumps(res.to_json()))
        return 0 if ok else 1
    from rich.console import Console

    con = Console()
    p, t = res.position * 1e3, res.tangent
    con.print(f"[bold]{robot.name}[/bold]  joints ({', '.join(robot.joint_names)}) = {q}")
    con.print(f"tip position (mm): {p[0]:10.4f} {p[1]:10.4f} {p[2]:10.4f}")
    con.print(f"tip tangent       : {t[0]:10.6f} {t[1]:10.6f} {t[2]:10.6f}")
    bend = math.degrees(math.acos(max(-1.0, min(1.0, t[2]))))
    con.print(f"angle from base z : {bend:.3f} deg")
    if loaded:
        f, m = res.force, res.moment
        con.print(f"tip force (N)     : {f[0]:10.4g} {f[1]:10.4g} {f[2]:10.4g}")
        con.print(f"tip moment (N m)  : {m[0]:10.4g} {m[1]:10.4g} {m[2]:10.4g}")
        c = res.compliance
        con.print("compliance (rows dx dy dz in mm, rx ry rz in mrad; columns Fx Fy Fz per N, "
                  "Mx My Mz per N m):")
        for r in range(6):
            con.print("  " + " ".join(f"{1e3 * c[r, k]:11.4g}" for k in range(6)))
    if loaded:
        from ..robot import LoadedFKSettings

        limit = LoadedFKSettings().max_strain
        part = "" if res.converged else f" of the {100 * res.load_fraction:.3g} % of the load solved"
        if res.max_strain is None:
            con.print("max strain        : unknown (" + ("no part of the load was solved)" if not res.converged and
                      robot.core.description.tubes[0].outer_diameter > 0 else "the robot file gives no tube diameters)"))
        else:
            con.print(f"max strain        : {100 * res.max_strain:.3g} %{part} ({res.strain_tube}, s = "
                      f"{res.strain_s * 1e3:.1f} mm; limit {100 * limit:.3g} %)")
        if res.overstrained:
            con.print(f"[red]OVERSTRAINED: the load strains {res.strain_tube} beyond the {100 * limit:.3g} % "
                      "NiTi recovers (the tube would deform for good): not a physical solution"
                      f"{'' if res.converged else '; the load was not applied further'}[/red]")
    state = "stable" if res.stable else "[red]UNSTABLE (the robot snaps away from it)[/red]"
    if not res.converged:
        # No equilibrium was found: its stability is unknown (the measure of an unconverged iterate means nothing).
        state = "[red]unknown: Newton did not converge, no equilibrium found[/red]"
    elif res.status == "bistable":
        state = f"stable, bistable ({res.stable_branches} stable solutions; this is the one " \
                "reached by turning from aligned tubes)"
    elif res.stable_branches == 0:
        state += ": no stable solution found"
    measure = f"measure {res.stability:.4g}, " if res.converged else ""
    con.print(f"stability         : {state} ({measure}docs/stability.md)")
    status = "converged" if res.converged else "[red]NOT converged[/red]"
    con.print(f"Newton            : {status} in {res.iterations} iterations "
              f"(residual {res.residual:.1e} rad)")
    return 0 if ok else 1
