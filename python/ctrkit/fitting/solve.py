"""Least squares that cannot fail on rank, and the accuracy figures of a fit."""

from __future__ import annotations

import numpy as np
import scipy.linalg

__all__ = ["RCOND", "format_errors", "lstsq", "solve_triangular_or_lstsq", "tip_errors"]

#: Singular values below RCOND x the largest are dropped (the data do not determine
#: those combinations of basis functions; float64 round-off is about 1e-16).
RCOND = 1e-10


def tip_errors(p, t, p_ref, t_ref) -> dict:
    """Mean and max position (mm) and tangent (deg) errors of tips against references."""
    ep = np.linalg.norm(p - p_ref, axis=1) * 1e3
    cross = np.linalg.norm(np.cross(t, t_ref), axis=1)
    ea = np.degrees(np.arctan2(cross, np.sum(t * t_ref, axis=1)))
    return {"position_mean_mm": float(ep.mean()), "position_max_mm": float(ep.max()),
            "angle_mean_deg": float(ea.mean()), "angle_max_deg": float(ea.max()), "samples": int(len(ep))}


def _full_rank(r: np.ndarray) -> bool:
    diag = np.abs(np.diag(r))
    return bool(diag.size and np.all(np.isfinite(diag)) and diag.min() > 1e3 * RCOND * diag.max())


def lstsq(design: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, int]:
    """Least squares (coefficients, numerical rank). Householder QR when the problem is
    clearly of full rank (the usual case, and the cheapest), else the SVD solve that drops
    singular values below RCOND: the minimum-norm solution, never a failure. With fewer
    samples than functions it is the minimum-norm one too (the order search never asks).

    The QR is of [design | rhs]: its last columns are Q^T rhs, so Q is never formed (half
    the work of the QR with Q, which is most of a fit's time)."""
    rhs2 = rhs.reshape(len(rhs), -1)
    k = design.shape[1]
    if design.shape[0] >= k + rhs2.shape[1]:
        r_aug = np.linalg.qr(np.hstack([design, rhs2]), mode="r")
        r = r_aug[:k, :k]
        if _full_rank(r):
            coef = scipy.linalg.solve_triangular(r, r_aug[:k, k:])
            return coef.reshape((k,) + rhs.shape[1:]), k
    coef, _, rank, _ = np.linalg.lstsq(design, rhs, rcond=RCOND)
    return coef, int(rank)


def solve_triangular_or_lstsq(r: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The solution of the accumulated triangular system r x = z (a tall-skinny QR's),
    by the SVD solve of the same system when r is numerically singular."""
    if r.shape[0] == r.shape[1] and _full_rank(r):
        return scipy.linalg.solve_triangular(r, z)
    return np.linalg.lstsq(r, z, rcond=RCOND)[0]


def format_errors(e: dict) -> str:
    """The four error figures on one line."""
    return (f"{e['position_mean_mm']:.4f}/{e['position_max_mm']:.4f} mm, "
            f"{e['angle_mean_deg']:.4f}/{e['angle_max_deg']:.4f} deg (mean/max)")
