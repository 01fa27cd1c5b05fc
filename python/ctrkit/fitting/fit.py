"""The fit: data, fold check, least squares, validation (see fitting/__init__.py)."""

from __future__ import annotations

import dataclasses
import itertools
import math
import resource
import time
from typing import Callable, Optional

import numpy as np

from ..errors import FitError
from ..model import Model, make_model
from ..robot import Robot
from .basis import angle_design, node_operator, tip_basis
from .coordinates import choose_coordinates, linear_error
from .grid import TipData, piece_nodes, translation_knots, translation_nodes, unique_nodes
from .options import MAX_TIP_SOLVES, STABLE_DET, FitOptions, FitResult, default_options
from .search import search_orders
from .solve import format_errors, lstsq, solve_triangular_or_lstsq, tip_errors

__all__ = ["fit_model", "fold_message", "translation_box"]

#: Tip data kept in memory for the order search and the fit (bytes); beyond it the
#: slices are solved again when needed, so a fit stays well within 2 GB.
KEEP_BYTES = 6e8
#: Most translation slices of the midpoint validation set (a uniform subset beyond).
MAX_MIDPOINT_SLICES = 400


def translation_box(robot: Robot, options: FitOptions) -> list[tuple[float, float]]:
    """The fitted range [lo, hi] of each free translation: the joint limits, or
    ``options.translation_box`` (e.g. the stable sub-box) where given, which must lie inside them."""
    n = robot.num_tubes
    lim = robot.joint_limits
    ranges = [tuple(map(float, lim[n + j])) for j in robot.core.free_translations]
    if options.translation_box is None:
        return ranges
    box = [tuple(map(float, b)) for b in options.translation_box]
    if len(box) != len(ranges):
        raise FitError(f"the translation box gives {len(box)} ranges, the robot has {len(ranges)} free translations")
    out = []
    for (lo, hi), (blo, bhi), j in zip(ranges, box, robot.core.free_translations):
        name = robot.joint_names[n + j]
        if not (math.isfinite(blo) and math.isfinite(bhi) and blo < bhi):
            raise FitError(f"translation box of {name}: [{blo}, {bhi}] m is not an interval")
        if blo < lo - 1e-12 or bhi > hi + 1e-12:
            raise FitError(f"translation box of {name}: [{blo}, {bhi}] m leaves its limits [{lo}, {hi}] m")
        out.append((max(lo, blo), min(hi, bhi)))
    return out


