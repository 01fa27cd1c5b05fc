"""A figure of one configuration (``ctrkit shape -o FILE.png|.pdf|.svg``): the backbone
drawn tube by tube (each where it is the outermost, its width by its outer diameter),
the front plate or the base, and a scene's anatomy (semi-transparent) with the
closest approach between the tubes and it; a 3D view and a side view, in mm."""

from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = ["FIGURE_SUFFIXES", "plot_shape"]

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
# Triangles of the anatomy drawn at most (a segmentation of 10^5 triangles would make a
# vector figure of tens of MB): every k-th one beyond.
_MAX_DRAWN = 6000
_TUBE_COLOURS = ("#1f4e79", "#c55a11", "#548235", "#7030a0", "#bf9000", "#2e75b6", "#a5a5a5", "#843c0c")


def _segments(shape, points: np.ndarray):
    """(tube, points) runs of the backbone `points` (one per sample of `shape`) where
    that tube is the outermost present."""
    present = np.asarray(shape.present)
    owner = np.array([int(np.flatnonzero(row)[0]) if row.any() else -1 for row in present])
    runs, start = [], 0
    for k in range(1, len(owner) + 1):
        if k == len(owner) or owner[k] != owner[start]:
            if owner[start] >= 0:
                runs.append((owner[start], points[max(start - 1, 0):k]))  # joined to the run before
            start = k
    return runs


def plot_shape(path, robot, q, shape, *, anatomy=None, clearance=None, title: Optional[str] = None) -> None:
    """Writes the figure to `path` (.png at 300 dpi, .pdf or .svg). `anatomy`: a
    ``_core.Anatomy`` to draw; `clearance`: a :class:`~ctrkit.clearance.ClearanceReport`
    whose closest approach is drawn and labelled."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ..io.atomic import atomic_savefig

    tubes = robot.spec.description.tubes
    od = np.array([t.outer_diameter for t in tubes])
    width = 1.2 + 2.8 * od / od.max() if od.max() > 0 else np.full(len(tubes), 2.0)
    p = np.asarray(shape.position) * 1e3
    fig = plt.figure(figsize=(9, 5.6))
    grid = fig.add_gridspec(1, 2, width_ratios=(1.4, 1.0))
    ax3 = fig.add_subplot(grid[0], projection="3d")
    ax2 = fig.add_subplot(grid[1])
    points = [p, np.zeros((1, 3))]
    tri_v = None
    if anatomy is not None:
        tri_v = []
        for k in range(anatomy.num_meshes):
            m = anatomy.mesh(k)
            v, t = np.asarray(m.vertices()) * 1e3, np.asarray(m.triangles())
            step = max(1, int(np.ceil(len(t) / _MAX_DRAWN)))
            tri_v.append((m.side, v[t[::step]]))
            points.append(v)
        for side, tv in tri_v:
            colour = "#d98880" if side == "inside" else "#7f8c8d"
            ax3.add_collection3d(Poly3DCollection(tv, facecolor=colour, edgecolor="none", alpha=0.25))
            # Projected, the triangles overlap (a tube's front and back): faint each, darker
            # where the surface is seen edge-on, rasterised in a vector file.
            ax2.add_collection(PolyCollection(tv[:, :, [0, 2]], facecolor=colour, edgecolor="none", alpha=0.12,
                                              rasterized=True))
    seen = set()
    for tube, run in _segments(shape, p):
        label = None if tube in seen else f"{robot.tube_names[tube]} (OD {od[tube] * 1e3:.2f} mm)"
        seen.add(tube)
        colour = _TUBE_COLOURS[tube % len(_TUBE_COLOURS)]
        ax3.plot(run[:, 0], run[:, 1], run[:, 2], color=colour, lw=width[tube], solid_capstyle="round", label=label)
        ax2.plot(run[:, 0], run[:, 2], color=colour, lw=width[tube], solid_capstyle="round")
    # The plate (s = 0, z = 0) with a front plate; else the robot's base point.
    if robot.core.front_plate:
        half = max(5.0, 0.3 * float(np.ptp(p[:, :2], axis=0).max()))
        sq = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]])
        points.append(sq)
        ax3.add_collection3d(Poly3DCollection([sq], facecolor="#404040", edgecolor="black", alpha=0.35))
        ax2.plot([-half, half], [0, 0], color="#404040", lw=4, label="front plate")
    else:
        ax3.scatter(*p[0], color="black", marker="s", s=30, label="base (s = 0)")
        ax2.scatter(p[0, 0], p[0, 2], color="black", marker="s", s=30)
    ax3.scatter(*p[-1], color="black", marker="o", s=18, label="tip")
    ax2.scatter(p[-1, 0], p[-1, 2], color="black", marker="o", s=18)
    if clearance is not None and clearance.converged:
        a, b = clearance.surface_point * 1e3, clearance.anatomy_point * 1e3
        text = f"clearance {clearance.clearance * 1e3:.2f} mm"
        colour = "#c00000" if not clearance.meets else "#006100"
        ax3.plot(*np.c_[a, b], color=colour, lw=1.5, ls="--", label=text)
        ax2.plot([a[0], b[0]], [a[2], b[2]], color=colour, lw=1.5, ls="--")
        ax2.annotate(text, (b[0], b[2]), xytext=(8, 8), textcoords="offset points", fontsize=8, color=colour)
    allp = np.vstack(points)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    if tri_v is None:  # around the robot when there is no anatomy to frame it
        lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
    pad = 0.05 * float((hi - lo).max()) + 2.0
    lo, hi = lo - pad, hi + pad
    for setter, a, b in zip((ax3.set_xlim, ax3.set_ylim, ax3.set_zlim), lo, hi):
        setter(a, b)
    ax3.set_box_aspect(hi - lo)  # equal scale on the three axes
    ax2.set_xlim(lo[0], hi[0])
    ax2.set_ylim(lo[2], hi[2])
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(matplotlib.ticker.MaxNLocator(4))
    ax3.set_xlabel("x [mm]")
    ax3.set_ylabel("y [mm]")
    ax3.set_zlabel("z [mm]")
    ax3.legend(loc="upper left", fontsize=7, frameon=False)
    ax2.set_aspect("equal", adjustable="box")
    ax2.set_xlabel("x [mm]")
    ax2.set_ylabel("z [mm]")
    ax2.set_title("side view (x-z)", fontsize=9)
    ax2.grid(True, lw=0.3, alpha=0.5)
    joints = ", ".join(f"{n} {v:.3g}" for n, v in zip(robot.joint_names, q))
    fig.suptitle(title or f"{robot.name}: {joints}", fontsize=9)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=300)
    plt.close(fig)
