"""``ctrkit demo``: what the library does, in one run.

Solves the forward kinematics of the paper's robot over a sweep of its joints,
prints a table, and writes ``demo-report/`` with a plot of the backbones and a
summary.json of the figures printed.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np


def run_demo(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from .robot import load_robot

    console = Console()
    robot = load_robot(args.robot)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)

    # A sweep: tube 3 rotating relative to the pair, at two extensions.
    home = robot.home()
    configs = []
    for frac in (0.0, 1.0):
        for a in np.linspace(0.0, 2.0 * math.pi, 7)[:-1]:
            q = home.copy()
            q[robot.num_tubes - 1] = a
            if robot.num_joints > robot.num_tubes:
                lim = robot.joint_limits[-1]
                q[-1] = lim[0] + frac * (lim[1] - lim[0])
            configs.append(q)
    configs = np.array(configs)

    t0 = time.perf_counter()
    batch = robot.fk_batch(configs)
    elapsed = time.perf_counter() - t0

    table = Table(title=f"{robot.name}: forward kinematics (exact boundary-value model)")
    for name in robot.joint_names:
        table.add_column(name, justify="right")
    for col in ("x mm", "y mm", "z mm", "bend deg", "iters"):
        table.add_column(col, justify="right")
    rows = []
    for q, p, t, it in zip(configs, batch.position, batch.tangent, batch.iterations):
        bend = math.degrees(math.acos(max(-1.0, min(1.0, t[2]))))
        table.add_row(*[f"{v:.3f}" for v in q], *[f"{v * 1e3:.3f}" for v in p], f"{bend:.2f}", str(it))
        rows.append({"joints": q.tolist(), "position": p.tolist(), "tangent": t.tolist(),
                     "iterations": int(it)})
    console.print(table)
    console.print(f"{len(configs)} configurations solved in {elapsed * 1e3:.2f} ms "
                  f"({elapsed / len(configs) * 1e6:.1f} us each, all converged: "
                  f"{bool(batch.converged.all())})")

    _plot_shapes(robot, configs, out / "shapes.png")
    summary = {"robot": robot.name, "configurations": rows,
               "all_converged": bool(batch.converged.all()),
               "seconds": elapsed}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    console.print(f"wrote {out / 'shapes.png'} and {out / 'summary.json'}")
    return 0 if batch.converged.all() else 1


def _plot_shapes(robot, configs, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for q in configs:
        shape = robot.shape(q, num=120)
        p = shape.position * 1e3
        ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.5)
        ax.scatter(*p[-1], s=8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title(f"{robot.name}: backbones over a sweep of the last tube's rotation")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
