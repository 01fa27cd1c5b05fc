"""Stability maps for design (docs/stability.md): where in its joint space a robot
can snap, and the largest box of translations over which it cannot, whatever the
rotations.

Two samplings, both on the exact model:

- **joint space**: random joint vectors within the limits, each solved by the
  cold-start forward kinematics, which searches for every stable solution.
  ``stable_fraction`` is the fraction whose equilibrium is unique and stable
  (status ``stable``); the others (``bistable``: several stable solutions, so a
  rotation through them snaps; ``unstable``: no stable one found) are the
  ``unstable_examples``.
- **translation grid**: at every node of a grid over the translation joints
  (those that change the robot's shape; without a front plate tube 1's
  translation is a rigid motion and is held at mid-range), the stability measure
  of the equilibria on a grid over the distal angles (one tip pass each, every
  rotation of the tubes is reached). A node is snap-free when every one is
  stable: the tip map is then one-to-one, so no rotation can snap.
  ``stable_translation_box`` is the largest box of snap-free nodes (by volume
  relative to the limits). It is checked at the nodes only; finer ``samples``
  give finer grids.

A robot with coupled limits (carriage spacing, distal extension) can never
reach the grid nodes that break them, and those are often where it would snap.
They are not solved: they count neither as snap-free nor as snapping, the box
is the largest one whose *reachable* nodes are all snap-free (it contains at
least one), and ``worst_stability`` is the minimum over reachable nodes.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import _core
from .errors import InputError
from .robot import Robot

__all__ = ["StabilityMap", "stability_map", "plot_stability_map"]

#: Joint-space samples: at least / at most.
MIN_SAMPLES, MAX_SAMPLES = 10, 1_000_000
#: Unstable examples reported at most.
MAX_EXAMPLES = 20


@dataclass
class StabilityMap:
    """The result of :func:`stability_map` (module docstring)."""

    robot: str  #: robot name
    joint_names: list  #: joint names in joint order
    samples: int  #: random joint vectors solved
    stable_fraction: float  #: fraction with a unique, stable equilibrium
    status_counts: dict  #: FK status -> count over the samples
    unstable_examples: list  #: up to MAX_EXAMPLES dicts: joints (by name), status, stable_branches, stability
    translation_names: list  #: the translation joints of the grid (shape-changing ones)
    nodes: list  #: per grid translation: (m,) node values, m
    snap_free: np.ndarray  #: bool grid over the nodes: reachable and every equilibrium stable
    worst: np.ndarray  #: min stability measure over the distal-angle grid, per node (NaN: unreachable)
    stable_translation_box: Optional[dict]  #: name -> [lo, hi] m (all translations), None if none
    reachable: np.ndarray  #: bool grid over the nodes: inside the coupled limits
    equilibria: int  #: tip passes of the grid (distal angles x reachable nodes)
    alpha: np.ndarray  #: (nodes, P, n-1) input angles of the grid equilibria, wrapped to [-pi, pi)
    measure: np.ndarray  #: (nodes, P) their stability measure
    seconds: float  #: wall time

    def to_json(self) -> dict:
        """JSON-ready summary: stable_fraction, unstable_examples, stable_translation_box and counts."""
        return {
            "robot": self.robot,
            "samples": self.samples,
            "stable_fraction": float(self.stable_fraction),
            "status_counts": {k: int(v) for k, v in self.status_counts.items()},
            "unstable_examples": self.unstable_examples,
            "stable_translation_box": self.stable_translation_box,
            "translation_grid": {name: [float(v) for v in nodes]
                                 for name, nodes in zip(self.translation_names, self.nodes)},
            "snap_free_nodes": int(self.snap_free.sum()),
            "grid_nodes": int(self.snap_free.size),
            "reachable_nodes": int(self.reachable.sum()),
            "worst_stability": (float(np.min(self.worst[self.reachable]))
                                if self.reachable.any() else None),
            "equilibria": int(self.equilibria),
            "seconds": float(self.seconds),
        }


def _shape_translations(robot: Robot) -> list[int]:
    """Joint indices of the translations that change the robot's shape."""
    n = robot.num_tubes
    desc = robot.core.description
    rigid = -1 if getattr(desc, "front_plate", False) else robot.core.base_translation
    return [n + t for t in range(robot.num_joints - n) if t != rigid]


