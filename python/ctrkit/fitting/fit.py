"""The fit: data, fold check, least squares, validation (see fitting/__init__.py)."""

from __future__ import annotations

import math
import time
from typing import Callable, Optional

import numpy as np

from ..errors import FitError
from ..model import Model, make_model
from ..robot import Robot
from .basis import angle_design, fourier_1d, spline_blocks
from .grid import TipData, translation_knots, translation_nodes, unique_nodes
from .options import FitOptions, FitResult
from .search import search_orders
from .solve import check_rank, format_errors, solve_qr, tip_errors

__all__ = ["fit_model"]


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
        lim = robot.joint_limits
        self.ranges = [tuple(lim[n + j]) for j in robot.core.free_translations]
        for (lo, hi), j in zip(self.ranges, robot.core.free_translations):
            if not hi > lo:
                raise FitError(f"translation {robot.joint_names[n + j]} has an empty range [{lo}, {hi}]")
        basis = options.translation_basis
        if basis not in ("spline", "fourier"):
            raise FitError(f"translation basis must be 'spline' or 'fourier', got {basis!r}")
        self.bases = []
        node_values = []
        mid_values = []
        for k, (lo, hi) in enumerate(self.ranges):
            name = robot.joint_names[n + robot.core.free_translations[k]]
            if basis == "spline":
                pieces = translation_nodes(lo, hi, translation_knots(robot, k), options.grid)
                self.bases.append({"joint": name, "basis": "spline", "pieces": [list(map(float, p)) for p in pieces]})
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
        keep = per_slice * slices * 9 * 8 < 2e9  # keep the data for the order search if < 2 GB
        self.data = TipData(robot, options.grid, node_values, False, options, keep)
        self.mid = TipData(robot, options.grid, mid_values, True, options, keep)
        # Angle midpoints at the translation nodes: the order search checks each
        # slice's angle fit on them, without the translation interpolation.
        self.same_nodes = TipData(robot, options.grid, node_values, True, options, keep)
        self.total_points = per_slice * slices

    # Spline basis: one QR per slice, then second derivatives along each translation.
    def _fit_spline(self, orders):
        size = int(np.prod([2 * q + 1 for q in orders]))
        shape = [len(v) for v in self.data.values]
        values = np.zeros((*shape, size, 6))
        for s in range(len(self.data)):
            _, alpha, tip = self.data.get(s)
            values[self.data.combos[s]] = solve_qr(angle_design(alpha, orders), tip, orders)
            self.progress("fit", (s + 1) / len(self.data))
        coef = values
        for t, b in enumerate(self.bases):
            e = spline_blocks(b["pieces"])
            coef = np.moveaxis(np.tensordot(e, coef, axes=([1], [t])), 0, t)
        return coef.reshape(-1, size, 6)

    # Fourier translation basis: tall-skinny QR over the slices.
    def _fit_fourier(self, orders):
        r = None
        z = None
        for s in range(len(self.data)):
            d, alpha, tip = self.data.get(s)
            a = angle_design(alpha, orders)
            f = np.ones(1)
            for t, b in enumerate(self.bases):
                x = 2 * math.pi * (d[t] - b["origin"]) / b["wavelength"]
                f = np.kron(f, fourier_1d(np.array([x]), b["order"])[0])
            rows = np.kron(f[None, :], a)  # block-major, then angle index (the C++ layout)
            stack = rows if r is None else np.vstack([r, rows])
            rhs = tip if z is None else np.vstack([z, tip])
            q_, r = np.linalg.qr(stack)
            z = q_.T @ rhs
            self.progress("fit", (s + 1) / len(self.data))
        check_rank(r, orders)
        coef = np.linalg.solve(r, z) if r.shape[0] == r.shape[1] else np.linalg.lstsq(r, z, rcond=None)[0]
        size = int(np.prod([2 * q + 1 for q in orders]))
        return coef.reshape(-1, size, 6)

    def degrees_of_freedom(self, orders) -> int:
        """Fitted coefficients per output: angle basis size times the translation basis
        size (nodes for a spline: its second derivatives follow from the values)."""
        size = int(np.prod([2 * q + 1 for q in orders]))
        for b, v in zip(self.bases, self.data.values):
            size *= len(v) if b["basis"] == "spline" else 2 * b["order"] + 1
        return size

    def fit(self, orders) -> Model:
        """The model with these angle orders, fitted on the data."""
        coef = self._fit_spline(orders) if self.options.translation_basis == "spline" else self._fit_fourier(orders)
        return make_model(self.robot, orders, self.bases, coef,
                          {"fitted_coefficients_per_output": self.degrees_of_freedom(orders)})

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
        """Error figures on random joints against the exact forward kinematics."""
        q = self.robot.random_joints(self.options.random_samples, np.random.default_rng(self.options.seed))
        exact = self.robot.fk_batch(q)
        if not exact.converged.all():
            raise FitError(f"exact forward kinematics did not converge on {int((~exact.converged).sum())} "
                           "random configurations")
        out = model.evaluate(q)
        return tip_errors(out.position, out.tangent, exact.position, exact.tangent)


