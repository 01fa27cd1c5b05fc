"""Inverse kinematics on a fitted model (default: dupont2010's): tracking, cold
starts, unreachable targets, and the exact refinement.

    taskset -c 0 python benchmarks/bench_ik.py [MODEL_FILE [COLD_TARGETS]]

(without a file, dupont2010's cached default model; with one, the robot it was
fitted for; COLD_TARGETS: 10000). Times are those measured inside the C++
solver for each call, one core.
"""

import math
import sys

import numpy as np

import ctrkit
from ctrkit.fitting import cached_model
from ctrkit.ik import IKSettings, IKSolver
from ctrkit.model import load_model


def pct(a, q):
    return float(np.percentile(a, q))


def tracking(solver, model, rng, centers=12):
    print("\n1. tracking: 10 mm amplitude, 10 Hz sinusoid sampled at 1 kHz (0.5 s), warm start")
    robot = model.robot
    t = np.arange(500) / 1000.0
    directions = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1], "diagonal": [1, 1, 1]}
    strict = IKSettings()
    strict.max_iterations = 200
    checker = IKSolver(model, strict)
    us, iters, fails, tried, kept = [], [], 0, 0, 0
    worst_p = worst_a = 0.0
    while kept < centers and tried < 200:
        tried += 1
        q0 = robot.random_joints(1, rng)[0]
        out = model.evaluate(q0)
        p0, t0 = out.position[0], out.tangent[0]
        name = list(directions)[kept % len(directions)]
        d = np.array(directions[name], dtype=float)
        d /= np.linalg.norm(d)
        targets = np.column_stack([p0 + 0.010 * np.sin(2 * math.pi * 10 * t)[:, None] * d, np.tile(t0, (len(t), 1))])
        # Keep only paths the model can follow everywhere (checked with a large budget).
        if not (checker.solve_batch(targets, q0).status == "converged").all():
            continue
        kept += 1
        b = solver.solve_batch(targets, q0)
        us.append(b.microseconds)
        iters.append(b.iterations)
        fails += int((b.status != "converged").sum())
        worst_p = max(worst_p, float(b.position_error.max()))
        worst_a = max(worst_a, float(b.angle_error.max()))
    us, iters = np.concatenate(us), np.concatenate(iters)
    print(f"   {kept} paths ({tried - kept} candidate paths left the workspace and were skipped), "
          f"{len(us)} cycles")
    print(f"   converged every cycle: {fails == 0} ({fails} not); iterations max {iters.max()}, "
          f"mean {iters.mean():.2f}; histogram {np.bincount(iters).tolist()}")
    print(f"   worst error after each cycle: {worst_p * 1e3:.2e} mm, {math.degrees(worst_a):.2e} deg")
    print(f"   time per cycle: median {np.median(us):.2f} us, p99 {pct(us, 99):.2f} us, max {us.max():.2f} us")


def cold(solver, model, rng, n=10000):
    print(f"\n2. cold start: {n} random reachable targets (model tips of random joints) from home")
    robot = model.robot
    q = robot.random_joints(n, rng)
    out = model.evaluate(q)
    ok = np.zeros(n, bool)
    iters = np.zeros(n, int)
    us = np.zeros(n)
    status = []
    for k in range(n):
        r = solver.solve(out.position[k], out.tangent[k], None)
        ok[k] = r.position_error <= 0.05e-3 and r.angle_error <= math.radians(0.05)
        iters[k], us[k] = r.iterations, r.microseconds
        status.append(r.status)
    print(f"   solved to 0.05 mm and 0.05 deg within 50 iterations: {ok.sum()} / {n} = {ok.mean() * 100:.2f} %")
    hist = np.bincount(np.minimum(iters, 50), minlength=51)
    print("   iteration histogram (iterations: count): " +
          ", ".join(f"{i}: {c}" for i, c in enumerate(hist) if c))
    print(f"   time: median {np.median(us):.1f} us, p99 {pct(us, 99):.1f} us")
    bad = np.flatnonzero(~ok)
    bad_status = [status[i] for i in bad]
    print(f"   failures: {len(bad)} (status: " +
          ", ".join(f"{s}: {bad_status.count(s)}" for s in sorted(set(bad_status))) + ")")
    for i in bad[:5]:
        print(f"     target joints {np.round(q[i], 3).tolist()}")


def unreachable(solver, model):
    print("\n3. unreachable targets")
    robot = model.robot
    lim = robot.joint_limits
    cases = {"far away": ([0.3, 0.0, 0.0], [0, 0, 1]), "behind the base": ([0.0, 0.0, -0.1], [0, 0, -1]),
             "beyond full extension": ([0.0, 0.0, 0.5], [0, 0, 1]),
             "impossible tangent": ([0.0, 0.0, 0.22], [0, 0, -1])}
    for name, (p, t) in cases.items():
        r = solver.solve(np.array(p), np.array(t), robot.home())
        inside = all(lim[j, 0] - 1e-12 <= r.joints[j] <= lim[j, 1] + 1e-12 for j in range(robot.num_joints))
        print(f"   {name:22s}: status {r.status:11s} error {r.position_error * 1e3:8.2f} mm "
              f"{math.degrees(r.angle_error):7.2f} deg  joints within limits {inside}  "
              f"finite {bool(np.all(np.isfinite(r.joints)))}")


def exact(solver, model, rng, n=1000):
    print(f"\n4. exact refinement: {n} random targets (exact tips of random joints)")
    robot = model.robot
    q = robot.random_joints(n, rng)
    fk = robot.fk_batch(q)
    ok = 0
    cost = []
    for k in range(n):
        r = solver.solve(fk.position[k], fk.tangent[k], None, exact=True)
        check = robot.fk(r.joints, check_limits=False)
        ep = np.linalg.norm(check.position - fk.position[k])
        ea = math.atan2(np.linalg.norm(np.cross(check.tangent, fk.tangent[k])), np.dot(check.tangent, fk.tangent[k]))
        ok += ep <= 1e-6 and ea <= 1e-6
        cost.append(r.microseconds)
    print(f"   reached on the exact model to 1e-6 m and 1e-6 rad: {ok} / {n}")
    print(f"   exact refinement cost (after the approximate solve): median {np.median(cost):.1f} us, "
          f"p99 {pct(cost, 99):.1f} us")


def main():
    model = load_model(sys.argv[1]) if len(sys.argv) > 1 else cached_model(ctrkit.load_robot("dupont2010"))
    robot = model.robot
    print(f"{robot.name}: model with angle orders {model.angle_orders}, gamma = "
          f"{IKSolver(model).gamma * 1e3:.3f} mm/rad")
    rng = np.random.default_rng(2010)
    solver = IKSolver(model)
    tracking(solver, model, rng)
    cold(solver, model, rng, int(sys.argv[2]) if len(sys.argv) > 2 else 10000)
    unreachable(solver, model)
    exact(solver, model, rng)


if __name__ == "__main__":
    main()
