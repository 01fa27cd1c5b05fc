"""The bases of the model: products of Fourier series in the angles, and cubic
splines (or Fourier series) in the translations."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .grid import unique_nodes

__all__ = ["angle_design", "fourier_1d", "spline_blocks", "spline_operator"]


def fourier_1d(x: np.ndarray, q: int) -> np.ndarray:
    """Columns 1, cos(k x), sin(k x) for k = 1..q: the real Fourier basis of order q."""
    cols = [np.ones_like(x)]
    for k in range(1, q + 1):
        cols += [np.cos(k * x), np.sin(k * x)]
    return np.column_stack(cols)


def angle_design(alpha: np.ndarray, orders: Sequence[int]) -> np.ndarray:
    """Rows: prod_i f_i(alpha_i), first angle slowest (the C++ layout)."""
    rows = alpha.shape[0]
    design = np.ones((rows, 1))
    for i, q in enumerate(orders):
        f = fourier_1d(alpha[:, i], q)
        design = (design[:, :, None] * f[:, None, :]).reshape(rows, -1)
    return design


def spline_operator(nodes: np.ndarray) -> np.ndarray:
    """Second derivatives at the nodes of the not-a-knot cubic spline through values
    at `nodes`, as a matrix S (m x m): M = S y."""
    m = len(nodes)
    if m == 2:
        return np.zeros((2, 2))
    h = np.diff(nodes)
    if m == 3:  # not-a-knot on three nodes: the interpolating parabola
        row = 2.0 * np.array([1 / (h[0] * (h[0] + h[1])), -1 / (h[0] * h[1]), 1 / (h[1] * (h[0] + h[1]))])
        return np.tile(row, (3, 1))
    a = np.zeros((m, m))
    b = np.zeros((m, m))
    for i in range(1, m - 1):  # continuity of the first derivative
        a[i, i - 1] = h[i - 1] / 6
        a[i, i] = (h[i - 1] + h[i]) / 3
        a[i, i + 1] = h[i] / 6
        b[i, i - 1] = 1 / h[i - 1]
        b[i, i] = -1 / h[i - 1] - 1 / h[i]
        b[i, i + 1] = 1 / h[i]
    # not-a-knot: the third derivative is continuous at the second and last-but-one node
    a[0, 0], a[0, 1], a[0, 2] = 1 / h[0], -1 / h[0] - 1 / h[1], 1 / h[1]
    a[-1, -3], a[-1, -2], a[-1, -1] = 1 / h[-2], -1 / h[-2] - 1 / h[-1], 1 / h[-1]
    return np.linalg.solve(a, b)


def spline_blocks(pieces: list[list[float]]) -> np.ndarray:
    """E (blocks x unique nodes): values and second derivatives of each piece."""
    unique = unique_nodes(pieces)
    rows = []
    start = 0
    for p in pieces:
        m = len(p)
        sel = np.zeros((m, len(unique)))
        sel[np.arange(m), start + np.arange(m)] = 1.0
        rows.append(sel)
        rows.append(spline_operator(np.array(p)) @ sel)
        start += m - 1
    return np.vstack(rows)
