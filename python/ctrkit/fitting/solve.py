"""Least squares by QR with a rank check, and the accuracy figures of a fit."""

from __future__ import annotations

import numpy as np

from ..errors import FitError

__all__ = ["check_rank", "format_errors", "solve_qr", "tip_errors"]


def tip_errors(p, t, p_ref, t_ref) -> dict:
    """Mean and max position (mm) and tangent (deg) errors of tips against references."""
    ep = np.linalg.norm(p - p_ref, axis=1) * 1e3
    cross = np.linalg.norm(np.cross(t, t_ref), axis=1)
    ea = np.degrees(np.arctan2(cross, np.sum(t * t_ref, axis=1)))
    return {"position_mean_mm": float(ep.mean()), "position_max_mm": float(ep.max()),
            "angle_mean_deg": float(ea.mean()), "angle_max_deg": float(ea.max()), "samples": int(len(ep))}


def check_rank(r: np.ndarray, orders) -> None:
    """FitError when the triangular factor is numerically rank deficient."""
    diag = np.abs(np.diag(r))
    if diag.size and (not np.all(np.isfinite(diag)) or diag.min() <= 1e-11 * diag.max()):
        raise FitError(f"the least-squares problem is rank deficient at angle orders {list(orders)}: "
                       "lower the orders or refine the grid")


def solve_qr(design: np.ndarray, rhs: np.ndarray, orders) -> np.ndarray:
    """Least squares by QR, refusing under-determined or rank-deficient problems."""
    if design.shape[0] < design.shape[1]:
        raise FitError(f"{design.shape[1]} basis functions but only {design.shape[0]} samples per slice: "
                       f"lower the angle orders {list(orders)} or refine the grid")
    q, r = np.linalg.qr(design)
    check_rank(r, orders)
    return np.linalg.solve(r, q.T @ rhs)


def format_errors(e: dict) -> str:
    """The four error figures on one line."""
    return (f"{e['position_mean_mm']:.4f}/{e['position_max_mm']:.4f} mm, "
            f"{e['angle_mean_deg']:.4f}/{e['angle_max_deg']:.4f} deg (mean/max)")
