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
They are not solved: they count neither as snap-free nor as snapping, and
``worst_stability`` is the minimum over reachable nodes. Two boxes then answer
two questions:

- ``stable_translation_box``: a box the operator can command freely, every
  point of it inside the coupled limits (all its nodes reachable: the coupled
  limits are linear, so its corners suffice) and every node snap-free;
- ``stable_translation_bounds``: the largest box whose *reachable* nodes are all
  snap-free, shrunk to them. With the coupled limits it describes more of the
  stable joint space than any box inside them, which is why the real-time
  model's fit (``ctrkit fit --translations stable``) takes it as its domain.

The map (:func:`snap_share_grid`, :func:`plot_stability_map`) is drawn from the
same random joint vectors as ``stable_fraction``: each cell the share of those
with that relative angle and translation that can snap, so the cells, weighted
by their samples, average to ``1 - stable_fraction`` exactly.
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

__all__ = ["StabilityMap", "stability_map", "snap_share_grid", "stability_figure", "plot_stability_map"]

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
    #: name -> [lo, hi] m (all translations): inside the coupled limits, every node snap-free; None if none
    stable_translation_box: Optional[dict]
    #: name -> [lo, hi] m: the largest box whose reachable nodes are snap-free (the fit's domain
    #: with the coupled limits); the same as the box without coupled limits; None if none
    stable_translation_bounds: Optional[dict]
    reachable: np.ndarray  #: bool grid over the nodes: inside the coupled limits
    equilibria: int  #: tip passes of the grid (distal angles x reachable nodes)
    alpha: np.ndarray  #: (nodes, P, n-1) input angles of the grid equilibria, wrapped to [-pi, pi)
    measure: np.ndarray  #: (nodes, P) their stability measure
    seconds: float  #: wall time
    sample_joints: Optional[np.ndarray] = None  #: (samples, num_joints) the random joint vectors
    sample_status: Optional[np.ndarray] = None  #: (samples,) their FK status (str)

    def to_json(self) -> dict:
        """JSON-ready summary: stable_fraction, unstable_examples, stable_translation_box and counts."""
        return {
            "robot": self.robot,
            "samples": self.samples,
            "stable_fraction": float(self.stable_fraction),
            "status_counts": {k: int(v) for k, v in self.status_counts.items()},
            "unstable_examples": self.unstable_examples,
            "stable_translation_box": self.stable_translation_box,
            "stable_translation_bounds": self.stable_translation_bounds,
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

    def as_box(index_box):
        """name -> [lo, hi] m for every translation (tube 1's rigid one: its limits), or None."""
        if (trans and index_box is None) or (not trans and not bool(snap_free)):
            return None
        out = {names[j]: [float(lim[j, 0]), float(lim[j, 1])] for j in range(n, robot.num_joints)}
        if index_box is not None:
            lo, hi = index_box
            for d, j in enumerate(trans):
                out[names[j]] = [float(nodes[d][lo[d]]), float(nodes[d][hi[d]])]
        return out

    # Every node of the box snap-free (so reachable): the box lies inside the coupled limits.
    box = as_box(_largest_box(np.atleast_1d(snap_free), nodes) if trans else None)
    bounds = as_box(_largest_box(np.atleast_1d(snap_free), nodes, np.atleast_1d(reachable))
                    if trans else None)
    return StabilityMap(
        robot=robot.name, joint_names=names, samples=samples,
        stable_fraction=float(np.mean(unique)) if samples else 1.0, status_counts=counts,
        unstable_examples=examples, translation_names=[names[j] for j in trans], nodes=nodes,
        snap_free=np.atleast_1d(snap_free), worst=np.atleast_1d(worst), stable_translation_box=box,
        stable_translation_bounds=bounds,
        reachable=np.atleast_1d(reachable), equilibria=int(np.sum(reachable)) * len(psi), alpha=alpha, measure=meas,
        seconds=time.perf_counter() - t0, sample_joints=q, sample_status=status.astype(str),
    )


def map_bins(samples: int) -> int:
    """Bins per axis of the map: about 20 samples a cell on average, 6 to 36."""
    return int(min(36, max(6, round(math.sqrt(samples / 20.0)))))


def _axis_label(robot: Robot, name: str) -> str:
    """The label of a map axis: a rotation is relative to tube 1's, in degrees."""
    j = robot.joint_names.index(name)
    return f"{name} - {robot.joint_names[0]} (deg)" if j < robot.num_tubes else f"{name} (mm)"


def _map_axis(robot: Robot, smap: StabilityMap, name: str, bins: int) -> tuple[np.ndarray, np.ndarray]:
    """Values of the samples along one map axis and its bin edges."""
    if smap.sample_joints is None:
        raise InputError("the stability map carries no joint samples to draw")
    names = robot.joint_names
    if name not in names:
        raise InputError(f"{name!r} is not a joint of {robot.name} (joints: {', '.join(names)})")
    j = names.index(name)
    q = smap.sample_joints
    if j < robot.num_tubes:
        if j == 0:
            raise InputError(f"{name!r}: the map's angles are relative to tube 1's; name another rotation")
        rel = np.remainder(q[:, j] - q[:, 0] + math.pi, 2.0 * math.pi) - math.pi
        return rel, np.linspace(-math.pi, math.pi, bins + 1)
    lo, hi = map(float, robot.joint_limits[j])
    edges = np.linspace(lo, hi, bins + 1) if hi > lo else np.array([lo - 5e-4, lo + 5e-4])
    return q[:, j], edges


def snap_share_grid(robot: Robot, smap: StabilityMap, x: str, y: str,
                    bins: Optional[int] = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One panel of the map, from the random joint vectors of ``smap``.

    ``x``, ``y``: joint names; a translation is its value, a rotation theta_k
    (k > 1) the relative angle theta_k - theta_1 wrapped to [-pi, pi) (its bins
    symmetric about 0). Returns (share, count, x_edges, y_edges), radians or
    metres: ``share[i, j]`` is the fraction of the samples in the cell whose
    status is not ``stable`` (they can snap, or have no equilibrium), NaN where
    the cell holds none; ``count[i, j]`` the samples in it.
    """
    bins = bins or map_bins(smap.samples)
    xv, x_edges = _map_axis(robot, smap, x, bins)
    yv, y_edges = _map_axis(robot, smap, y, bins)
    snaps = np.asarray(smap.sample_status) != "stable"
    count, _, _ = np.histogram2d(xv, yv, bins=[x_edges, y_edges])
    bad, _, _ = np.histogram2d(xv[snaps], yv[snaps], bins=[x_edges, y_edges])
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(count > 0, bad / count, np.nan)
    return share, count.astype(int), x_edges, y_edges


def plot_stability_map(path, robot: Robot, smap: StabilityMap) -> None:
    """Writes :func:`stability_figure` to ``path`` (.png, .pdf or .svg from the suffix)."""
    import matplotlib.pyplot as plt

    from .io.atomic import atomic_savefig

    fig = stability_figure(robot, smap)
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)


def stability_figure(robot: Robot, smap: StabilityMap):
    """The map as a matplotlib figure, each panel the
    share of the random joint vectors there that can snap (:func:`snap_share_grid`:
    white none, red all, grey where no sample fell, e.g. outside the coupled
    limits): a row per relative angle (tube k to tube 1) against each translation,
    and a last row of translation pairs over all rotations, where the stable box
    is exact (dashed; the bounds the fit takes, dotted)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = robot.num_tubes
    tnames = smap.translation_names
    angles = robot.joint_names[1:n]
    pairs = list(itertools.combinations(tnames, 2))[:max(len(tnames), 1)]
    rows, cols = len(angles) + (1 if pairs else 0), max(len(tnames), 1)
    if rows == 0:
        rows = 1
    fig, axes = plt.subplots(rows, cols, figsize=(max(4.4 * cols + 1.4, 6.4), 3.3 * rows + 0.4), squeeze=False,
                             layout="constrained")
    cmap = plt.get_cmap("Reds").with_extremes(bad="0.75")  # grey: no sample, apart from white (none snaps)
    coupled = robot.coupled_constraints[1].size > 0
    boxes = [(smap.stable_translation_box, "--", "stable box" + (" (inside the coupled limits)" if coupled else ""))]
    if smap.stable_translation_bounds != smap.stable_translation_box:
        boxes.append((smap.stable_translation_bounds, ":", "stable bounds (the fit's, with the coupled limits)"))
    image = None

    def panel(ax, x, y):
        share, _, xe, ye = snap_share_grid(robot, smap, x, y)
        scale = [1e3 if name in tnames else 180.0 / math.pi for name in (x, y)]
        im = ax.pcolormesh(scale[0] * xe, scale[1] * ye, np.ma.masked_invalid(share).T,
                           cmap=cmap, vmin=0.0, vmax=1.0, shading="flat")
        for box, style, label in boxes:
            if box is None:
                continue
            if y in tnames:  # both translations: the box itself
                (x0, x1), (y0, y1) = box[x], box[y]
                ax.add_patch(plt.Rectangle((1e3 * x0, 1e3 * y0), 1e3 * (x1 - x0), 1e3 * (y1 - y0),
                                           fill=False, ec="k", lw=1.5, ls=style, label=label))
            else:
                lo, hi = box[x]
                ax.axvspan(1e3 * lo, 1e3 * hi, color="none", ec="k", lw=1.5, ls=style, label=label)
        ax.set_xlabel(_axis_label(robot, x))
        ax.set_ylabel(_axis_label(robot, y))
        if y not in tnames:
            ax.set_yticks(np.arange(-180, 181, 90))
        return im

    for k, angle in enumerate(angles):
        for d in range(cols):
            if not tnames:
                axes[k][d].text(0.5, 0.5, "no shape-changing translation", ha="center",
                                transform=axes[k][d].transAxes)
                continue
            image = panel(axes[k][d], tnames[d], angle)
            if not pairs and k == 0 and d == 0 and any(b is not None for b, _, _ in boxes):
                axes[k][d].legend(loc="upper right", fontsize=7, framealpha=0.9)
    for d in range(cols):
        if not pairs:
            break
        ax = axes[rows - 1][d]
        if d >= len(pairs):
            ax.set_axis_off()
            continue
        image = panel(ax, *pairs[d])
        if d == 0 and any(b is not None for b, _, _ in boxes):
            ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    if n < 2:
        axes[0][0].text(0.5, 0.5, "one tube: nothing snaps", ha="center", transform=axes[0][0].transAxes)
    fig.suptitle(f"{robot.name}: share of {smap.samples} random joint vectors that can snap\n"
                 f"(1 - stable fraction = {1.0 - smap.stable_fraction:.3f}; grey: no sample there)", fontsize=10)
    if image is not None:
        fig.colorbar(image, ax=axes.ravel().tolist(), label="share that can snap")
    return fig
