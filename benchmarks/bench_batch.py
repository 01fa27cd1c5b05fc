"""Per-configuration overhead of the Python batch calls.

    taskset -c 0 python benchmarks/bench_batch.py

The batch functions report the time of their C++ loop; the overhead is the
rest of the call (argument checks, numpy conversion, result arrays), per
configuration. Each batch on one thread and on every core (``threads``: the
cold rows are shared among threads; "C++" is then wall time of the loop over
the configurations, so it drops with the cores).
"""

import time

import numpy as np

import ctrkit


def measure(name, call, n, repeats=5):
    best = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = call()
        wall = time.perf_counter() - t0
        overhead = (wall - out.seconds) / n
        if best is None or wall < best[0]:
            best = (wall, out.seconds, overhead)
    wall, core, overhead = best
    print(f"{name:34s} N={n:6d}  wall {wall * 1e3:8.2f} ms  C++ {core / n * 1e6:6.3f} us/config"
          f"  overhead {overhead * 1e6:6.3f} us/config")


def main():
    robot = ctrkit.load_robot("dupont2010")
    rng = np.random.default_rng(0)
    for n in (1000, 100000):
        q = robot.random_joints(n, rng)
        psi = rng.uniform(-np.pi, np.pi, (n, 2))
        l3 = rng.uniform(-0.075, -0.018, (n, 1))
        for threads in (1, None):
            label = "1 thread" if threads == 1 else "all cores"
            measure(f"tip_ivp batch, {label}", lambda: robot.tip_ivp(psi, l3, threads=threads), n)
            measure(f"fk_batch (cold), {label}", lambda: robot.fk_batch(q, threads=threads), n)
    t = np.linspace(0, 1, 100000)
    traj = np.column_stack([0.3 * t, 2 * t, -3 * t, 0.02 * t, -0.075 + 0.05 * t])
    measure("fk_batch warm-started trajectory", lambda: robot.fk_batch(traj, warm_start=True), len(t))


if __name__ == "__main__":
    main()