def _reachable_fraction(robot: Robot, trans: list[int]) -> float:
    """Fraction of the translation box (other joints at home) inside the coupled limits."""
    if robot.coupled_constraints[1].size == 0 or not trans:
        return 1.0
    lim = robot.joint_limits
    rows = np.broadcast_to(robot.home(), (4096, robot.num_joints)).copy()
    u = np.random.default_rng(12345).random((len(rows), len(trans)))
    for d, j in enumerate(trans):
        rows[:, j] = lim[j, 0] + (lim[j, 1] - lim[j, 0]) * u[:, d]
    return max(float(np.mean(robot.within_coupled_limits(rows))), 1e-3)


def _grid_sizes(robot: Robot, samples: int, reachable: float = 1.0) -> tuple[int, int]:
    """Nodes per translation and distal-angle points per tube, scaled with samples.
    ``reachable``: the fraction of the translation box inside the coupled limits;
    the grid is refined so that about as many nodes are reachable as without them."""
    nt = len(_shape_translations(robot))
    u = robot.num_tubes - 1
    # About `samples` tip passes over the translation grid, split evenly in
    # (log) between the translation nodes and the distal angles.
    budget = max(64, 4 * samples)
    dims = nt + u
    per = budget ** (1.0 / max(dims, 1))
    m = int(min(33, max(3, round(per * reachable ** (-1.0 / max(nt, 1)))))) if nt else 1
    solved = max(m ** nt * reachable, 1.0)
    p = int(min(96, max(6, round(budget / solved) ** (1.0 / max(u, 1))))) if u else 1
    return m, p


def _box_counter(mask: np.ndarray):
    """count(lo, hi): the True entries of mask in the index box [lo, hi] (summed-area table)."""
    nt = mask.ndim
    table = mask.astype(np.int64)
    for axis in range(nt):
        table = np.cumsum(table, axis=axis)
    table = np.pad(table, [(1, 0)] * nt)

    def count(lo, hi):
        total = 0
        for corner in itertools.product((0, 1), repeat=nt):
            idx = tuple(hi[d] + 1 if c else lo[d] for d, c in enumerate(corner))
            sign = (-1) ** (nt - sum(corner))
            total += sign * table[idx]
        return total

    return count


def _largest_box(ok: np.ndarray, nodes: list, reachable: Optional[np.ndarray] = None) -> Optional[tuple]:
    """Index ranges (lo, hi) per dimension of the largest box whose reachable nodes
    are all True and which holds at least one: by volume relative to each node span
    (ties: more nodes), or, when some nodes are unreachable, by the reachable nodes
    it holds (ties: volume). None when no node is True. ``reachable``: all by default."""
    if reachable is None:
        reachable = np.ones(ok.shape, dtype=bool)
    ok = ok & reachable
    if ok.size == 0 or not ok.any():
        return None
    nt = ok.ndim
    bad_in = _box_counter(reachable & ~ok)
    good_in = _box_counter(ok)
    coupled = not reachable.all()

    spans = [max(float(v[-1] - v[0]), 1e-300) for v in nodes]
    best, best_key = None, (-1.0, -1)
    ranges = [[(a, b) for a in range(len(v)) for b in range(a, len(v))] for v in nodes]
    for box in itertools.product(*ranges):
        lo = [a for a, _ in box]
        hi = [b for _, b in box]
        volume = math.prod((nodes[d][hi[d]] - nodes[d][lo[d]]) / spans[d] for d in range(nt))
        count = math.prod(hi[d] - lo[d] + 1 for d in range(nt))
        if coupled:
            # Rank by the reachable part the box covers (its reachable nodes), not its
            # volume, most of which the robot may never reach.
            if count <= best_key[0]:
                continue
            good = good_in(lo, hi)
            key = (good, round(volume, 12))
            if key <= best_key or bad_in(lo, hi) != 0 or good == 0:
                continue
            best, best_key = (lo, hi), key
            continue
        key = (round(volume, 12), count)
        if key <= best_key:
            continue
        if bad_in(lo, hi) == 0 and good_in(lo, hi) > 0:
            best, best_key = (lo, hi), key
    if best is not None:  # shrink to the reachable nodes it holds: claim no more than was solved
        lo, hi = best
        inside = tuple(slice(a, b + 1) for a, b in zip(lo, hi))
        where = np.argwhere(reachable[inside])
        best = ([a + int(k) for a, k in zip(lo, where.min(axis=0))],
                [a + int(k) for a, k in zip(lo, where.max(axis=0))])
    return best


