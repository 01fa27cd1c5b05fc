"""Calibration study (docs/calibration.md): coverage of the reported standard
errors and held-out predictions, over many noisy draws.

    nice python benchmarks/bench_calibration.py [--draws 100] [--rows 60] [--robot dupont2010]

A robot whose default parameters (stiffness ratios, precurvatures) are off its
file by 5-20 % (either sign, drawn once from --seed) is "measured" at --rows
random configurations per draw, with Gaussian noise of 0.05 mm per position
component and 0.05 degrees per tangent-tilt component; each draw is calibrated
from the file's values. Printed: the fraction of estimates within 1 and 2 of
their reported standard errors of the truth (a correct error model gives 68.3 %
and 95.4 %, within the binomial scatter printed beside them), the distribution
of the z-scores, and the held-out error: the calibrated robot against the true
one on 200 configurations no draw saw (noise-free), max and mean over draws.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import ctrkit
from ctrkit.calibration import calibrate, select_parameters, synthetic_measurements

NOISE_P = 0.05e-3  # m per position component
NOISE_T = math.radians(0.05)  # rad per tilt component


def perturbed_truth(robot, rng) -> dict:
    """Each default parameter off its file value by 5-20 % (either sign)."""
    truth = {}
    d = robot.spec.description
    for p in select_parameters(robot, None):
        sec = d.tubes[p.tube].sections[p.section]
        v = sec.bending_stiffness / d.tubes[0].sections[0].bending_stiffness if p.kind == "EI_ratio" else sec.curvature
        truth[p.name] = v * (1.0 + rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 0.2))
    return truth


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="dupont2010")
    ap.add_argument("--draws", type=int, default=100)
    ap.add_argument("--rows", type=int, default=60)
    ap.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args()
    robot = ctrkit.load_robot(args.robot)
    rng = np.random.default_rng(args.seed)
    truth = perturbed_truth(robot, rng)
    names = list(truth)
    held_out = robot.random_joints(200, np.random.default_rng(args.seed + 1))
    true_tips = synthetic_measurements(robot, held_out, truth=truth).position
    print(f"{args.robot}: {len(names)} parameters, truth off the file by "
          + ", ".join(f"{n} {100 * (truth[n] / v - 1):+.1f} %"
                      for n, v in zip(names, [p for p in _file_values(robot, names)])))
    print(f"{args.draws} draws x {args.rows} configurations, noise {NOISE_P * 1e3:.2f} mm, "
          f"{math.degrees(NOISE_T):.2f} deg")
    zs, held, rms_after, secs, failed = [], [], [], [], 0
    for draw in range(args.draws):
        data = synthetic_measurements(robot, robot.random_joints(args.rows, rng), truth=truth,
                                      position_noise=NOISE_P, angle_noise=NOISE_T, rng=rng)
        t0 = time.perf_counter()
        res = calibrate(robot, data)
        secs.append(time.perf_counter() - t0)
        if not res.converged or not res.identifiable.all():
            failed += 1
            continue
        zs.append([(res.value(n) - truth[n]) / s for n, s in zip(names, res.std)])
        rms_after.append(res.rms_position())
        pred = synthetic_measurements(robot, held_out, truth={n: res.value(n) for n in names}).position
        held.append(np.linalg.norm(pred - true_tips, axis=1))
    z = np.abs(np.array(zs))
    n = z.size
    for k, expect in ((1, 0.6827), (2, 0.9545)):
        frac = float(np.mean(z < k))
        sd = math.sqrt(expect * (1 - expect) / n)
        print(f"within {k} std: {100 * frac:.1f} % of {n} estimates (expected {100 * expect:.1f} % "
              f"+- {100 * sd:.1f} % binomial)")
    per = np.mean(z < 1, axis=0), np.mean(z < 2, axis=0)
    for j, name in enumerate(names):
        print(f"    {name:28s} within 1 std {100 * per[0][j]:5.1f} %, within 2 std {100 * per[1][j]:5.1f} %")
    zz = np.array(zs)
    print(f"z-scores: mean {zz.mean():+.3f}, std {zz.std():.3f} (1 expected), max |z| {z.max():.2f}")
    held = np.array(held)
    print(f"held-out tips (200 configurations, calibrated vs true robot): max {1e3 * held.max():.4f} mm, "
          f"mean {1e3 * held.mean():.4f} mm; worst draw's mean {1e3 * held.mean(axis=1).max():.4f} mm")
    print(f"rms position residual after: {1e3 * np.mean(rms_after):.4f} mm "
          f"(noise alone {1e3 * NOISE_P * math.sqrt(3):.4f} mm); draws not converged or not identifiable: {failed}")
    print(f"calibration time per draw: median {np.median(secs):.2f} s, max {np.max(secs):.2f} s")


def _file_values(robot, names):
    d = robot.spec.description
    out = []
    for p in select_parameters(robot, names):
        sec = d.tubes[p.tube].sections[p.section]
        out.append(sec.bending_stiffness / d.tubes[0].sections[0].bending_stiffness
                   if p.kind == "EI_ratio" else sec.curvature)
    return out


if __name__ == "__main__":
    main()
