"""What one design of a study costs (docs/performance.md, "Design studies").

    python benchmarks/bench_design.py [STUDY.yaml] [--designs N] [--seed S] [--robot FILE]

Evaluates the study's base robot and N random designs from its space (in this
process, no Dask) and prints, per evaluation, the survey (translation samples x
distal-angle grid: one tip pass with the Jacobi fields each) and the targets'
exact IK (per target: tries, FK evaluations, microseconds), then the medians.
Default study: examples/design/study.yaml. ``--robot FILE`` (e.g. a study's best.yaml)
also prints that robot's cost pose by pose (reached or not, FK evaluations, microseconds).
"""

import argparse
import time
from pathlib import Path

import numpy as np

from ctrkit.design import evaluate_design, evaluate_start, setup_problem
from ctrkit.io.study_file import read_study

ROOT = Path(__file__).resolve().parents[1]
ap = argparse.ArgumentParser()
ap.add_argument("study", nargs="?", default=str(ROOT / "examples" / "design" / "study.yaml"))
ap.add_argument("--designs", type=int, default=40)
ap.add_argument("--seed", type=int, default=0)
ap.add_argument("--robot", default=None)
args = ap.parse_args()
problem = setup_problem(read_study(args.study))
s = problem.study
print(f"{problem.name}: {problem.num_targets} targets ({len(problem.poses)} poses for the IK); survey {s.translation_samples} translation samples x "
      f"{s.angle_grid}^{problem.num_tubes - 1} distal angles; {s.seeds_per_target} IK starts a target, "
      f"{s.ik_evaluations} evaluations each")
start = evaluate_start(problem)
print(f"start ({problem.base_name}): {start['evaluation_ms']:.1f} ms = survey {start['survey_ms']:.1f} ms "
      f"({start['equilibria']} equilibria, {1e3 * start['survey_ms'] / start['equilibria']:.1f} us each) + reach "
      f"{start['reach_ms']:.1f} ms ({start['reached']}/{start['targets']} reached, {start['ik_evaluations']} FK "
      f"evaluations, {1e3 * start['reach_ms'] / start['poses']:.0f} us a pose)")
if args.robot:
    from ctrkit import _core
    from ctrkit.design.evaluate import _settings, angle_grid, translation_samples
    from ctrkit.robot import load_robot

    robot = load_robot(args.robot)
    reach = _core.TaskReach(robot.core, _settings(problem))
    t0 = time.perf_counter()
    sv = reach.survey(translation_samples(robot, s.translation_samples), angle_grid(robot.num_tubes, s.angle_grid))
    out = reach.reach(problem.poses)
    wall = 1e3 * (time.perf_counter() - t0)
    print(f"{args.robot}: {wall:.1f} ms = survey {1e-3 * sv['microseconds']:.1f} ms + reach "
          f"{1e-3 * out['microseconds'].sum():.1f} ms over {len(problem.poses)} poses")
    for ok in (True, False):
        sel = out["reached"] == ok
        if sel.any():
            print(f"  {'reached' if ok else 'not reached'}: {int(sel.sum())} poses, median {np.median(out['microseconds'][sel]):.0f} us, "
                  f"{np.median(out['evaluations'][sel]):.0f} FK evaluations, {np.median(out['tries'][sel]):.0f} IK starts")
lo, hi = problem.bounds()
rng = np.random.default_rng(args.seed)
rows, t0 = [], time.perf_counter()
for _ in range(args.designs):
    rows.append(evaluate_design(problem, lo + (hi - lo) * rng.random(len(lo))))
wall = time.perf_counter() - t0
surveyed = [r for r in rows if r["equilibria"] > 0]
tried = [r for r in surveyed if r["ik_tries"] > 0]
print(f"{args.designs} random designs in {wall:.2f} s ({args.designs / wall:.1f} designs/s in one process): "
      f"{len(surveyed)} surveyed, {len(tried)} snap-free and tried on the targets")


def med(key, among):
    return float(np.median([r[key] for r in among])) if among else float("nan")


print(f"  surveyed: evaluation {med('evaluation_ms', surveyed):.1f} ms median, survey {med('survey_ms', surveyed):.1f}"
      f" ms ({1e3 * med('survey_ms', surveyed) / max(med('equilibria', surveyed), 1):.1f} us an equilibrium)")
if tried:
    per_pose = [1e3 * r["reach_ms"] / r["poses"] for r in tried]
    evals = [r["ik_evaluations"] / r["poses"] for r in tried]
    print(f"  tried: reach {med('reach_ms', tried):.1f} ms median ({np.median(per_pose):.0f} us and "
          f"{np.median(evals):.0f} FK evaluations a pose), {med('reached', tried):.0f} targets reached (median)")