def check_fold(fitter: Fitter) -> None:
    """FitError when det(d alpha / d psi) <= 0 anywhere on the grid (the robot can snap)."""
    for s in range(len(fitter.data)):
        fitter.data.get(s)
    if fitter.data.min_det <= 0.0:
        psi, d = fitter.data.min_det_at
        raise FitError(
            f"the robot can snap: the map from tip angles to input angles folds "
            f"(det(d alpha/d psi) = {fitter.data.min_det:.3g} <= 0 at psi = "
            f"{[round(v, 4) for v in psi]} rad, translations {[round(v, 5) for v in d]} m); "
            "its forward kinematics is not a function of the joints there, so no model is fitted")


def fit_model(robot: Robot, options: Optional[FitOptions] = None,
              progress: Optional[Callable[[str, float], None]] = None) -> FitResult:
    """Generates the data, checks for folds, fits (searching the orders unless given),
    validates on the midpoint set and on random joints against the exact model."""
    options = options or FitOptions()
    t0 = time.perf_counter()
    fitter = Fitter(robot, options, progress)
    check_fold(fitter)
    search = []
    if options.angle_orders is not None:
        orders = [int(q) for q in options.angle_orders]
        if len(orders) != fitter.na:
            raise FitError(f"give {fitter.na} angle orders (alpha_2..alpha_{robot.num_tubes}), got {len(orders)}")
        if any(q < 0 for q in orders):
            raise FitError(f"angle orders must be >= 0, got {orders}")
        model = fitter.fit(orders)
        midpoint = fitter.validate_midpoints(model)
    else:
        model, midpoint, orders = search_orders(fitter, search)
    random = fitter.validate_random(model)
    seconds = time.perf_counter() - t0
    if options.enforce_targets and not (options.targets.met(midpoint) and options.targets.met(random)):
        raise FitError(
            "the model misses the accuracy targets: midpoint "
            f"{format_errors(midpoint)}, random {format_errors(random)}; targets {format_errors(vars(options.targets))}. "
            "Raise the orders or the grid, or allow it (--no-enforce) to keep the model anyway")
    model.header.update({
        "fit": {"grid": options.grid, "translation_basis": options.translation_basis,
                "data_points": fitter.total_points, "seconds": seconds,
                "tip_ivp_seconds": fitter.data.solve_seconds + fitter.mid.solve_seconds,
                "min_det_dalpha_dpsi": fitter.data.min_det,
                "search": [{"angle_orders": o, "coefficients": c, "midpoint": e} for o, c, e in search]},
        "validation": {"midpoint": midpoint, "random": random,
                       "targets": vars(options.targets)},
    })
    return FitResult(model, midpoint, random, seconds, search)
