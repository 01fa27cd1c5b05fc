"""Translation coordinates of a fit: u = A (d - d0) for robots with coupled carriages.

On a robot whose coupled limits bound the differences of neighbouring carriages
(carriage spacing, distal extension: niti6, examples/my_robot/lab3.yaml), the reachable
translations are a thin slanted slab in the joints (l1, l2, ...), and the tip's kinks, where
a section boundary of one tube passes one of its neighbour, lie on diagonal
planes l_i - l_j = c. In the coordinates u = (l1, l1 - l2, l2 - l3, ...) the
coupled limits are a box and those kinks are coordinate planes, where spline
knots can go; the tip is then smooth in each piece. When moving all tubes
together pushes the assembly out of a front plate without any section boundary
passing the plate, u_1 moves the tip rigidly along z (exactly), and the model
adds it instead of fitting it (``rigid``).

Everything is computed from the robot file: the coupled-limit rows, the section
lengths and the limits; nothing is specific to one robot.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from ..robot import Robot

__all__ = ["TranslationCoordinates", "choose_coordinates"]

_TOL = 1e-9


@dataclass
class TranslationCoordinates:
    """A linear change of the free translations' offsets d to the model's inputs
    u = matrix @ (d - origin), with the fit's box and knots in u."""

    matrix: np.ndarray  #: A (nt x nt)
    origin: np.ndarray  #: d0 (nt), m
    names: list  #: label of each input, e.g. "l1 - l2"
    box: list  #: [(lo, hi)] of each input (m): the bounding box of the feasible set
    rigid: list  #: per input: moves the reduced tip rigidly along z (then fitted as a constant)
    knots: list = field(default_factory=list)  #: per input: interior kinks (coordinate planes), m
    diagonal: list = field(default_factory=list)  #: crossings inside the box that are not coordinate planes

    def to_offsets(self, u: np.ndarray) -> np.ndarray:
        """The offsets d = d0 + A^-1 u of inputs u (rows)."""
        u = np.asarray(u, dtype=float)
        return self.origin + np.linalg.solve(self.matrix, u.T).T

    def to_inputs(self, d: np.ndarray) -> np.ndarray:
        """The inputs u = A (d - d0) of offsets d (rows)."""
        return (np.asarray(d, dtype=float) - self.origin) @ self.matrix.T

    def header(self) -> dict:
        """The model file's ``translation_map`` (docs/model-format.md)."""
        return {"matrix": [[float(v) for v in row] for row in self.matrix],
                "origin": [float(v) for v in self.origin],
                "rigid": [bool(r) for r in self.rigid], "inputs": list(self.names)}


def _breaks(robot: Robot, tube: int) -> list[float]:
    s, out = 0.0, [0.0]
    for sec in robot.spec.canonical["tubes"][tube]["sections"]:
        s += sec["length"]
        out.append(s)
    return out


def _range(w: np.ndarray, c: float, box) -> tuple[float, float]:
    """Range of w . u + c over the box."""
    lo = c + sum(min(wk * a, wk * b) for wk, (a, b) in zip(w, box))
    hi = c + sum(max(wk * a, wk * b) for wk, (a, b) in zip(w, box))
    return lo, hi