def stability_map(robot: Robot, samples: int = 2000, rng: Optional[np.random.Generator] = None,
                  progress: Optional[Callable[[int, int], None]] = None) -> StabilityMap:
    """Samples the joint space and a translation grid of ``robot`` (module docstring).

    ``samples``: random joint vectors (the translation and distal-angle grids
    scale with it); ``progress(done, total)`` is called as work completes.
    """
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)):
        raise InputError(f"samples must be an integer, got {samples!r}")
    if not MIN_SAMPLES <= samples <= MAX_SAMPLES:
        raise InputError(f"samples must be in [{MIN_SAMPLES}, {MAX_SAMPLES}], got {samples}")
    rng = rng or np.random.default_rng(0)
    t0 = time.perf_counter()
    n, names = robot.num_tubes, robot.joint_names
    lim = robot.joint_limits
    home = robot.home()
    trans = _shape_translations(robot)
    m, p = _grid_sizes(robot, samples, _reachable_fraction(robot, trans))
    nodes = [np.linspace(lim[j, 0], lim[j, 1], m) if lim[j, 1] > lim[j, 0] else np.array([lim[j, 0]])
             for j in trans]
    node_list = list(itertools.product(*[range(len(v)) for v in nodes])) if trans else [()]
    # Distal angles: a grid over the torus, psi_2..n in [-pi, pi).
    axis = -math.pi + 2.0 * math.pi * np.arange(p) / p
    psi = np.array(list(itertools.product(axis, repeat=n - 1))) if n > 1 else np.zeros((1, 0))
    chunk = 4096
    total_work = samples + len(node_list) * len(psi)
    done = 0

    def tick(k):
        nonlocal done
        done += k
        if progress is not None:
            progress(done, total_work)

    # 1. Joint space: cold starts with the branch search.
    q = robot.random_joints(samples, rng)
    status = np.empty(samples, dtype=object)
    branches = np.empty(samples, dtype=int)
    measure_q = np.empty(samples)
    settings = _core.FKSettings()
    for a in range(0, samples, chunk):
        b = min(samples, a + chunk)
        out = _core.fk_batch(robot.core, settings, np.ascontiguousarray(q[a:b]), False, False)
        status[a:b] = np.array(_core.FK_STATUS)[out["status"]]
        branches[a:b] = out["stable_branches"]
        measure_q[a:b] = out["stability"]
        tick(b - a)
    counts = {s: int(np.sum(status == s)) for s in _core.FK_STATUS}
    unique = status == "stable"
    snapping = np.flatnonzero(~unique)
    # The examples: the least stable first (unstable, then bistable).
    order = snapping[np.argsort(measure_q[snapping] + 10.0 * (status[snapping] == "bistable"))]
    examples = []
    for i in order[:MAX_EXAMPLES]:
        examples.append({
            "joints": {nm: float(v) for nm, v in zip(names, q[i])},
            "status": str(status[i]),
            "stable_branches": int(branches[i]),
            "stability": float(measure_q[i]) if math.isfinite(measure_q[i]) else None,
        })

    # 2. The translation grid x distal-angle grid.
    integration = _core.IntegrationSettings()
    shape = tuple(len(v) for v in nodes)
    worst = np.full(shape if trans else (), np.nan)
    reachable = np.ones(shape if trans else (), dtype=bool)
    alpha = np.full((len(node_list), len(psi), n - 1), np.nan)
    meas = np.full((len(node_list), len(psi)), np.nan)
    for k, idx in enumerate(node_list):
        row = home.copy()
        for d, j in enumerate(trans):
            row[j] = nodes[d][idx[d]]
        if not robot.within_coupled_limits(row):
            reachable[idx] = False  # the robot cannot be there: not solved, counts for nothing
            tick(len(psi))
            continue
        qrows = np.ascontiguousarray(np.broadcast_to(row, (len(psi), robot.num_joints)))
        res = _core.tip_stability_batch(robot.core, integration, qrows, np.ascontiguousarray(psi))
        alpha[k] = np.remainder(res["alpha"] + math.pi, 2.0 * math.pi) - math.pi
        meas[k] = res["stability"]
        w = float(np.min(res["stability"])) if len(psi) else 1.0
        if trans:
            worst[idx] = w
        else:
            worst = np.array(w)
        tick(len(psi))
    snap_free = reachable & (np.nan_to_num(worst, nan=-1.0) > 0.0)
    box_idx = _largest_box(np.atleast_1d(snap_free), nodes, np.atleast_1d(reachable)) if trans else None
    box: Optional[dict] = None
    if not trans:
        box = {} if bool(snap_free) else None
    elif box_idx is not None:
        box = {}
    if box is not None:
        for j in range(n, robot.num_joints):
            box[names[j]] = [float(lim[j, 0]), float(lim[j, 1])]
        if box_idx is not None:
            lo, hi = box_idx
            for d, j in enumerate(trans):
                box[names[j]] = [float(nodes[d][lo[d]]), float(nodes[d][hi[d]])]
    return StabilityMap(
        robot=robot.name, joint_names=names, samples=samples,
        stable_fraction=float(np.mean(unique)) if samples else 1.0, status_counts=counts,
        unstable_examples=examples, translation_names=[names[j] for j in trans], nodes=nodes,
        snap_free=np.atleast_1d(snap_free), worst=np.atleast_1d(worst), stable_translation_box=box,
        reachable=np.atleast_1d(reachable), equilibria=int(np.sum(reachable)) * len(psi), alpha=alpha, measure=meas,
        seconds=time.perf_counter() - t0,
    )


