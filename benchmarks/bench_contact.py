"""The bead task with and without contact (docs/loads.md, "Contact in the simulated loop").

    nice python benchmarks/bench_contact.py [--plant examples/plants/contact_wall.yaml] \
        [--figure docs/img/contact_demo.png]

Runs `ctrkit demo`'s bead task twice in real time on dupont2010: with the
built-in plant (no load), and with a plant file whose tip load is a contact
plane (the load-free real-time IK does not know about it). Prints per bead the
position error on the exact model of the measured joints without and with the
contact, and the modelled contact force at the end of the dwell; the largest tip
deflection (the loaded tip against the unloaded tip of the same measured joints)
and force feedback. Writes a figure: bead errors, and the modelled force on the
tip, the tip deflection and the force fed back over time.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

import ctrkit
from ctrkit.apps.bead_task import run_bead_task
from ctrkit.control import Loop
from ctrkit.fitting import cached_model
from ctrkit.io.plant_file import load_plant
from ctrkit.io.scene_file import builtin_scene_path, load_scene

ROOT = Path(__file__).resolve().parents[1]


def run(model, scene, plant, label):
    with tempfile.TemporaryDirectory() as d:
        summary = run_bead_task(Loop(model, plant), scene, Path(d))
        import csv

        with (Path(d) / "telemetry.csv").open() as f:
            rows = list(csv.DictReader(f))
    print(f"{label}: {summary['loop']['cycles']} cycles, deadline misses {summary['loop']['deadline_misses']}")
    return summary, rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", default=str(ROOT / "examples" / "plants" / "contact_wall.yaml"))
    ap.add_argument("--figure", default=str(ROOT / "docs" / "img" / "contact_demo.png"))
    args = ap.parse_args()
    robot = ctrkit.load_robot("dupont2010")
    model = cached_model(robot)
    scene = load_scene(builtin_scene_path("beads_dupont2010"))
    contact_plant = load_plant(args.plant)
    free, _ = run(model, scene, load_plant(), "no load")
    loaded, rows = run(model, scene, contact_plant, "contact")

    print(f"{'bead':>4} {'die':>3} {'error mm (no load)':>19} {'error mm (contact)':>19} {'contact force N':>16}")
    for a, b in zip(free["beads"], loaded["beads"]):
        print(f"{a['bead']:4d} {a['die']:3d} {a['position_error_mm']:19.3f} {b['position_error_mm']:19.3f} "
              f"{b['tip_force_n']:16.3f}")
    t = np.array([float(r["time_s"]) for r in rows])
    tip_f = np.array([[float(r[f"tip_force_{c}"]) for c in "xyz"] for r in rows])
    fb = np.array([[float(r[f"force_{c}"]) for c in "xyz"] for r in rows])
    slave = np.array([[float(r[f"slave_{c}"]) for c in "xyz"] for r in rows])
    q = np.array([[float(r[f"q_{n}"]) for n in robot.joint_names] for r in rows])
    every = slice(None, None, 20)  # the unloaded tip of the measured joints at 50 Hz
    unloaded = robot.fk_batch(q[every]).position
    deflection = np.linalg.norm(slave[every] - unloaded, axis=1)
    ok = np.isfinite(deflection) & (np.linalg.norm(slave[every], axis=1) > 0)
    print(f"largest modelled contact force {np.linalg.norm(tip_f, axis=1).max():.3f} N; largest tip deflection "
          f"{1e3 * deflection[ok].max():.3f} mm; largest force fed back {np.linalg.norm(fb, axis=1).max():.3f} N "
          f"(feedback: {contact_plant.load.feedback})")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 7.5), gridspec_kw={"height_ratios": [1, 1.2]})
    k = np.arange(1, len(free["beads"]) + 1)
    ax1.bar(k - 0.2, [b["position_error_mm"] for b in free["beads"]], 0.4, label="no load")
    ax1.bar(k + 0.2, [b["position_error_mm"] for b in loaded["beads"]], 0.4, label="contact plane (plant file)")
    ax1.axhline(1.0, color="k", lw=0.8, ls="--", label="1 mm: the demo's pass mark")
    ax1.set_xticks(k)
    ax1.set_xlabel("bead")
    ax1.set_ylabel("position error [mm]\n(exact model of measured joints)")
    ax1.set_title("dupont2010 bead task, load-free real-time IK: without and with a contact plane")
    ax1.legend(fontsize=8)
    ax2.plot(t, np.linalg.norm(tip_f, axis=1), lw=1.0, label="modelled contact force on the tip [N]")
    ax2.plot(t, np.linalg.norm(fb, axis=1), lw=0.8, alpha=0.8,
             label=f"force fed back to the master [N] ({contact_plant.load.feedback})")
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("force [N]")
    ax3 = ax2.twinx()
    ax3.plot(t[every][ok], 1e3 * deflection[ok], color="tab:red", lw=0.8,
             label="tip deflection: loaded vs unloaded tip of the measured joints [mm]")
    ax3.set_ylabel("deflection [mm]", color="tab:red")
    h1, l1 = ax2.get_legend_handles_labels()
    h2, l2 = ax3.get_legend_handles_labels()
    ax2.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
    fig.tight_layout()
    Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.figure, dpi=100)
    print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
