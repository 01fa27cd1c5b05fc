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

__all__ = ["Workspace", "drawn_configurations", "plot_workspace", "reduced_inputs", "sample_workspace",
           "workspace_figure"]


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


def drawn_configurations(robot, ws: Workspace) -> list[tuple[str, np.ndarray]]:
    """The joint vectors whose backbones the figure draws, (label, q): the home, and the
    unique stable samples whose tips are farthest in -x and +x (the reach, side to side)."""
    out = [("home", np.asarray(robot.home(), dtype=float))]
    ok = np.flatnonzero(ws.converged & (ws.measure > 0) & ~ws.bistable)
    if len(ok) >= 2:
        x = ws.position[ok, 0]
        out.append(("tip farthest in -x", ws.joints[ok[np.argmin(x)]]))
        out.append(("tip farthest in +x", ws.joints[ok[np.argmax(x)]]))
    return out


def _backbones(robot, ws: Workspace):
    """[(label, shape)] of :func:`drawn_configurations` whose exact FK converged."""
    shapes = []
    for label, q in drawn_configurations(robot, ws):
        shape = robot.shape(q, num=200, check_limits=False)
        if shape.fk.converged:
            shapes.append((label, shape))
    return shapes


def workspace_figure(robot, ws: Workspace):
    """The figure :func:`plot_workspace` saves, a ``matplotlib.figure.Figure``: the tip cloud
    in three views (3D, top x-y, side x-z; equal axes in mm, each panel framed on the cloud
    and the robot, its width by the data's), coloured by the measure, and the robot's
    backbone (exact FK, each tube where it is the outermost in its colour) at the
    :func:`drawn_configurations`."""
    import matplotlib.ticker
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3D projection)
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from .shape_figure import _TUBE_COLOURS, _segments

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

    shapes = _backbones(robot, ws)
    backbones = [np.asarray(s.position) * 1e3 for _, s in shapes]
    # The frame: the tips, the drawn backbones and the base frame origin, a small margin.
    allp = np.vstack([p, np.zeros((1, 3))] + backbones)
    box_lo, box_hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.03 * (box_hi - box_lo) + 1.5
    box_lo, box_hi = box_lo - pad, box_hi + pad
    span = box_hi - box_lo
    # Each 2D panel as wide as its data at the common height (equal axes fill it), the 3D
    # panel as wide as its box looks from the default view (azimuth -60, elevation 30
    # degrees), with room for its labels: no blank bands beside the views.
    height = 4.6
    top_w, side_w = span[0] / span[1], span[0] / span[2]
    seen_w = 0.5 * span[0] + 0.87 * span[1]
    seen_h = 0.87 * span[2] + 0.5 * (0.87 * span[0] + 0.5 * span[1])
    ratios = [float(np.clip(1.4 * seen_w / seen_h, 0.5, 1.0)), max(0.45, top_w), max(0.3, side_w)]
    fig = Figure(figsize=(height * (sum(ratios) + 0.35) + 1.4, height + 1.3), layout="constrained")
    grid = fig.add_gridspec(1, 3, width_ratios=ratios)
    ax3 = fig.add_subplot(grid[0], projection="3d")
    views = [(fig.add_subplot(grid[1]), 0, 1, "top view (x-y)"), (fig.add_subplot(grid[2]), 0, 2, "side view (x-z)")]

    tubes = robot.spec.description.tubes
    od = np.array([t.outer_diameter for t in tubes])
    width = 1.0 + 2.5 * od / od.max() if od.max() > 0 else np.full(len(tubes), 2.0)

    def draw_robot(ax, axes):
        for k, ((name, shape), pts) in enumerate(zip(shapes, backbones)):
            home = k == 0
            for tube, run in _segments(shape, pts):
                ax.plot(*(run[:, a] for a in axes), color=_TUBE_COLOURS[tube % len(_TUBE_COLOURS)],
                        lw=width[tube] * (1.0 if home else 0.6), alpha=1.0 if home else 0.55,
                        solid_capstyle="round", gid=f"backbone {name} {robot.tube_names[tube]}", zorder=4)

    sc = ax3.scatter(p[ok, 0], p[ok, 1], p[ok, 2], c=ws.measure[ok], cmap="viridis", norm=norm, s=3,
                     gid="tips converged")
    if two.any():
        ax3.scatter(p[two, 0], p[two, 1], p[two, 2], color="darkorange", marker="+", s=14)
    if bad.any():
        ax3.scatter(p[bad, 0], p[bad, 1], p[bad, 2], color="red", marker="x", s=12)
    if failed.any():
        ax3.scatter(p[failed, 0], p[failed, 1], p[failed, 2], color="gray", marker=".", s=4)
    ax3.scatter([0], [0], [0], color="black", marker="^", s=50)
    draw_robot(ax3, (0, 1, 2))
    # The front plate (z = 0) the tubes leave, where the robot has one (seen edge-on from the side).
    plate = None
    if robot.core.front_plate:
        plate = max(5.0, 0.12 * float(max(span[0], span[1])))
        sq = np.array([[-plate, -plate, 0], [plate, -plate, 0], [plate, plate, 0], [-plate, plate, 0]])
        ax3.add_collection3d(Poly3DCollection([sq], facecolor="#404040", edgecolor="black", alpha=0.35))
    for setter, a, b in zip((ax3.set_xlim, ax3.set_ylim, ax3.set_zlim), box_lo, box_hi):
        setter(a, b)
    ax3.set_box_aspect(span, zoom=1.2)  # equal scale on the three axes
    ax3.set_xlabel("x [mm]", labelpad=2)
    ax3.set_ylabel("y [mm]", labelpad=2)
    ax3.set_zlabel("z [mm]", labelpad=2)
    ax3.tick_params(labelsize=7, pad=0)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
    names = "xyz"
    for ax, a, b, title in views:
        ax.scatter(p[ok, a], p[ok, b], c=ws.measure[ok], cmap="viridis", norm=norm, s=2, gid="tips converged")
        if two.any():
            ax.scatter(p[two, a], p[two, b], color="darkorange", marker="+", s=12)
        if bad.any():
            ax.scatter(p[bad, a], p[bad, b], color="red", marker="x", s=10)
        if failed.any():
            ax.scatter(p[failed, a], p[failed, b], color="gray", marker=".", s=3)
        ax.scatter([0], [0], color="black", marker="^", s=36, zorder=5)
        draw_robot(ax, (a, b))
        if plate is not None and b == 2:
            ax.plot([-plate, plate], [0, 0], color="#404040", lw=4, alpha=0.6, zorder=3)
        ax.set_xlim(box_lo[a], box_hi[a])
        ax.set_ylim(box_lo[b], box_hi[b])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(f"{names[a]} [mm]")
        ax.set_ylabel(f"{names[b]} [mm]")
        ax.set_title(title, fontsize=9)
        ax.grid(True, lw=0.3, alpha=0.6)
        ax.tick_params(labelsize=8)
    cbar = fig.colorbar(sc, ax=[v[0] for v in views], shrink=0.9, pad=0.01, aspect=30)
    cbar.set_label(label, fontsize=8)
    cbar.ax.tick_params(labelsize=7)

    # One legend for the three panels, under them: what the marks and the lines are.
    handles = [Line2D([], [], ls="", marker="o", ms=3, color=matplotlib.cm.viridis(0.8),
                      label=f"tip, unique stable solution ({ok.sum()})")]
    if two.any():
        handles.append(Line2D([], [], ls="", marker="+", ms=6, color="darkorange",
                              label=f"bistable: another stable solution, can snap ({two.sum()})"))
    if bad.any():
        handles.append(Line2D([], [], ls="", marker="x", ms=5, color="red", label=f"unstable solution ({bad.sum()})"))
    if failed.any():
        handles.append(Line2D([], [], ls="", marker=".", ms=4, color="gray",
                              label=f"Newton did not converge ({failed.sum()})"))
    handles.append(Line2D([], [], ls="", marker="^", ms=6, color="black", label="base frame origin"))
    for tube, name in enumerate(robot.tube_names):
        handles.append(Line2D([], [], color=_TUBE_COLOURS[tube % len(_TUBE_COLOURS)], lw=width[tube],
                              label=f"{name} (OD {od[tube] * 1e3:.2f} mm)"))
    if plate is not None:
        handles.append(Line2D([], [], color="#404040", lw=4, alpha=0.6, label="front plate"))
    if shapes and shapes[0][0] == "home":
        handles.append(Line2D([], [], color="black", lw=2.0, label="backbone at the home joints"))
    others = [name.replace("tip farthest in ", "") for name, _ in shapes if name != "home"]
    if others:
        handles.append(Line2D([], [], color="black", lw=1.2, alpha=0.55,
                              label=f"backbone at the samples whose tips are farthest in {' and '.join(others)}"))
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 5), fontsize=7, frameon=False)
    fig.suptitle(f"{robot.name}: tips of {len(p)} random joint vectors (exact FK), and the robot", fontsize=10)
    return fig


def plot_workspace(path, robot, ws: Workspace) -> None:
    """Writes :func:`workspace_figure` to `path`: .png (110 dpi), .pdf or .svg by its suffix."""
    from ..io.atomic import atomic_savefig

    atomic_savefig(workspace_figure(robot, ws), path, dpi=110)
