"""Accuracy of the exact model: step convergence and the independent reference.

    python benchmarks/accuracy.py

1. Convergence: the tip error of dupont2010 and niti4 (at fixed random
   configurations) as max_step and max_turn are halved together, against a run
   at 1/64 of the default steps. Fourth order shows as a ratio near 16.
2. Reference: worst tip position and tangent errors of the default settings
   against scipy DOP853 (rtol 1e-11 per smooth segment), 30 random configurations
   per robot (the same comparison the tests assert at 1e-6).
"""

import os
import sys

import numpy as np

import ctrkit

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "python"))
from reference import Reference, tangent_angle  # noqa: E402


def settings(scale):
    s = ctrkit.FKSettings()
    base = ctrkit.IntegrationSettings()
    s.integration.max_step = base.max_step * scale
    s.integration.max_turn = base.max_turn * scale
    return s


def convergence(robot, q):
    exact = robot.fk_batch(q, settings=settings(1 / 64))
    print(f"\n{robot.name}: tip error vs. step scale ({len(q)} random configurations, worst case)")
    print("  step scale   position error (m)   ratio   tangent error (rad)   ratio")
    prev = None
    for scale in (8, 4, 2, 1, 0.5, 0.25):
        b = robot.fk_batch(q, settings=settings(scale))
        ep = np.max(np.linalg.norm(b.position - exact.position, axis=1))
        et = max(tangent_angle(a, c) for a, c in zip(b.tangent, exact.tangent))
        r1 = f"{prev[0] / ep:5.1f}" if prev else "    -"
        r2 = f"{prev[1] / et:5.1f}" if prev else "    -"
        print(f"  {scale:10.3g}   {ep:18.3e}   {r1}   {et:19.3e}   {r2}")
        prev = (ep, et)


def reference(robot, q):
    ref = Reference(robot.spec.canonical)
    b = robot.fk_batch(q)
    ep = et = 0.0
    for k in range(len(q)):
        p, R = ref.forward_kinematics(q[k])
        ep = max(ep, float(np.linalg.norm(p - b.position[k])))
        et = max(et, tangent_angle(R[:, 2], b.tangent[k]))
    print(f"{robot.name}: default settings vs DOP853 on {len(q)} configurations: "
          f"worst position {ep:.2e} m, worst tangent {et:.2e} rad")


def main():
    rng = np.random.default_rng(7)
    robots = [ctrkit.load_robot(n) for n in ("dupont2010", "niti4")]
    for robot in robots:
        convergence(robot, robot.random_joints(200, rng))
    print()
    for robot in robots:
        reference(robot, robot.random_joints(30, rng))


if __name__ == "__main__":
    main()
