"""``ctrkit calibrate``: a robot's section parameters from measured tips (docs/calibration.md)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from ..io import json_text
from .common import UsageError


def add_parser(sub) -> None:
    """Register ``ctrkit calibrate`` and its options."""
    p = sub.add_parser("calibrate", help="fit stiffness ratios and precurvatures to measured tips")
    p.add_argument("robot", metavar="ROBOT")
    p.add_argument("data", metavar="DATA.csv",
                   help="header: the robot's joint names, x, y, z [, tx, ty, tz]; one row per measurement (SI)")
    p.add_argument("-o", "--output", required=True, metavar="CALIBRATED.yaml",
                   help="the calibrated robot file (same format as the input)")
    p.add_argument("--parameters", metavar="LIST",
                   help="comma separated names or groups: stiffness, curvature, torsion, base "
                        "(default stiffness,curvature)")
    p.add_argument("--position-sigma", type=float, default=0.05, metavar="MM",
                   help="measurement noise of a position component, mm (default 0.05)")
    p.add_argument("--angle-sigma", type=float, default=0.05, metavar="DEG",
                   help="measurement noise of the tangent direction, degrees (default 0.05)")
    p.add_argument("--plot", metavar="FILE", help="write the residual plot (PNG)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``ctrkit calibrate``: read robot and measurements, fit, write the calibrated robot file, print the report."""
    from ..calibration import calibrate
    from ..io.measurement_file import read_measurements
    from ..io.robot_file import read_robot_file
    from ..io.robot_writer import robot_file_data, write_robot_file
    from ..robot import load_robot

    for name, v in (("--position-sigma", args.position_sigma), ("--angle-sigma", args.angle_sigma)):
        if not (math.isfinite(v) and v > 0):
            raise UsageError(f"{name} must be a finite number > 0, got {v}")
    out = Path(args.output)
    if out.suffix not in (".yaml", ".yml"):
        raise UsageError(f"-o: the calibrated robot is a YAML file (.yaml), got {args.output!r}")
    robot = load_robot(args.robot)
    data = read_measurements(args.data, robot.joint_names)
    names = None if args.parameters is None else [n for n in args.parameters.split(",") if n.strip()]
    result = calibrate(robot, data, names, position_sigma=args.position_sigma * 1e-3,
                       angle_sigma=math.radians(args.angle_sigma))

    relative = bool(robot.core.description.relative_stiffness)
    lines = [f"{robot.name} calibrated by ctrkit calibrate from {args.data} ({len(data)} measurements):"]
    for p, b, a, s, ok in zip(result.parameters, result.before, result.after, result.std,
                              result.identifiable):
        lines.append(f"  {p.name} = {a:.6g}" + (f" +- {s:.2g}" if ok else " (held: not identifiable)")
                     + f"  (file: {b:.6g})")
    lines.append(f"rms tip position {1e3 * result.rms_position(False):.4f} mm before, "
                 f"{1e3 * result.rms_position(True):.4f} mm after")
    base = [p for p in result.parameters if p.kind == "base"]
    if base:
        lines.append("the base offset (base_x, base_y, base_z) is not part of this file")
    file_data = robot_file_data(robot.spec, result.sections, relative,
                                description=f"{robot.description} (calibrated from {Path(args.data).name})".strip())
    write_robot_file(out, file_data, "\n".join(lines))
    read_robot_file(out)  # it must load, through the same loader as every robot file

    if args.plot:
        plot_residuals(result, args.plot, f"{robot.name}: {len(data)} measurements from {Path(args.data).name}; "
                       f"before = the robot file, after = calibrated", position_sigma_mm=args.position_sigma)
    if args.json:
        report = result.to_json()
        report["robot"] = robot.name
        report["data"] = str(args.data)
        report["output"] = str(out)
        print(json_text.dumps(report))
        return 0 if result.converged else 1
    from rich.console import Console
    from rich.table import Table

    con = Console()
    table = Table(title=f"{robot.name}: calibration from {len(data)} measurements")
    table.caption = ("EI_ratio: bending stiffness relative to tube 1's first section; "
                     if any(p.kind == "EI_ratio" for p in result.parameters) else "") + "std: one standard error"
    for col in ("parameter", "unit", "file", "calibrated", "std", "change %"):
        table.add_column(col, justify="right" if col not in ("parameter", "unit") else "left",
                         no_wrap=col in ("parameter", "calibrated"))
    for p, b, a, s, ok in zip(result.parameters, result.before, result.after, result.std,
                              result.identifiable):
        change = "" if b == 0 else f"{100 * (a - b) / abs(b):+.2f}"
        unit = p.unit or ("ratio" if p.kind == "EI_ratio" else "factor" if p.kind == "torsion_scale" else "")
        table.add_row(p.name, unit, f"{b:.6g}", f"{a:.6g}" if ok else "held", f"{s:.2g}" if ok else "-", change)
    con.print(table)
    for group in result.unidentifiable_groups:
        con.print(f"[yellow]the data cannot separate[/yellow] {', '.join(group)}: held at the file's values")
    con.print(f"rms tip position: {1e3 * result.rms_position(False):.4f} mm before, "
              f"{1e3 * result.rms_position(True):.4f} mm after")
    if result.has_tangents:
        con.print(f"rms tangent angle: {math.degrees(result.rms_angle(False)):.4f} deg before, "
                  f"{math.degrees(result.rms_angle(True)):.4f} deg after")
    con.print(f"written: {out}" + (f", plot {args.plot}" if args.plot else ""))
    if not result.converged:
        con.print(f"[red]least squares did not converge[/red]: {result.message}")
    return 0 if result.converged else 1


