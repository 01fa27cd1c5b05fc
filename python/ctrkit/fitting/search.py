"""The search for the angle orders (see fitting/__init__.py)."""

from __future__ import annotations

import numpy as np

from ..errors import FitError
from .basis import angle_design
from .solve import format_errors, lstsq, tip_errors

#: An order is raised only while it improves the worst of the four figures (relative to
#: its target) by at least this factor: beyond, the data no longer support higher orders.
MIN_GAIN = 0.9
#: A finer grid is suggested only when its next least squares stay below this (about ten
#: minutes of one core): beyond, the suggestion would not work as printed.
MAX_SUGGESTED_FLOPS = 5e12

__all__ = ["search_orders"]


def worst_ratio(err: dict, targets) -> float:
    """The largest of the four figures relative to its target (<= 1: all met)."""
    return max(err["position_mean_mm"] / targets.position_mean_mm, err["position_max_mm"] / targets.position_max_mm,
               err["angle_mean_deg"] / targets.angle_mean_deg, err["angle_max_deg"] / targets.angle_max_deg)


def search_orders(fitter, search: list):
    """Chooses the angle orders on a subset of slices (each slice's own angle fit,
    checked at the angle midpoints of the same slice), then fits all slices.

    The orders rise while the data support them: each angle's functions within the grid's
    points, every slice's least squares of full numerical rank, and each step improving the worst figure by MIN_GAIN; the first
    order that stops is where the search ends, and a model that cannot meet the targets is
    refused then, after the subset's fits, not after the whole fit."""
    targets = fitter.options.targets
    margin = fitter.options.search_margin
    budget = fitter.options.coefficient_budget
    grid = fitter.options.grid
    stride = max(1, len(fitter.data) // 16)
    subset = sorted(set(range(0, len(fitter.data), stride)) | corner_slices(fitter.data))

    rank_short = []

    def supported(orders) -> bool:
        return max(2 * q + 1 for q in orders) <= grid and fitter.degrees_of_freedom(orders) <= budget

    def trial(orders):
        ps, ts, pr, tr = [], [], [], []
        for s in subset:
            _, alpha, tip = fitter.data.get(s)
            design = angle_design(alpha, orders)
            coef, rank = lstsq(design, tip)
            if rank < design.shape[1]:
                rank_short.append((list(orders), rank, design.shape[1]))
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
    stop = ""
    previous = None
    while supported([q] * fitter.na):
        err = trial([q] * fitter.na)
        if targets.met(err, margin):
            passing = [q] * fitter.na
            break
        if rank_short:
            stop = (f"at orders {rank_short[-1][0]} the data determine only {rank_short[-1][1]} of "
                    f"{rank_short[-1][2]} angle functions in a slice")
            break
        ratio = worst_ratio(err, targets)
        if previous is not None and ratio > MIN_GAIN * previous:
            stop = (f"raising the orders to {[q] * fitter.na} no longer improved the errors "
                    f"({previous:.3g} -> {ratio:.3g} x the targets)")
            break
        previous = ratio
        q += 2
    if passing is None:
        if not search:
            raise FitError(f"even angle order 4 needs {fitter.degrees_of_freedom([4] * fitter.na)} coefficients "
                           f"per output, over the budget of {budget} (or 9 points exceed the grid of {grid}): "
                           "give the orders (--order) or a coarser translation grid")
        best = min(search, key=lambda r: worst_ratio(r[2], targets))
        if fitter.options.enforce_targets:
            top = (grid - 1) // 2
            why = f" (the search stopped: {stop})" if stop else ""
            finer = grid + 8
            # The least squares of the next orders a finer grid allows: samples x functions^2 a slice.
            flops = 2.0 * finer ** fitter.na * (2 * top + 5) ** (2 * fitter.na) * len(fitter.data)
            if stop or flops > MAX_SUGGESTED_FLOPS:
                more = (f"a finer grid would need about {flops / 1e12:.0f} TFLOP of least squares for the next "
                        "orders (the angle basis grows as (2 q + 1)^angles)" if not stop else
                        "a finer grid does not help where the data stop supporting higher orders")
                raise FitError("no angle order up to the grid and the coefficient budget "
                               f"({budget} per output) meets the targets{why}; best: orders {best[0]}, "
                               f"{format_errors(best[2])}. {more[0].upper() + more[1:]}: control this robot with "
                               "the exact IK (--ik exact, no model needed), or keep the best model anyway "
                               "(--no-enforce)")
            raise FitError("no angle order up to the grid and the coefficient budget "
                           f"({budget} per output) meets the targets{why}; best: orders {best[0]}, "
                           f"{format_errors(best[2])}. "
                           f"The grid of {grid} points per angle allows orders up to {top}: a finer one "
                           f"(--grid {finer}: more tip solves and coefficients) may meet them, a smaller "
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
    rank_short.clear()
    model = fitter.fit(passing)
    midpoint = fitter.validate_midpoints(model)
    # The subset may miss the hardest slices: while the whole midpoint set misses the
    # targets, raise every order by 2 (while the data support it) and fit again; a step
    # that does not improve the errors ends it, keeping the better model.
    while not targets.met(midpoint):
        higher = [q + 2 for q in passing]
        if not supported(higher):
            break
        search.append((list(passing), fitter.degrees_of_freedom(passing), midpoint))
        fitter.progress("search", min(1.0, len(search) / 10))
        candidate = fitter.fit(higher)
        better = fitter.validate_midpoints(candidate)
        if worst_ratio(better, targets) > MIN_GAIN * worst_ratio(midpoint, targets):
            break
        passing, model, midpoint = higher, candidate, better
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