class Fitter:
    """The data of one fit (grid, translation bases) and the fits and validations on it."""
    def __init__(self, robot: Robot, options: FitOptions, progress: Optional[Callable[[str, float], None]]):
        self.robot = robot
        self.options = options
        self.progress = progress or (lambda what, frac: None)
        n = robot.num_tubes
        self.na = n - 1
        self.nt = robot.core.num_free_translations
        if options.grid < 4:
            raise FitError(f"grid must have at least 4 points per dimension, got {options.grid}")
        if options.translation_coordinates not in ("auto", "joints"):
            raise FitError("translation coordinates must be 'auto' or 'joints', got "
                           f"{options.translation_coordinates!r}")
        # On a robot with coupled carriages, the inputs u = A (d - d0) over the coupled limits.
        self.coords = None
        if options.translation_coordinates == "auto" and options.translation_box is None:
            self.coords = choose_coordinates(robot)
        if self.coords is not None:
            self.ranges = list(self.coords.box)
            names = list(self.coords.names)
        else:
            self.ranges = translation_box(robot, options)
            names = [robot.joint_names[n + j] for j in robot.core.free_translations]
        if options.input_box is not None:
            if len(options.input_box) != len(self.ranges):
                raise FitError(f"the input box gives {len(options.input_box)} ranges, the model has "
                               f"{len(self.ranges)} translation inputs ({', '.join(names)})")
            self.ranges = [(max(lo, float(b[0])), min(hi, float(b[1])))
                           for (lo, hi), b in zip(self.ranges, options.input_box)]
        for (lo, hi), name in zip(self.ranges, names):
            if not hi > lo:
                raise FitError(f"translation {name} has an empty range [{lo}, {hi}]")
        basis = options.translation_basis
        if basis == "auto":
            aligned = self.coords is not None and not self.coords.diagonal
            basis = "spline" if self.nt <= 1 or aligned else "linear"
        if basis not in ("spline", "linear", "fourier"):
            raise FitError(f"translation basis must be 'auto', 'spline', 'linear' or 'fourier', got {basis!r}")
        self.basis = basis
        if options.translation_step is not None and not options.translation_step > 0:
            raise FitError(f"translation step must be > 0 m, got {options.translation_step}")
        self.bases = []
        node_values = []
        mid_values = []
        self.linear_probe = []
        input_bases = options.input_bases
        if self.coords is not None and input_bases is None and options.translation_basis == "auto":
            input_bases = self._choose_input_bases(options, names)
        self.input_bases = input_bases
        #: the box that folded when the domain is its stable part (fit_model)
        self.folded_box = None
        for k, (lo, hi) in enumerate(self.ranges):
            name = names[k]
            if self.coords is not None and self.coords.rigid[k]:
                # The tip moves rigidly along z with this input: a constant basis, one node;
                # the model adds the input to z (translation_map.rigid).
                self.bases.append({"joint": name, "basis": "fourier", "order": 0, "wavelength": float(2.0 * (hi - lo)),
                                   "origin": float(lo)})
                node_values.append(np.array([0.5 * (lo + hi)]))
                mid_values.append(np.array([0.5 * (lo + hi)]))
                continue
            override = None
            if self.coords is not None and input_bases is not None:
                if len(input_bases) != self.nt:
                    raise FitError(f"input_bases gives {len(input_bases)} entries, the model has {self.nt} "
                                   f"translation inputs ({', '.join(names)})")
                override = input_bases[k]
            if self.coords is not None and (override is not None or basis in ("spline", "linear")):
                kind = basis
                step = options.translation_step or (hi - lo) / max(options.grid - 1, 1)
                if override is not None:
                    kind, step = override[0], float(override[1])
                    if kind not in ("spline", "linear") or not step > 0:
                        raise FitError(f"input_bases for {name}: give ('spline' or 'linear', node spacing > 0 m), "
                                       f"got {tuple(override)!r}")
                inner = [x for x in self.coords.knots[k] if lo + 1e-9 < x < hi - 1e-9]  # a narrowed box has fewer
                pieces = piece_nodes(lo, hi, inner, step, 4 if kind == "spline" else 1)
                self.bases.append({"joint": name, "basis": kind, "pieces": [list(map(float, p)) for p in pieces]})
                nodes = unique_nodes(pieces)
            elif basis in ("spline", "linear"):
                count = options.grid
                if options.translation_step is not None:
                    count = max(2 if basis == "linear" else 4, int(math.ceil((hi - lo) / options.translation_step - 1e-9)) + 1)
                pieces = translation_nodes(lo, hi, translation_knots(robot, k, (lo, hi)), count)
                self.bases.append({"joint": name, "basis": basis, "pieces": [list(map(float, p)) for p in pieces]})
                nodes = unique_nodes(pieces)
            else:
                orders = options.translation_orders or [2] * self.nt
                lams = options.wavelengths or [2.0 * (hi - lo)] * self.nt
                if len(orders) != self.nt or len(lams) != self.nt:
                    raise FitError(f"give {self.nt} translation orders and wavelengths")
                if not lams[k] > 0:
                    raise FitError(f"wavelength must be > 0, got {lams[k]}")
                self.bases.append({"joint": name, "basis": "fourier", "order": int(orders[k]),
                                   "wavelength": float(lams[k]), "origin": float(lo)})
                nodes = np.linspace(lo, hi, options.grid)
            node_values.append(nodes)
            mid_values.append(0.5 * (nodes[1:] + nodes[:-1]))
        per_slice = options.grid ** self.na
        slices = int(np.prod([len(v) for v in node_values])) if node_values else 1
        keep = per_slice * slices * (self.na + 7) * 8 < KEEP_BYTES  # keep the data for the order search
        offsets = self.coords.to_offsets if self.coords is not None else None
        self.data = TipData(robot, options.grid, node_values, False, options, keep, offsets=offsets)
        mid_slices = int(np.prod([len(v) for v in mid_values])) if mid_values else 1
        self.mid = TipData(robot, options.grid, mid_values, True, options, False,
                           subset=MAX_MIDPOINT_SLICES if mid_slices > MAX_MIDPOINT_SLICES else None,
                           seed=options.seed, offsets=offsets)
        # Angle midpoints at the translation nodes: the order search checks each
        # slice's angle fit on them, without the translation interpolation.
        self.same_nodes = TipData(robot, options.grid, node_values, True, options, keep, offsets=offsets)
        self.total_points = per_slice * slices
        self.slices = slices
        solves = per_slice * (slices + min(slices, 16) + min(mid_slices, MAX_MIDPOINT_SLICES))
        if solves > MAX_TIP_SOLVES:
            raise FitError(f"the grid needs {solves:.3g} tip solves ({options.grid} points per angle over {self.na} "
                           f"angles, {slices} translation slices), more than the {MAX_TIP_SOLVES:.0e} allowed: "
                           "lower --grid or raise --translation-step")
        self.domain = [{"joint": b["joint"], "lower": float(lo), "upper": float(hi)}
                       for b, (lo, hi) in zip(self.bases, self.ranges)]


    #: In the aligned coordinates, an input takes the linear basis (2 blocks an evaluation
    #: instead of a spline's 4) with nodes LINEAR_STEP_FRACTION x the spline's spacing apart
    #: when linear interpolation there stays within LINEAR_ERROR_FRACTION of the targets' maxima
    #: on the exact FK (coordinates.linear_error); otherwise the spline.
    LINEAR_STEP_FRACTION = 0.4
    LINEAR_ERROR_FRACTION = 0.25

    def _choose_input_bases(self, options, names):
        step = options.translation_step
        out = []
        for k, (lo, hi) in enumerate(self.ranges):
            if self.coords.rigid[k]:
                out.append(None)
                continue
            h = self.LINEAR_STEP_FRACTION * (step or (hi - lo) / max(options.grid - 1, 1))
            self.progress("translation bases on the exact model", k / len(self.ranges))
            ep, ea = linear_error(self.robot, self.coords, k, h, seed=options.seed)
            ok = (ep <= self.LINEAR_ERROR_FRACTION * options.targets.position_max_mm
                  and ea <= self.LINEAR_ERROR_FRACTION * options.targets.angle_max_deg)
            self.linear_probe.append({"input": names[k], "step": h, "position_max_mm": ep, "angle_max_deg": ea,
                                      "linear": bool(ok)})
            out.append(("linear", h) if ok else None)
        return out

    def inputs_of(self, q: np.ndarray) -> np.ndarray:
        """(N, translation inputs): the fit's translation inputs u of joints q (the offsets d
        of the free translations, eq. 6, through the aligned coordinates when chosen)."""
        n = self.robot.num_tubes
        base = self.robot.core.base_translation
        canonical = self.robot.spec.canonical["joints"]["translations"]
        d = np.column_stack([q[:, n + j] if canonical[j].get("relative_to_tube1", False) or base < 0
                             else q[:, n + j] - q[:, n + base] for j in self.robot.core.free_translations])
        return self.coords.to_inputs(d) if self.coords is not None else d

    def _basis_part(self, u, tip):
        """The tip data the basis fits: without the rigid inputs' shift along z (the model adds it)."""
        if self.coords is None or not any(self.coords.rigid):
            return tip
        out = np.array(tip, dtype=float)
        out[:, 2] -= sum(float(u[k]) for k, r in enumerate(self.coords.rigid) if r)
        return out

    # Interpolatory bases (spline, linear): one QR per slice (translation node), then
    # the blocks from the node values along each translation (C++ node operators).
    def _fit_interpolatory(self, orders):
        size = int(np.prod([2 * q + 1 for q in orders]))
        shape = [len(v) for v in self.data.values]
        values = np.zeros((*shape, size, 6))
        for s in range(len(self.data)):
            u, alpha, tip = self.data.get(s)
            values[self.data.combos[s]] = lstsq(angle_design(alpha, orders), self._basis_part(u, tip))[0]
            self.progress("fit", (s + 1) / len(self.data))
        coef = values
        for t, b in enumerate(self.bases):
            if b["basis"] == "fourier" and b["order"] == 0:
                continue  # a constant (rigid input): its one block is the value at its one node
            e = node_operator(b)
            if e.shape[0] == e.shape[1] and np.array_equal(e, np.eye(e.shape[0])):
                continue  # linear: the blocks are the node values
            coef = np.moveaxis(np.tensordot(e, coef, axes=([1], [t])), 0, t)
        return coef.reshape(-1, size, 6)

    # Fourier translation basis: tall-skinny QR over the slices, on the C++ design rows.
    # The triangle is that of [design | tip], so its last columns carry Q^T tip and Q is
    # never formed.
    def _fit_fourier(self, orders):
        tri = None
        basis = tip_basis(orders, self.bases)
        k = 0
        for s in range(len(self.data)):
            d, alpha, tip = self.data.get(s)
            rows = basis.design_matrix(np.ascontiguousarray(alpha), np.ascontiguousarray(np.tile(d, (len(alpha), 1))))
            k = rows.shape[1]
            aug = np.hstack([rows, self._basis_part(d, tip)])
            tri = np.linalg.qr(aug if tri is None else np.vstack([tri, aug]), mode="r")
            self.progress("fit", (s + 1) / len(self.data))
        coef = solve_triangular_or_lstsq(tri[:k, :k], tri[:k, k:])
        size = int(np.prod([2 * q + 1 for q in orders]))
        return coef.reshape(-1, size, 6)

    def degrees_of_freedom(self, orders) -> int:
        """Fitted coefficients per output: angle basis size times the translation basis
        size (nodes for a spline: its second derivatives follow from the values)."""
        size = int(np.prod([2 * q + 1 for q in orders]))
        for b, v in zip(self.bases, self.data.values):
            size *= len(v) if b["basis"] != "fourier" else 2 * b["order"] + 1
        return size

    def stored_coefficients(self, orders) -> int:
        """Coefficients per output as stored (a spline also stores its second derivatives)."""
        size = int(np.prod([2 * q + 1 for q in orders]))
        for b, v in zip(self.bases, self.data.values):
            size *= {"spline": 2 * len(v) + 2 * (len(b.get("pieces", [])) - 1), "linear": len(v)}.get(
                b["basis"], 2 * b.get("order", 0) + 1)
        return size

    def fit(self, orders) -> Model:
        """The model with these angle orders, fitted on the data."""
        stored = self.stored_coefficients(orders) * 6 * 8
        if stored > self.options.memory_limit_bytes / 3:
            raise FitError(f"the model at angle orders {list(orders)} would hold {stored / 1e6:.0f} MB of coefficients, "
                           f"over a third of the memory limit ({self.options.memory_limit_bytes / 1e9:.1f} GB): "
                           "lower the orders (--order) or coarsen the translation nodes (--translation-step)")
        coef = self._fit_fourier(orders) if self.basis == "fourier" else self._fit_interpolatory(orders)
        return make_model(self.robot, orders, self.bases, coef,
                          {"fitted_coefficients_per_output": self.degrees_of_freedom(orders)}, domain=self.domain,
                          translation_map=self.coords.header() if self.coords is not None else None)

    def validate_midpoints(self, model: Model) -> dict:
        """Error figures on the grid midpoints (the paper's validation set)."""
        ps, ts, pr, tr = [], [], [], []
        for s in range(len(self.mid)):
            d, alpha, tip = self.mid.get(s)
            out = model.evaluate_reduced(alpha, np.tile(d, (len(alpha), 1)))
            ps.append(out.position)
            ts.append(out.tangent)
            pr.append(tip[:, :3])
            tr.append(tip[:, 3:])
            self.progress("validate", (s + 1) / len(self.mid))
        return tip_errors(np.vstack(ps), np.vstack(ts), np.vstack(pr), np.vstack(tr))

    def validate_random(self, model: Model) -> dict:
        """Error figures on random joints in the model's domain against the exact forward kinematics."""
        rng = np.random.default_rng(self.options.seed)
        if self.options.translation_box is not None:
            q = random_joints_in_box(self.robot, self.ranges, self.options.random_samples, rng)
        else:  # the robot's own random joints (limits, coupled limits) that the domain holds
            q = random_joints_in_domain(self.robot, model, self.options.random_samples, rng)
        self.progress("validate on the exact model", 0.0)
        exact = self.robot.fk_batch(q)
        self.progress("validate on the exact model", 1.0)
        if not exact.converged.all():
            raise FitError(f"exact forward kinematics did not converge on {int((~exact.converged).sum())} "
                           "random configurations")
        out = model.evaluate(q)
        return tip_errors(out.position, out.tangent, exact.position, exact.tangent)

    def domain_fraction(self, model: Model) -> float:
        """Of the robot's random feasible joint vectors with a unique stable equilibrium (the
        exact model's cold start, which searches for every stable one), the fraction in the domain."""
        rng = np.random.default_rng(self.options.seed + 1)
        q = self.robot.random_joints(self.options.random_samples, rng)
        self.progress("domain fraction on the exact model", 0.0)
        stable = np.array([s == "stable" for s in self.robot.fk_batch(q).status])
        self.progress("domain fraction on the exact model", 1.0)
        if not stable.any():
            return 0.0
        return float(np.mean(model.in_domain(q[stable])))