def choose_coordinates(robot: Robot) -> Optional[TranslationCoordinates]:
    """The coordinates aligned with the robot's coupled limits, or None when it has
    none that bound differences of neighbouring free translations (then the fit
    uses the offsets themselves, as before)."""
    a, b = robot.coupled_constraints  # a q >= b
    if not b.size:
        return None
    n = robot.num_tubes
    free = list(robot.core.free_translations)
    nt = len(free)
    if nt < 2:
        return None
    canonical = robot.spec.canonical["joints"]["translations"]
    base = robot.core.base_translation
    if base >= 0 and not all(canonical[j].get("relative_to_tube1", False) for j in free):
        return None  # offsets d = l_j - l_1: the coupled rows are not on d alone
    cols = [n + j for j in free]
    # Bounds of d_k - d_{k+1} given by the coupled rows c (q_a - q_b) >= bound.
    diff_lo = [-np.inf] * nt
    diff_hi = [np.inf] * nt
    lim = robot.joint_limits
    dlim = [list(map(float, lim[c])) for c in cols]
    for row, bound in zip(a, b):
        nz = [int(i) for i in np.flatnonzero(np.abs(row) > 0)]
        if len(nz) == 1 and nz[0] in cols:
            # A limit on one offset (its neighbour is fixed to the base): it narrows that offset's range.
            k, c = cols.index(nz[0]), row[nz[0]]
            if c > 0:
                dlim[k][0] = max(dlim[k][0], bound / c)
            else:
                dlim[k][1] = min(dlim[k][1], bound / c)
            continue
        if len(nz) != 2 or any(i not in cols for i in nz) or abs(row[nz[0]] + row[nz[1]]) > 1e-12:
            continue
        ka, kb = cols.index(nz[0]), cols.index(nz[1])
        if abs(ka - kb) != 1:
            continue
        k = min(ka, kb)  # the row bounds c' (d_k - d_{k+1}) with c' = row[col k]
        c = row[cols[k]]
        if c > 0:
            diff_lo[k + 1] = max(diff_lo[k + 1], bound / c)
        else:
            diff_hi[k + 1] = min(diff_hi[k + 1], bound / c)
    if all(np.isinf(diff_lo[k]) and np.isinf(diff_hi[k]) for k in range(1, nt)):
        return None
    names = [robot.joint_names[c] for c in cols]
    matrix = np.zeros((nt, nt))
    matrix[0, 0] = 1.0
    labels = [names[0]]
    dlim = [(float(round(lo, 12)), float(round(hi, 12))) for lo, hi in dlim]
    box = [dlim[0]]
    for k in range(1, nt):
        if np.isinf(diff_lo[k]) and np.isinf(diff_hi[k]):
            matrix[k, k] = 1.0
            labels.append(names[k])
            box.append(dlim[k])
            continue
        matrix[k, k - 1], matrix[k, k] = 1.0, -1.0
        labels.append(f"{names[k - 1]} - {names[k]}")
        lo = max(diff_lo[k], dlim[k - 1][0] - dlim[k][1])
        hi = min(diff_hi[k], dlim[k - 1][1] - dlim[k][0])
        box.append((float(round(lo, 12)), float(round(hi, 12))))
    coords = TranslationCoordinates(matrix, np.zeros(nt), labels, box, [False] * nt)
    _crossings(robot, coords)
    return coords


def _crossings(robot: Robot, coords: TranslationCoordinates) -> None:
    """Fills knots, rigid and diagonal: where a break (section boundary, tube end) of
    one tube meets one of another, or the plane s = 0 where bending starts, inside
    the box and at s >= 0 (behind it every tube is straight)."""
    n = robot.num_tubes
    nt = len(coords.names)
    inv = np.linalg.inv(coords.matrix)
    translations = robot.spec.canonical["joints"]["translations"]
    # Each tube's proximal end: s = c + g . u (0 for a tube no free translation moves).
    g = np.zeros((n, nt))
    c = np.zeros(n)
    for k, j in enumerate(robot.core.free_translations):
        for t in translations[j]["tubes"]:
            g[t - 1] = inv[k]
            c[t - 1] = coords.origin[k]
    items = [(None, 0.0)]  # (tube or None for the plane s = 0, break)
    for i in range(n):
        items += [(i, brk) for brk in _breaks(robot, i)]
    knots = [set() for _ in range(nt)]
    touches_plate = [False] * nt
    diagonal = []
    box = coords.box
    for x in range(len(items)):
        for y in range(x + 1, len(items)):
            (ti, bi), (tj, bj) = items[x], items[y]
            if ti == tj:
                continue
            gi = g[ti] if ti is not None else np.zeros(nt)
            gj = g[tj] if tj is not None else np.zeros(nt)
            ci = (c[ti] if ti is not None else 0.0) + bi
            cj = (c[tj] if tj is not None else 0.0) + bj
            w, off = gi - gj, ci - cj  # the crossing: w . u + off = 0
            if np.all(np.abs(w) < 1e-12):
                continue
            lo, hi = _range(w, off, box)
            if not (lo < -_TOL and hi > _TOL):
                continue  # not inside the box (at most on its faces)
            # Where along s: behind s = 0 every tube is straight, nothing kinks.
            pos = gi if ti is not None else gj
            pos_c = ci if ti is not None else cj
            if _range(pos, pos_c, box)[1] < -_TOL:
                continue
            nz = np.flatnonzero(np.abs(w) > 1e-12)
            if ti is None or tj is None:
                for k in nz:
                    touches_plate[k] = True
            if len(nz) == 1:
                k = int(nz[0])
                knots[k].add(float(round(-off / w[k], 12)))
            else:
                who = ["s = 0" if t is None else f"tube {t + 1} at {bb * 1e3:g} mm" for t, bb in ((ti, bi), (tj, bj))]
                diagonal.append(f"{who[0]} meets {who[1]} along " +
                                " + ".join(f"{w[k]:g} {coords.names[k]}" for k in nz))
    plate = bool(robot.spec.canonical.get("front_plate", False))
    for k in range(nt):
        moves_all = np.all(np.abs(g[:, k] - 1.0) < 1e-12)
        coords.rigid[k] = bool(plate and moves_all and not touches_plate[k] and not knots[k])
    coords.knots = [sorted(s) if not coords.rigid[k] else [] for k, s in enumerate(knots)]
    coords.diagonal = diagonal


