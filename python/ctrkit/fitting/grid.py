"""The fit's data: translation knots and nodes, the angle grid, and the tip
initial-value solves over it, one translation slice at a time."""

from __future__ import annotations

import itertools
import math
import time
from typing import Callable, Optional, Sequence

import numpy as np

from .. import _core
from ..robot import Robot
from .options import FitOptions

__all__ = ["TipData", "angle_grid", "piece_nodes", "translation_knots", "translation_nodes", "unique_nodes"]


def translation_knots(robot: Robot, k: int, box=None) -> list[float]:
    """Interior kinks of free translation k: where a break of a tube it moves meets
    a break of a tube it does not move (the other free translations at zero offset
    from the group that holds tube 1: their crossings run diagonally and get no knot),
    inside ``box`` (lo, hi) if given, else inside the joint limits."""
    c = robot.spec.canonical
    n = robot.num_tubes
    joint = robot.core.free_translations[k]
    moved = {t - 1 for t in c["joints"]["translations"][joint]["tubes"]}
    others_free = set()
    for j in robot.core.free_translations:
        if j != joint:
            others_free |= {t - 1 for t in c["joints"]["translations"][j]["tubes"]}
    lo, hi = box if box is not None else robot.joint_limits[n + joint]

    def breaks(i):
        s, out = 0.0, [0.0]
        for sec in c["tubes"][i]["sections"]:
            s += sec["length"]
            out.append(s)
        return out

    fixed = [0.0]  # s = 0: where bending starts
    for i in range(n):
        if i not in moved and i not in others_free:
            fixed += breaks(i)  # these tubes sit at d = 0 in the reduced model
    knots = set()
    for i in moved:
        for b in breaks(i):
            for f in fixed:
                d = f - b
                if lo + 1e-9 < d < hi - 1e-9:
                    knots.add(round(d, 12))
    return sorted(knots)


def translation_nodes(lo: float, hi: float, knots: Sequence[float], count: int) -> list[list[float]]:
    """``count`` nodes over [lo, hi], uniform within each piece between knots, with the
    knots as nodes; returned as pieces (lists sharing their boundary node)."""
    edges = [lo, *knots, hi]
    intervals = max(count - 1, len(edges) - 1)
    span = hi - lo
    counts = [max(1, round(intervals * (b - a) / span)) for a, b in zip(edges[:-1], edges[1:])]
    while sum(counts) > intervals:
        counts[int(np.argmax(counts))] -= 1
    while sum(counts) < intervals:
        counts[int(np.argmin(counts))] += 1
    return [list(np.linspace(a, b, c + 1)) for (a, b), c in zip(zip(edges[:-1], edges[1:]), counts)]


def piece_nodes(lo: float, hi: float, knots: Sequence[float], step: float, min_intervals: int) -> list[list[float]]:
    """Nodes over [lo, hi] in pieces between knots, each piece uniform with spacing at most
    ``step`` and at least ``min_intervals`` intervals (a short piece next to a knot still gets
    a cubic: its not-a-knot spline needs 4 nodes)."""
    edges = [lo, *knots, hi]
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        m = max(min_intervals, int(math.ceil((b - a) / step - 1e-9)))
        out.append(list(np.linspace(a, b, m + 1)))
    return out


def unique_nodes(pieces: list[list[float]]) -> np.ndarray:
    """The nodes of spline pieces, each shared boundary node once."""
    nodes = [pieces[0][0]]
    for p in pieces:
        nodes += p[1:]
    return np.array(nodes)


def angle_grid(n_angles: int, points: int, midpoints: bool) -> np.ndarray:
    """A uniform grid over a full turn in each of n_angles angles (or its midpoints)."""
    step = 2 * math.pi / points
    axis = -math.pi + step * np.arange(points) + (0.5 * step if midpoints else 0.0)
    if n_angles == 0:
        return np.zeros((1, 0))
    mesh = np.meshgrid(*([axis] * n_angles), indexing="ij")
    return np.column_stack([m.ravel() for m in mesh])


class TipData:
    """Tip IVP data, one slice (a combination of translation values) at a time."""

    def __init__(self, robot: Robot, grid: int, translation_values: list[np.ndarray], midpoints: bool,
                 options: FitOptions, keep: bool, subset: Optional[int] = None, seed: int = 0,
                 offsets: Optional[Callable[[np.ndarray], np.ndarray]] = None):
        self.robot = robot
        #: the offsets d of the model's translation inputs u (None: u = d)
        self.offsets = offsets
        self.psi = angle_grid(robot.num_tubes - 1, grid, midpoints)
        self.values = translation_values
        self.options = options
        self.combos = list(itertools.product(*[range(len(v)) for v in translation_values]))
        if subset is not None and subset < len(self.combos):  # a uniform random subset of the slices
            pick = np.sort(np.random.default_rng(seed).choice(len(self.combos), subset, replace=False))
            self.combos = [self.combos[i] for i in pick]
        self.keep = keep
        self._cache: dict = {}
        self.min_det = math.inf
        self.min_det_at = None
        #: slice index -> its smallest det(d alpha/d psi) (the fold check's map of the grid)
        self.slice_min_det: dict = {}
        self.solve_seconds = 0.0

    def __len__(self):
        return len(self.combos)

    def get(self, index: int):
        """(translation inputs u, alpha, tip) of slice `index` (solved on first use)."""
        if index in self._cache:
            return self._cache[index]
        combo = self.combos[index]
        u = np.array([self.values[t][i] for t, i in enumerate(combo)], dtype=float)
        d = self.offsets(u[None, :])[0] if self.offsets is not None else u
        tr = np.tile(d, (len(self.psi), 1))
        t0 = time.perf_counter()
        out = _core.tip_ivp_grid(self.robot.core, self.options.integration or _core.IntegrationSettings(),
                                 self.psi, tr.reshape(len(self.psi), -1), self.options.threads, True)
        self.solve_seconds += time.perf_counter() - t0
        k = int(np.argmin(out["det"]))
        self.slice_min_det[index] = float(out["det"][k])
        if out["det"][k] < self.min_det:
            self.min_det = float(out["det"][k])
            self.min_det_at = (self.psi[k].tolist(), d.tolist())
        item = (u, out["alpha"], out["tip"])
        if self.keep:
            self._cache[index] = item
        return item