def random_joints_in_domain(robot: Robot, model: Model, count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` of the robot's random joints (within its limits and coupled limits) that lie in
    the model's domain, by rejection; FitError when the domain holds under 1 in 1000 of them."""
    rows, drawn = [], 0
    while sum(len(r) for r in rows) < count:
        if drawn >= 1000 * count:
            raise FitError(f"the model's domain holds {sum(len(r) for r in rows)} of {drawn} random joint vectors")
        q = robot.random_joints(count, rng)
        drawn += count
        rows.append(q[model.in_domain(q)])
    return np.vstack(rows)[:count]


def random_joints_in_box(robot: Robot, ranges, count: int, rng: np.random.Generator) -> np.ndarray:
    """Random joints whose free translation offsets d lie in ``ranges`` (the model's domain)."""
    q = robot.random_joints(count, rng)
    n = robot.num_tubes
    base = robot.core.base_translation
    canonical = robot.spec.canonical["joints"]["translations"]
    for (lo, hi), j in zip(ranges, robot.core.free_translations):
        d = rng.uniform(lo, hi, count)
        relative = canonical[j].get("relative_to_tube1", False) or base < 0
        q[:, n + j] = d if relative else q[:, n + base] + d
    return q


def fold_message(robot: Robot, det: float, psi, d, boxed: bool, stable: bool = True) -> str:
    """What a fold means and what to do, naming the user's joints. ``stable`` False: the
    fit looked for a snap-free box of its grid's nodes and found none."""
    n = robot.num_tubes
    names = [robot.joint_names[n + j] for j in robot.core.free_translations]
    where = ", ".join(f"{nm} = {v * 1e3:.2f} mm" for nm, v in zip(names, d))
    angles = ", ".join(f"tip angle of tube {i + 2} = {v:.3f} rad" for i, v in enumerate(psi))
    outside = _coupled_violation(robot, d)
    if outside:
        # The fit's grid is a box over the translations; a robot with coupled limits reaches only part of it.
        return (f"the translation box folds where the robot cannot go: det(d alpha/d psi) = {det:.3g} <= 0 at "
                f"{where}; {angles}, but there {outside}, so the robot never reaches it (within its coupled limits it "
                "may be snap-free). A fit covers a box of translations, and this robot's coupled limits leave only part "
                f"of its limit box reachable: fit over the coupled limits themselves (`ctrkit fit {robot.argument}` without "
                "--translations: coordinates aligned with the carriages, --coordinates auto), fit a box inside "
                f"them (`ctrkit fit {robot.argument} --translations {names[0]}=LO:HI,...`, mm) or control this robot "
                "with the exact IK (--ik exact)")
    head = (f"the robot can snap: the map from tip angles to input angles folds (det(d alpha/d psi) = {det:.3g} <= 0 "
            f"at {where or 'any translation'}; {angles}); its forward kinematics is not a function of the joints there")
    if boxed:
        return head + ", inside the translation box given: no model is fitted; give a smaller box"
    if not stable:
        return (head + f", and no node of the fit's translation grid is snap-free by the margin (det >= {STABLE_DET:g} "
                f"at every rotation), so there is no stable domain to fit (`ctrkit stability {robot.argument}` shows "
                "where it snaps): control this robot with the exact IK (--ik exact), or narrow the translation limits in the robot file")
    return (head + ", so no model is fitted over the whole joint range. Fit the stable sub-box instead with "
            f"`ctrkit fit {robot.argument} --translations stable` (`ctrkit stability {robot.argument}` shows it), "
            "narrow the translation limits in the robot file, or control this robot with the exact IK (--ik exact)")


def _coupled_violation(robot: Robot, d) -> str:
    """The robot's own words for how the translation offsets `d` (free translations, the fit's
    coordinates, at zero rotation and base translation) violate its coupled limits; '' if they do not."""
    a, b = robot.coupled_constraints
    if not b.size or d is None or not len(d):
        return ""
    n = robot.num_tubes
    q = robot.home()
    q[:n] = 0.0
    base = robot.core.base_translation
    canonical = robot.spec.canonical["joints"]["translations"]
    for v, j in zip(d, robot.core.free_translations):
        relative = canonical[j].get("relative_to_tube1", False) or base < 0
        q[n + j] = v if relative else q[n + base] + v
    msg = robot.core.check_joints(np.ascontiguousarray(q), True)
    return msg if "coupled limit" in msg else ""


def check_fold(fitter: Fitter, refuse: bool = True) -> bool:
    """Solves the grid; whether det(d alpha / d psi) <= 0 anywhere on it (the robot can
    snap), a FitError then unless ``refuse`` is False."""
    for s in range(len(fitter.data)):
        fitter.data.get(s)
        fitter.progress("tip data", (s + 1) / len(fitter.data))
    if fitter.data.min_det > 0.0:
        return False
    if refuse:
        raise FitError(fold_message(fitter.robot, fitter.data.min_det, *fitter.data.min_det_at,
                                    fitter.options.translation_box is not None))
    return True


def stable_input_box(fitter: Fitter, threshold: float = STABLE_DET, samples: int = 20000) -> Optional[list]:
    """The box of the translation inputs, with grid nodes for corners, whose nodes all have
    det(d alpha/d psi) >= threshold and which holds the most of ``samples`` random feasible
    joint vectors of the robot (its limits and coupled limits: the part of the box the robot
    reaches, which a box's volume does not measure); None when no such box holds any."""
    shape = [len(v) for v in fitter.data.values]
    ok = np.zeros(shape, dtype=bool)
    for index, combo in enumerate(fitter.data.combos):
        ok[combo] = fitter.data.slice_min_det.get(index, -math.inf) >= threshold
    if not ok.any():
        return None
    dims = len(shape)
    bad = _cumulative(np.pad((~ok).astype(np.int64), [(1, 0)] * dims))  # bad nodes in [0..i) x [0..j) x ...
    values = [np.asarray(v, dtype=float) for v in fitter.data.values]
    # The random joints' inputs, binned between consecutive nodes (one bin for a one-node input).
    u = fitter.inputs_of(fitter.robot.random_joints(samples, np.random.default_rng(fitter.options.seed)))
    edges = [np.concatenate([[-np.inf], v[1:-1], [np.inf]]) if len(v) > 1 else np.array([-np.inf, np.inf])
             for v in values]
    hist = np.histogramdd(u, bins=edges)[0] if dims else np.array(float(samples))
    mass = _cumulative(np.pad(hist, [(1, 0)] * dims))  # samples in bins [0..i) x ...

    def box_sums(cum, lo, upper_index):
        # Sums over [lo, hi] for every upper corner hi >= lo at once (inclusion-exclusion).
        total = 0
        for corner in itertools.product((0, 1), repeat=dims):
            sl = tuple(upper_index(a) if c else slice(lo[a], lo[a] + 1) for a, c in enumerate(corner))
            total = total + (-1) ** (dims - sum(corner)) * cum[sl]
        return total

    best, best_mass = None, 0.0
    for lo in itertools.product(*[range(n) for n in shape]):
        free = box_sums(bad, lo, lambda a: slice(lo[a] + 1, None)) == 0
        if not free.any():
            continue
        # Bins lo..hi-1 along an input of several nodes (none when hi = lo), its one bin otherwise.
        held = box_sums(mass, lo, lambda a: slice(lo[a], None) if shape[a] > 1 else slice(1, 2))
        held = np.where(free, held, -1.0)
        k = int(np.argmax(held))
        if held.flat[k] > best_mass:
            hi = np.unravel_index(k, held.shape)
            best_mass = float(held.flat[k])
            best = [(float(v[lo[a]]), float(v[lo[a] + hi[a]])) for a, v in enumerate(values)]
    return best


def _cumulative(a: np.ndarray) -> np.ndarray:
    for axis in range(a.ndim):
        a = np.cumsum(a, axis=axis)
    return a


def fit_model(robot: Robot, options: Optional[FitOptions] = None,
              progress: Optional[Callable[[str, float], None]] = None) -> FitResult:
    """Generates the data, checks for folds, fits (searching the orders unless given),
    validates on the midpoint set and on random joints against the exact model."""
    options = options or default_options(robot)
    t0 = time.perf_counter()
    fitter = Fitter(robot, options, progress)
    auto = options.stable_domain and options.translation_box is None and options.input_box is None
    if check_fold(fitter, refuse=not auto):
        # The robot can snap somewhere in the box: fit its snap-free part, the model's domain.
        box = stable_input_box(fitter)
        if box is None:
            raise FitError(fold_message(robot, fitter.data.min_det, *fitter.data.min_det_at, False, stable=False))
        first = fitter
        options = dataclasses.replace(options, input_box=box, input_bases=first.input_bases)  # probed once
        fitter = Fitter(robot, options, progress)
        fitter.linear_probe = first.linear_probe
        fitter.folded_box = {"box": [list(r) for r in first.ranges], "min_det": first.data.min_det,
                             "stable_det": STABLE_DET}
        check_fold(fitter)
    search = []
    if options.angle_orders is not None:
        orders = [int(q) for q in options.angle_orders]
        if len(orders) != fitter.na:
            raise FitError(f"give {fitter.na} angle orders (alpha_2..alpha_{robot.num_tubes}), got {len(orders)}")
        if any(q < 0 for q in orders):
            raise FitError(f"angle orders must be >= 0, got {orders}")
        size, samples = int(np.prod([2 * q + 1 for q in orders])), options.grid ** fitter.na
        if size > samples:
            raise FitError(f"{size} basis functions but only {samples} samples per slice: lower the angle orders "
                           f"{orders} or refine the grid")
        model = fitter.fit(orders)
        midpoint = fitter.validate_midpoints(model)
    else:
        model, midpoint, orders = search_orders(fitter, search)
    random = fitter.validate_random(model)
    fraction = fitter.domain_fraction(model) if fitter.folded_box is not None else 1.0
    seconds = time.perf_counter() - t0
    if options.enforce_targets and not (options.targets.met(midpoint) and options.targets.met(random)):
        raise FitError(
            "the model misses the accuracy targets: midpoint "
            f"{format_errors(midpoint)}, random {format_errors(random)}; targets {format_errors(vars(options.targets))}. "
            "Raise the orders or the grid, or allow it (--no-enforce) to keep the model anyway")
    model.header.update({
        "fit": {"grid": options.grid, "translation_basis": fitter.basis,
                "translation_bases": [b["basis"] for b in fitter.bases],
                "translation_slices": fitter.slices, "translation_box": [list(r) for r in fitter.ranges],
                "data_points": fitter.total_points, "seconds": seconds,
                "tip_ivp_seconds": fitter.data.solve_seconds + fitter.mid.solve_seconds,
                "min_det_dalpha_dpsi": fitter.data.min_det,
                "stable_domain": fitter.folded_box, "domain_fraction": fraction,
                "translation_coordinates": (None if fitter.coords is None else {
                    "inputs": fitter.coords.names, "rigid": fitter.coords.rigid, "knots": fitter.coords.knots,
                    "diagonal_crossings": fitter.coords.diagonal, "linear_probe": fitter.linear_probe}),
                "search": [{"angle_orders": o, "coefficients": c, "midpoint": e} for o, c, e in search]},
        "validation": {"midpoint": midpoint, "random": random,
                       "targets": vars(options.targets)},
    })
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KB on Linux
    model.header["fit"]["peak_memory_mb"] = peak
    return FitResult(model, midpoint, random, seconds, search, peak, fraction)
