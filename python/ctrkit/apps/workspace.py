"""The workspace of a robot: the tips of random joint vectors, coloured by how
stable each solution is.

Colour: the exact model's stability measure when the core reports one with its
forward kinematics (``stability`` in the FK results: > 0 stable); until then
det(d alpha / d psi) at each solution, the Jacobian determinant of the map from
tip angles to input angles that Newton shooting inverts (from the tip
initial-value solve at the solution's distal angles). Where it is <= 0 the map
folds: the solution is on an unstable branch, the robot can snap there. A
positive value is necessary for elastic stability, not sufficient.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .. import _core

__all__ = ["Workspace", "plot_workspace", "reduced_inputs", "sample_workspace"]


@dataclass(frozen=True)
class Workspace:
    """Sampled tips of a robot and their stability colour (module docstring)."""
    joints: np.ndarray  #: (N, num_joints) sampled joints
    position: np.ndarray  #: (N, 3) tip positions, m (base frame)
    converged: np.ndarray  #: (N,) bool: Newton converged
    measure: np.ndarray  #: (N,) the colour: stability, or det(d alpha / d psi)
    measure_name: str  #: "stability" or "det_dalpha_dpsi"
    #: (N,) the FK's status ("stable", "bistable", "unstable", "not_converged"): a cold start
    #: reports a stable solution where the robot is bistable, and says so here
    status: Optional[np.ndarray] = None

    @property
    def bistable(self) -> np.ndarray:
        """(N,) bool: stable solutions with another stable one for the same joints (a rotation
        through them can snap): what ``ctrkit stability`` counts against its stable fraction."""
        if self.status is None:
            return np.zeros(len(self.joints), dtype=bool)
        return np.asarray(self.status) == "bistable"

    @property
    def unstable(self) -> np.ndarray:
        """(N,) bool: converged solutions whose measure is <= 0."""
        return self.converged & ~(self.measure > 0)

    def summary(self, robot) -> dict:
        """The figures ``ctrkit workspace --json`` prints."""
        ok = self.converged
        p = self.position[ok] * 1e3
        return {"robot": robot.name, "samples": int(len(self.joints)), "converged": int(ok.sum()),
                "colour": self.measure_name, "unstable": int(self.unstable.sum()),
                "bistable": int(self.bistable.sum()),
                # unique and stable, as ctrkit stability's stable_fraction
                "stable_fraction": float((ok & (self.measure > 0) & ~self.bistable).sum() / max(1, ok.sum())),
                "min_mm": p.min(axis=0).tolist() if len(p) else None,
                "max_mm": p.max(axis=0).tolist() if len(p) else None,
                "reach_mm": float(np.linalg.norm(p, axis=1).max()) if len(p) else None}


def reduced_inputs(robot, q: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tip-IVP inputs of exact solutions: distal angles psi_2..n relative to
    tube 1, (N, n-1), and the free translations' offsets from tube 1, (N, n_free)."""
    n = robot.num_tubes
    # psi_i - psi_1 = (theta_i - twist_i) - (theta_1 - twist_1), twist = theta(d_i) - theta(distal end)
    psi = (q[:, 1:n] - twist[:, 1:n]) - (q[:, [0]] - twist[:, [0]])
    joints = robot.spec.canonical["joints"]["translations"]
    free = robot.core.free_translations
    d = np.zeros((len(q), len(free)))
    for row in range(len(q)):
        _, offset, _ = robot.core.place(np.ascontiguousarray(q[row]))
        for k, j in enumerate(free):
            d[row, k] = offset[joints[j]["tubes"][0] - 1]  # its tubes' proximal offset from tube 1
    return psi, d


