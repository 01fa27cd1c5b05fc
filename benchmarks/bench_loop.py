"""The 1 kHz loop on the simulated dupont2010: frequency response of the
closed loop (master sinusoid -> slave tip, exact model) and loop timing.

    python benchmarks/bench_loop.py [MODEL_FILE] [--plot PNG]

Prints, per frequency, the slave/master amplitude ratio and phase lag along the
sinusoid's direction, the steady-state RMS error, and the loop's lateness.
"""

import argparse
import math
import time

import numpy as np

import ctrkit
from ctrkit.control import Loop, sinusoid
from ctrkit.fitting import cached_model
from ctrkit.model import load_model

Q0 = np.array([0.0, 1.5, 2.5, 0.02, -0.05])  # mid-workspace


def run(model, freq, amplitude, seconds):
    loop = Loop(model)
    out = model.evaluate(Q0)
    p0, t0 = out.position[0], out.tangent[0]
    direction = np.array([1.0, 0.0, 0.0])
    loop.set_trajectory(sinusoid(p0, t0, direction, amplitude, freq, seconds))
    loop.start(Q0)
    time.sleep(seconds + 0.05)
    loop.stop()
    d = loop.drain()
    sel = (d["time"] > 1.0) & (d["time"] < seconds - 0.01)
    t = d["time"][sel]
    basis = np.column_stack([np.sin(2 * math.pi * freq * t), np.cos(2 * math.pi * freq * t), np.ones_like(t)])
    m = np.linalg.lstsq(basis, (d["master_position"][sel] - p0) @ direction, rcond=None)[0]
    s = np.linalg.lstsq(basis, (d["slave_position"][sel] - p0) @ direction, rcond=None)[0]
    gain = math.hypot(s[0], s[1]) / math.hypot(m[0], m[1])
    phase = math.degrees(math.atan2(s[1], s[0]) - math.atan2(m[1], m[0]))
    err = np.linalg.norm(d["slave_position"][sel] - d["master_position"][sel], axis=1)
    return {"freq": freq, "gain": gain, "phase": phase, "rms_mm": float(np.sqrt((err ** 2).mean()) * 1e3),
            "lat_med": float(np.median(d["lateness_us"])), "lat_p99": float(np.percentile(d["lateness_us"], 99)),
            "lat_max": float(d["lateness_us"].max()), "misses": loop.deadline_misses,
            "ik_p99": float(np.percentile(d["ik_us"], 99)), "ik_over": loop.ik_budget_exceeded,
            "rt": loop.realtime_granted, "rate_limited": float(np.mean((d["safety"][sel] & 4) != 0))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model", nargs="?")
    ap.add_argument("--plot", metavar="PNG")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--soak", type=float, metavar="S", help="instead: one S-second run, loop timing only")
    args = ap.parse_args()
    robot = ctrkit.load_robot("dupont2010")
    model = load_model(args.model, robot) if args.model else cached_model(robot)
    if args.soak:
        r = run(model, 2.0, 0.002, args.soak)
        print(f"{args.soak:.0f} s at 1 kHz, 2 mm 2 Hz sinusoid: SCHED_FIFO granted {r['rt']}; lateness median "
              f"{r['lat_med']:.1f} us, p99 {r['lat_p99']:.1f} us, max {r['lat_max']:.1f} us; deadline misses "
              f"{r['misses']}; IK p99 {r['ik_p99']:.1f} us, over its 300 us budget in {r['ik_over']} cycles; "
              f"tracking RMS {r['rms_mm']:.3f} mm")
        return
    rows = [run(model, f, 0.002, args.seconds) for f in (1, 2, 3, 4, 5, 6, 7, 8, 9, 10)]
    print(f"2 mm sinusoid along x from {Q0.tolist()}, {args.seconds:.0f} s each, SCHED_FIFO granted: {rows[0]['rt']}")
    print(" f Hz   gain  phase deg  rms err mm  lateness med/p99/max us  misses  IK p99 us  over budget")
    for r in rows:
        print(f"{r['freq']:5.0f}  {r['gain']:5.3f}  {r['phase']:9.1f}  {r['rms_mm']:10.3f}  "
              f"{r['lat_med']:7.1f} {r['lat_p99']:6.1f} {r['lat_max']:7.1f}  {r['misses']:6d}  {r['ik_p99']:9.1f}  {r['ik_over']:4d}")
    if args.plot:
        plot_bandwidth(rows, args.plot, f"{args.seconds:.0f} s per frequency")
        print(f"wrote {args.plot}")


def plot_bandwidth(rows, path, how: str) -> None:
    """Gain, phase and tracking error over frequency; rows: dicts with freq, gain, phase, rms_mm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = [r["freq"] for r in rows]
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    ax[0].semilogx(f, [20 * math.log10(r["gain"]) for r in rows], "o-", label=f"measured ({how})")
    ax[0].axhline(-3, color="gray", ls="--", label="-3 dB (0.707 of the amplitude)")
    ax[0].set_ylabel("slave / master amplitude [dB]")
    ax[1].semilogx(f, [r["phase"] for r in rows], "o-", color="tab:green", label=f"measured ({how})")
    ax[1].set_ylabel("phase of slave relative to master [deg]")
    ax[2].semilogx(f, [r["rms_mm"] for r in rows], "o-", color="tab:purple", label=f"measured ({how})")
    ax[2].set_ylabel("tracking error RMS [mm]")
    for a in ax:
        a.set_xlabel("master frequency [Hz]")
        a.grid(True, which="both", lw=0.3)
        a.legend(fontsize=8)
    fig.suptitle("dupont2010 closed loop (IK + PID + simulated plant), 2 mm master sinusoid along x")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

if __name__ == "__main__":
    main()