def linear_error(robot: Robot, coords: TranslationCoordinates, k: int, step: float, lines: int = 48,
                 seed: int = 2010) -> tuple[float, float]:
    """Max error (mm, deg) of linear interpolation along input k with nodes ``step`` apart
    (knots among them), probed on the exact FK: on ``lines`` random lines along u_k (random
    rotations, the other inputs random in the box), the tip at each interval's midpoint
    against the mean of its ends. Decides whether input k can take the cheaper linear basis."""
    from .grid import piece_nodes, unique_nodes

    rng = np.random.default_rng(seed)
    n = robot.num_tubes
    lo, hi = coords.box[k]
    nodes = unique_nodes(piece_nodes(lo, hi, coords.knots[k], step, 1))
    mids = 0.5 * (nodes[1:] + nodes[:-1])
    free = list(robot.core.free_translations)
    canonical = robot.spec.canonical["joints"]["translations"]
    base = robot.core.base_translation
    lim = robot.joint_limits
    rows = []
    for _ in range(lines):
        q0 = np.zeros(robot.num_joints)
        q0[:n] = rng.uniform(-np.pi, np.pi, n)
        if base >= 0:
            q0[n + base] = 0.5 * (lim[n + base, 0] + lim[n + base, 1])
        u0 = np.array([rng.uniform(a, b) for a, b in coords.box])
        for x in np.concatenate([nodes, mids]):
            u = u0.copy()
            u[k] = x
            d = coords.to_offsets(u[None, :])[0]
            q = q0.copy()
            for v, j in zip(d, free):
                relative = canonical[j].get("relative_to_tube1", False) or base < 0
                q[n + j] = v if relative else q0[n + base] + v
            rows.append(q)
    fk = robot.fk_batch(np.array(rows), check_limits=False)
    m = len(nodes)
    p = fk.position.reshape(lines, -1, 3)
    t = fk.tangent.reshape(lines, -1, 3)
    pm = 0.5 * (p[:, : m - 1] + p[:, 1:m])
    tm = 0.5 * (t[:, : m - 1] + t[:, 1:m])
    tm /= np.linalg.norm(tm, axis=2, keepdims=True)
    ep = np.linalg.norm(pm - p[:, m:], axis=2).max() * 1e3
    cross = np.linalg.norm(np.cross(tm, t[:, m:]), axis=2)
    ea = np.degrees(np.arctan2(cross, np.sum(tm * t[:, m:], axis=2))).max()
    if not fk.converged.all():
        return np.inf, np.inf
    return float(ep), float(ea)