def _det_dalpha_dpsi(robot, q: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """det(d alpha / d psi) of the tip IVP at each solution's distal angles."""
    if robot.num_tubes < 2:
        return np.ones(len(q))
    psi, d = reduced_inputs(robot, q, twist)
    out = _core.tip_ivp_grid(robot.core, _core.IntegrationSettings(), np.ascontiguousarray(psi),
                             np.ascontiguousarray(d), 0, True)
    return np.asarray(out["det"])


def sample_workspace(robot, samples: int, rng: Optional[np.random.Generator] = None) -> Workspace:
    """Exact FK of `samples` uniform random joint vectors (robot.random_joints)."""
    q = robot.random_joints(samples, rng or np.random.default_rng(0))
    batch = robot.fk_batch(q)
    stability = getattr(batch, "stability", None)
    if stability is not None:
        measure, name = np.asarray(stability, dtype=float), "stability"
    else:
        measure, name = _det_dalpha_dpsi(robot, q, batch.twist), "det_dalpha_dpsi"
    return Workspace(q, batch.position, np.asarray(batch.converged, dtype=bool), measure, name,
                     np.asarray(batch.status))


def plot_workspace(path, robot, ws: Workspace) -> None:
    """Three views of the tip cloud (3D, top, side), equal axes in mm, coloured by the measure."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import Normalize

    from ..io.atomic import atomic_savefig

    label = ("stability measure (> 0: stable)" if ws.measure_name == "stability"
             else "det(d alpha / d psi) at the solution\n(<= 0: unstable branch, drawn red)")
    two = ws.bistable
    ok = ws.converged & (ws.measure > 0) & ~two
    bad = ws.unstable
    failed = ~ws.converged
    p = ws.position * 1e3
    m = ws.measure[ok]
    lo, hi = (float(m.min()), float(m.max())) if len(m) else (0.0, 1.0)
    norm = Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1.0)  # the stable points; unstable ones are red
    fig = plt.figure(figsize=(17, 5.6))
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    views = [(fig.add_subplot(1, 3, 2), 0, 1, "top view"), (fig.add_subplot(1, 3, 3), 0, 2, "side view")]
    sc = ax3.scatter(p[ok, 0], p[ok, 1], p[ok, 2], c=ws.measure[ok], cmap="viridis", norm=norm, s=3,
                     label=f"tip, converged ({ok.sum()})")
    if two.any():
        ax3.scatter(p[two, 0], p[two, 1], p[two, 2], color="darkorange", marker="+", s=14,
                    label=f"bistable: another stable solution, can snap ({two.sum()})")
    if bad.any():
        ax3.scatter(p[bad, 0], p[bad, 1], p[bad, 2], color="red", marker="x", s=12,
                    label=f"unstable solution ({bad.sum()})")
    if failed.any():
        ax3.scatter(p[failed, 0], p[failed, 1], p[failed, 2], color="gray", marker=".", s=4,
                    label=f"Newton did not converge ({failed.sum()})")
    ax3.scatter([0], [0], [0], color="black", marker="^", s=60, label="base frame origin")
    span = np.ptp(np.vstack([p, np.zeros((1, 3))]), axis=0)
    ax3.set_box_aspect(np.maximum(span, 1e-3))  # equal scale on the three axes
    ax3.set_xlabel("x [mm]", labelpad=8)
    ax3.set_ylabel("y [mm]", labelpad=8)
    ax3.set_zlabel("z [mm]", labelpad=8)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
    ax3.set_title(f"{robot.name}: tips of {len(p)} random joint vectors", fontsize=10)
    ax3.legend(loc="upper left", fontsize=7)
    names = "xyz"
    for ax, a, b, title in views:
        ax.scatter(p[ok, a], p[ok, b], c=ws.measure[ok], cmap="viridis", norm=norm, s=2, label="tip, converged")
        if two.any():
            ax.scatter(p[two, a], p[two, b], color="darkorange", marker="+", s=12, label="bistable")
        if bad.any():
            ax.scatter(p[bad, a], p[bad, b], color="red", marker="x", s=10, label="unstable solution")
        if failed.any():
            ax.scatter(p[failed, a], p[failed, b], color="gray", marker=".", s=3, label="not converged")
        ax.scatter([0], [0], color="black", marker="^", s=40, label="base frame origin")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(f"{names[a]} [mm]")
        ax.set_ylabel(f"{names[b]} [mm]")
        ax.set_title(title, fontsize=10)
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=7)
    # Room between the panels: the 3D panel's z label overlapped the top view's y label.
    fig.subplots_adjust(left=0.02, right=0.9, wspace=0.32)
    cbar = fig.colorbar(sc, ax=[v[0] for v in views], shrink=0.85, pad=0.02)
    cbar.set_label(label)
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)
