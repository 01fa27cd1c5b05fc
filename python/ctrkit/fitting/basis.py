"""The bases of the model, from C++ (``_core.TipBasis``): the fit's design matrix is
computed by the same routines as the model's evaluation, so a fit and an
evaluation cannot disagree. Nothing here re-implements a basis function."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .. import _core
from ..io import json_text

__all__ = ["angle_design", "design_matrix", "node_operator", "tip_basis"]


def tip_basis(orders: Sequence[int], bases: Sequence[dict] = ()) -> "_core.TipBasis":
    """The C++ basis of a model with these angle orders and translation bases (header dicts)."""
    # The C++ reads the bases as a model file's entries (JSON), with the file's checks.
    return _core.TipBasis([int(q) for q in orders], [json_text.dumps(b) for b in bases])


def angle_design(alpha: np.ndarray, orders: Sequence[int]) -> np.ndarray:
    """Rows prod_i f_i(alpha_i) (f = 1, cos, sin, ..., cos q, sin q), first angle slowest: the C++ layout."""
    a = np.ascontiguousarray(np.asarray(alpha, dtype=float).reshape(len(alpha), -1))
    return tip_basis(orders).angle_design(a)


def design_matrix(alpha: np.ndarray, translations: np.ndarray, orders: Sequence[int],
                  bases: Sequence[dict]) -> np.ndarray:
    """Full design rows (N, blocks x angle functions), block-major: the coefficient layout."""
    a = np.ascontiguousarray(np.asarray(alpha, dtype=float).reshape(len(alpha), -1))
    t = np.ascontiguousarray(np.asarray(translations, dtype=float).reshape(len(alpha), -1))
    return tip_basis(orders, bases).design_matrix(a, t)


def node_operator(basis: dict) -> np.ndarray:
    """(blocks, nodes): an interpolatory translation basis's block coefficients from its
    values at the nodes (spline: values, then the not-a-knot second derivatives)."""
    return _core.translation_node_operator(json_text.dumps(basis))
