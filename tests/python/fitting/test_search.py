"""Least squares that cannot fail on rank, and an order search that stops where the data do."""

import numpy as np
import pytest

from ctrkit.errors import FitError
from ctrkit.fitting.options import FitOptions
from ctrkit.fitting.search import search_orders
from ctrkit.fitting.solve import lstsq, solve_triangular_or_lstsq


def test_full_rank_least_squares_is_the_qr_solution():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(50, 8)), rng.normal(size=(50, 6))
    coef, rank = lstsq(a, b)
    assert rank == 8 and np.allclose(coef, np.linalg.lstsq(a, b, rcond=None)[0], atol=1e-12)


def test_rank_deficient_least_squares_gives_the_minimum_norm_solution():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(40, 5))
    a = np.column_stack([a, a[:, 0] + a[:, 1]])  # a column the others determine
    b = rng.normal(size=(40, 6))
    coef, rank = lstsq(a, b)
    assert rank == 5 and np.all(np.isfinite(coef))
    assert np.allclose(a @ coef, a @ np.linalg.pinv(a) @ b, atol=1e-10)  # the best fit there is
    assert np.allclose(coef, np.linalg.pinv(a) @ b, atol=1e-10)  # and the shortest
    wide, _ = lstsq(a[:4], b[:4])  # fewer samples than functions: still a solution
    assert np.allclose(a[:4] @ wide, b[:4], atol=1e-10)
    r = np.triu(rng.normal(size=(6, 6)))
    r[5, 5] = 0.0  # a singular accumulated factor
    assert np.all(np.isfinite(solve_triangular_or_lstsq(r, b[:6])))


class _Slices:
    """TipData's interface (len, get, values, combos) over slices given in memory."""

    def __init__(self, slices):
        self.slices = slices
        self.values = []
        self.combos = [()] * len(slices)

    def __len__(self):
        return len(self.slices)

    def get(self, s):
        return self.slices[s]


class _NoiseFitter:
    """Slices of 2 angles whose tips are noise: no order fits them better than another."""

    def __init__(self, grid=24):
        self.options = FitOptions(grid=grid)
        self.na = 2

        def slice_data(seed):
            r = np.random.default_rng(seed)
            alpha = r.uniform(-np.pi, np.pi, (grid ** 2, 2))
            tip = np.column_stack([r.normal(scale=1e-3, size=(grid ** 2, 3)), np.tile([0, 0, 1.0], (grid ** 2, 1))])
            return np.zeros(0), alpha, tip

        self.data = _Slices([slice_data(s) for s in range(4)])
        self.same_nodes = _Slices([slice_data(10 + s) for s in range(4)])

    def degrees_of_freedom(self, orders):
        return int(np.prod([2 * q + 1 for q in orders]))

    def progress(self, what, frac):
        pass


def test_the_search_stops_when_higher_orders_no_longer_help():
    """Noise: order 6 is no better than 4, so the search stops there and refuses at once
    (two trials, not every order up to the grid), saying why."""
    fitter = _NoiseFitter()
    search = []
    with pytest.raises(FitError, match=r"the search stopped: raising the orders to \[6, 6\] no longer improved") as err:
        search_orders(fitter, search)
    assert [s[0] for s in search] == [[4, 4], [6, 6]]
    # A finer grid would not help: the refusal suggests what works instead.
    assert "--grid" not in str(err.value) and "--ik exact" in str(err.value)


def test_the_search_stops_where_a_slice_is_rank_deficient():
    """Every sample at the same four angles: an order-4 basis is not determined, so the
    search stops at its first trial and says why."""
    fitter = _NoiseFitter()
    u, alpha, tip = fitter.data.get(0)
    fitter.data = _Slices([(u, np.tile(alpha[:4], (len(alpha) // 4, 1)), tip)] * 4)
    search = []
    with pytest.raises(FitError, match=r"the data determine only \d+ of 81 angle functions"):
        search_orders(fitter, search)
    assert len(search) == 1