def plot_stability_map(path, robot: Robot, smap: StabilityMap) -> None:
    """PNG: for each relative angle (tube k to tube 1) and translation joint, the
    worst stability measure of the equilibria at that angle and translation (min
    over the other translations), red below 0 (snaps), with the stable box."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = robot.num_tubes
    nt = len(smap.translation_names)
    rows, cols = max(n - 1, 1), max(nt, 1)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols + 1.2, 3.6 * rows), squeeze=False)
    # Angle bins: a third of the distal-angle points per tube, so that few bins
    # are empty where the tip map stretches.
    per_tube = round(smap.measure.shape[1] ** (1.0 / max(n - 1, 1))) if smap.measure.size else 36
    bins = int(min(72, max(12, per_tube // 3)))
    edges = np.linspace(-math.pi, math.pi, bins + 1)
    node_list = list(itertools.product(*[range(len(v)) for v in smap.nodes])) if nt else [()]
    image = None
    for k in range(n - 1):
        for d in range(cols):
            ax = axes[k][d]
            if nt == 0:
                ax.text(0.5, 0.5, "no shape-changing translation", ha="center", transform=ax.transAxes)
                continue
            values = smap.nodes[d]
            img = np.full((bins, len(values)), np.nan)
            reach = smap.reachable.ravel()  # node_list runs in the grid's C order
            for e, idx in enumerate(node_list):
                if not reach[e]:
                    continue  # outside the coupled limits: nothing solved
                col = idx[d]
                b = np.clip(np.searchsorted(edges, smap.alpha[e, :, k], side="right") - 1, 0, bins - 1)
                cur = img[:, col]
                for bb, v in zip(b, smap.measure[e]):
                    if not (cur[bb] <= v):  # NaN or larger
                        cur[bb] = v
            step = (values[1] - values[0]) if len(values) > 1 else 1e-3
            extent = [1e3 * (values[0] - step / 2), 1e3 * (values[-1] + step / 2),
                      -180.0, 180.0]
            image = ax.imshow(np.clip(img, -1.0, 1.0), origin="lower", aspect="auto", extent=extent,
                              cmap="RdBu", vmin=-1.0, vmax=1.0, interpolation="nearest")
            box = smap.stable_translation_box
            if box is not None:
                lo, hi = box[smap.translation_names[d]]
                ax.axvspan(1e3 * lo - 1e3 * step / 2, 1e3 * hi + 1e3 * step / 2, color="none",
                           ec="k", lw=1.5, ls="--", label="stable box")
            ax.set_xlabel(f"{smap.translation_names[d]} (mm)")
            if d == 0:  # one label a row (the panels of a row share the angle): in the next column's place it overlaps
                ax.set_ylabel(f"relative angle {robot.joint_names[k + 1]} - {robot.joint_names[0]} (deg)")
            if k == 0 and d == 0 and box is not None:
                ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{robot.name}: worst stability measure of the equilibria\n"
                 f"(< 0, red: snaps; stable fraction {smap.stable_fraction:.3f})", fontsize=10)
    if image is not None:
        fig.colorbar(image, ax=axes.ravel().tolist(), label="stability measure (min over s of det X)")
    from .io.atomic import atomic_savefig

    atomic_savefig(fig, path, dpi=110)  # the format from the suffix: .png, .pdf, .svg
    plt.close(fig)