def plot_residuals(result, path, title: str, position_sigma_mm: float = 0.05) -> None:
    """Per-measurement residuals before and after (against the data row), and the distribution of the
    position residual components after, with the assumed noise (``position_sigma_mm``) marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    before = 1e3 * np.linalg.norm(result.residual_before[:, :3], axis=1)
    after = 1e3 * np.linalg.norm(result.residual_after[:, :3], axis=1)
    panels = 3 if result.has_tangents else 2
    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 4.2))
    k = np.arange(1, len(before) + 1)  # the data row (1 = the first row after the header)
    ax = axes[0]
    ax.semilogy(k, before, ".", color="tab:red", label=f"before (rms {np.sqrt(np.mean(before**2)):.3g} mm)")
    ax.semilogy(k, after, ".", color="tab:blue", label=f"after (rms {np.sqrt(np.mean(after**2)):.3g} mm)")
    ax.set_xlabel("measurement (data row)")
    ax.set_ylabel("|model tip - measured tip|, mm")
    ax.set_title("position residual per measurement")
    ax.legend(fontsize=8)
    ax = axes[1]
    comps = 1e3 * result.residual_after[:, :3]
    lim = max(float(np.abs(comps).max()), 3 * position_sigma_mm)
    bins = np.linspace(-lim, lim, max(10, min(30, len(comps) // 4)) + 1)
    for c, name in enumerate("xyz"):
        ax.hist(comps[:, c], bins=bins, histtype="step", linewidth=1.5, label=name)
    for sgn in (-1, 1):
        ax.axvline(sgn * position_sigma_mm, color="k", ls="--", lw=0.8,
                   label=f"\u00b1{position_sigma_mm:g} mm: assumed noise" if sgn > 0 else None)
    ax.set_xlabel("model - measured, after calibration, mm")
    ax.set_ylabel("measurements")
    ax.set_title("position residual components after")
    ax.set_ylim(0, 1.45 * ax.get_ylim()[1])  # room for the legend above the bars
    ax.legend(fontsize=7, ncol=2, loc="upper left")
    if result.has_tangents:
        ax = axes[2]
        tb = np.degrees(np.linalg.norm(result.residual_before[:, 3:], axis=1))
        ta = np.degrees(np.linalg.norm(result.residual_after[:, 3:], axis=1))
        ax.semilogy(k, tb, ".", color="tab:red", label=f"before (rms {np.sqrt(np.mean(tb**2)):.3g} deg)")
        ax.semilogy(k, ta, ".", color="tab:blue", label=f"after (rms {np.sqrt(np.mean(ta**2)):.3g} deg)")
        ax.set_xlabel("measurement (data row)")
        ax.set_ylabel("tangent angle error, deg")
        ax.set_title("tangent residual per measurement")
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
