"""Writes a synthetic measurement file to try `ctrkit calibrate` on (docs/calibration.md).

    python examples/calibration/make_measurements.py [-o measured.csv] [--rows 80] [--seed 1]

The "measured" robot is dupont2010 with its stiffness ratios and precurvatures
changed by 5-20 % (the printed truth), seen by a tracker with 0.05 mm noise per
position component and 0.05 degrees per tangent-tilt component, at random joints
within the robot's limits. Calibrating the file's robot on it should recover the
printed values within about two of the reported standard errors.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import ctrkit
from ctrkit.calibration import select_parameters, synthetic_measurements
from ctrkit.io.measurement_file import write_measurements


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default="measured.csv")
    ap.add_argument("--rows", type=int, default=80)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    robot = ctrkit.load_robot("dupont2010")
    rng = np.random.default_rng(args.seed)
    d = robot.spec.description
    truth = {}
    for p in select_parameters(robot, None):
        sec = d.tubes[p.tube].sections[p.section]
        v = sec.bending_stiffness / d.tubes[0].sections[0].bending_stiffness if p.kind == "EI_ratio" else sec.curvature
        truth[p.name] = v * (1.0 + rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 0.2))
        print(f"true {p.name:28s} {truth[p.name]:10.5g}  (file {v:.5g}, {100 * (truth[p.name] / v - 1):+.1f} %)")
    data = synthetic_measurements(robot, robot.random_joints(args.rows, rng), truth=truth,
                                  position_noise=0.05e-3, angle_noise=math.radians(0.05), rng=rng)
    write_measurements(args.output, robot.joint_names, data)
    print(f"wrote {args.output}: {args.rows} measured tips (positions and tangents)")


if __name__ == "__main__":
    main()
