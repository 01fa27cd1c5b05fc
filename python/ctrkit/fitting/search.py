"""The search for the angle orders (see fitting/__init__.py)."""

from __future__ import annotations

import numpy as np

from ..errors import FitError
from .basis import angle_design
from .solve import format_errors, solve_qr, tip_errors

__all__ = ["search_orders"]


def search_orders(fitter, search: list):
    """Chooses the angle orders on a subset of slices (each slice's own angle fit,
    checked at the angle midpoints of the same slice), then fits all slices."""
    targets = fitter.options.targets
    margin = fitter.options.search_margin
    budget = fitter.options.coefficient_budget
    grid = fitter.options.grid
    stride = max(1, len(fitter.data) // 16)
    subset = sorted(set(range(0, len(fitter.data), stride)) | corner_slices(fitter.data))

    def trial(orders):
        ps, ts, pr, tr = [], [], [], []
        for s in subset:
            _, alpha, tip = fitter.data.get(s)
            coef = solve_qr(angle_design(alpha, orders), tip, orders)
            _, alpha_m, tip_m = fitter.same_nodes.get(s)
            out = angle_design(alpha_m, orders) @ coef
            ps.append(out[:, :3])
            ts.append(out[:, 3:] / np.linalg.norm(out[:, 3:], axis=1, keepdims=True))
            pr.append(tip_m[:, :3])
            tr.append(tip_m[:, 3:])
        err = tip_errors(np.vstack(ps), np.vstack(ts), np.vstack(pr), np.vstack(tr))
        search.append((list(orders), fitter.degrees_of_freedom(orders), err))
        fitter.progress("search", min(1.0, len(search) / 10))
        return err

    passing = None
    q = 4
    while (2 * q + 1) <= grid and fitter.degrees_of_freedom([q] * fitter.na) <= budget:
        if targets.met(trial([q] * fitter.na), margin):
            passing = [q] * fitter.na
            break
        q += 2
    if passing is None:
        if not search:
            raise FitError(f"even angle order 4 needs {fitter.degrees_of_freedom([4] * fitter.na)} coefficients "
                           f"per output, over the budget of {budget} (or 9 points exceed the grid of {grid}): "
                           "give the orders (--order) or a coarser translation grid")
        best = min(search, key=lambda r: r[2]["angle_max_deg"])
        if fitter.options.enforce_targets:
            top = (grid - 1) // 2
            raise FitError("no angle order up to the grid and the coefficient budget "
                           f"({budget} per output) meets the targets; best: orders {best[0]}, {format_errors(best[2])}. "
                           f"The grid of {grid} points per angle allows orders up to {top}: a finer one "
                           f"(--grid {grid + 8}: more tip solves and coefficients) may meet them, a smaller "
                           "translation box (--translations) makes the fit easier, --no-enforce keeps the best "
                           "model anyway; or use --ik exact, which needs no model")
        passing = best[0]
    # Lower each order (by at most 2) while the targets still hold.
    for i in range(fitter.na):
        for _ in range(2):
            lower = list(passing)
            lower[i] -= 1
            if lower[i] < 0 or not targets.met(trial(lower), margin):
                break
            passing = lower
    model = fitter.fit(passing)
    midpoint = fitter.validate_midpoints(model)
    # The subset may miss the hardest slices: while the whole midpoint set misses the
    # targets, raise every order by 2 (within the grid and the budget) and fit again.
    while not targets.met(midpoint):
        higher = [q + 2 for q in passing]
        if max(2 * q + 1 for q in higher) > grid or fitter.degrees_of_freedom(higher) > budget:
            break
        search.append((list(passing), fitter.degrees_of_freedom(passing), midpoint))
        fitter.progress("search", min(1.0, len(search) / 10))
        passing = higher
        model = fitter.fit(passing)
        midpoint = fitter.validate_midpoints(model)
    return model, midpoint, passing


def corner_slices(data) -> set:
    """The slices at the corners of the translation grid (first and last node of each
    translation): where tubes overlap most or least, often the hardest for the angle fit."""
    lens = [len(v) for v in data.values]
    corners = set()
    for pick in range(1 << len(lens)):
        combo = tuple((n - 1) if (pick >> t) & 1 else 0 for t, n in enumerate(lens))
        corners.add(combo)
    return {i for i, c in enumerate(data.combos) if c in corners}
