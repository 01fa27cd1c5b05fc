"""Phantom anatomy for tests, demos and benchmarks: closed triangle meshes (vertices in m,
triangles as vertex indices) of simple shapes a robot can work in or around.

- :func:`lumen_mesh`: a tube of given radius around a centreline (a lumen: ``side: inside``),
  closed by flat caps; :func:`robot_lumen` takes the centreline from a robot's own
  backbone at some joints, so that the robot fits in it there; :func:`motion_lumen` around
  one backbone wide enough for a motion, opening past the tip into a sac (where a die
  hangs: beads at the lumen's end).
- :func:`box_mesh` (a chamber, or a block) and :func:`cylinder_mesh` (a post), closed.

``tools/make_phantom.py`` writes them as STL files with a scene file around them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["backbone_points", "box_mesh", "cylinder_mesh", "lumen_mesh", "motion_lumen", "robot_lumen", "write_stl"]


def _frames(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit tangents and two normals along a polyline (parallel transport: no twist)."""
    d = np.gradient(points, axis=0)
    t = d / np.linalg.norm(d, axis=1, keepdims=True)
    a = np.array([1.0, 0.0, 0.0]) if abs(t[0, 0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    n = [np.cross(t[0], a)]
    n[0] /= np.linalg.norm(n[0])
    for k in range(1, len(t)):
        v = n[-1] - np.dot(n[-1], t[k]) * t[k]
        n.append(v / np.linalg.norm(v))
    n = np.array(n)
    return t, n, np.cross(t, n)


def lumen_mesh(centreline, radius, segments: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """A closed tube of `radius` (m; a number or one per centreline point) around the
    centreline (N x 3, m, N >= 2, its points spaced well above zero), `segments` around,
    closed by a fan at each end. Returns (vertices, triangles), outward-wound."""
    c = np.asarray(centreline, dtype=float)
    if c.ndim != 2 or c.shape[1] != 3 or len(c) < 2:
        raise ValueError("centreline must be N x 3 with N >= 2")
    r = np.broadcast_to(np.asarray(radius, dtype=float), (len(c),))
    t, n, b = _frames(c)
    ang = 2 * np.pi * np.arange(segments) / segments
    ring = np.cos(ang)[None, :, None] * n[:, None, :] + np.sin(ang)[None, :, None] * b[:, None, :]
    v = (c[:, None, :] + r[:, None, None] * ring).reshape(-1, 3)
    tris = []
    m = segments
    for k in range(len(c) - 1):
        for j in range(m):
            a0, a1 = k * m + j, k * m + (j + 1) % m
            tris += [[a0, a1, a1 + m], [a0, a1 + m, a0 + m]]
    c0, c1 = len(v), len(v) + 1
    last = (len(c) - 1) * m
    for j in range(m):
        tris += [[c0, (j + 1) % m, j], [c1, last + j, last + (j + 1) % m]]
    v = np.vstack([v, c[0], c[-1]])
    return _outward(v, np.array(tris, dtype=np.int64))


def robot_lumen(robot, joints, radius, *, start: float = -0.01, beyond: float = 0.01, spacing: float = 0.002,
                segments: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """A lumen around `robot`'s backbone at `joints` (its centreline), of `radius` (m),
    from `start` m before the backbone's first point (along its first tangent) to `beyond`
    m past the tip (along the tip tangent), sampled every `spacing` m."""
    s_max = float(robot.shape(joints, num=2).s[-1])
    p = np.asarray(robot.shape(joints, num=max(2, int(np.ceil(s_max / spacing)) + 1)).position)
    t0 = p[1] - p[0]
    t0 /= np.linalg.norm(t0)
    t1 = p[-1] - p[-2]
    t1 /= np.linalg.norm(t1)
    before = [p[0] + t0 * x for x in np.arange(start, 0.0, spacing)] if start < 0 else []
    after = [p[-1] + t1 * x for x in np.arange(spacing, beyond + 1e-12, spacing)] if beyond > 0 else []
    centre = np.vstack([np.array(before).reshape(-1, 3), p, np.array(after).reshape(-1, 3)])
    return lumen_mesh(centre, radius, segments)


def backbone_points(robot, joints, spacing: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """Points of `robot`'s backbone at `joints` every `spacing` m, and the outer radius of
    the outermost tube at each (m)."""
    s_max = float(robot.shape(joints, num=2).s[-1])
    shape = robot.shape(joints, num=max(2, int(np.ceil(s_max / spacing)) + 1))
    radii = np.array([0.5 * t.outer_diameter for t in robot.spec.description.tubes])
    present = np.asarray(shape.present)
    return np.asarray(shape.position), np.array([radii[row].max() if row.any() else 0.0 for row in present])


def motion_lumen(robot, centre_joints, motion, *, pad: float = 0.002, min_radius: float = 0.003,
                 sac=None, start: float = -0.01, spacing: float = 0.002, segments: int = 48):
    """A lumen of varying radius around `robot`'s backbone at `centre_joints` that holds
    the robot's backbone at every joint vector of `motion` (rows): at each centreline
    point the radius is the farthest any of their tube surfaces comes (nearest centreline
    point, plus its tube's radius) plus `pad`, at least `min_radius`, smoothed over 10 mm.
    `sac` = (radius, offset): past the tip the lumen opens into a sac of that radius
    centred `offset` m along the tip's tangent (where a die hangs). Returns (vertices,
    triangles, the sac's centre or the tip)."""
    p, _ = backbone_points(robot, centre_joints, spacing)
    need = np.zeros(len(p))
    for q in np.atleast_2d(motion):
        b, r = backbone_points(robot, q, spacing / 2)
        d = np.linalg.norm(b[:, None, :] - p[None, :, :], axis=2)
        i = d.argmin(axis=1)
        np.maximum.at(need, i, d[np.arange(len(b)), i] + r)
    width = max(1, int(round(0.005 / spacing)))
    smooth = np.array([need[max(0, k - width):k + width + 1].max() for k in range(len(need))])
    radius = np.maximum(smooth + pad, min_radius)
    t0 = (p[1] - p[0]) / np.linalg.norm(p[1] - p[0])
    t1 = np.asarray(robot.fk(centre_joints).tangent, dtype=float)  # the tip's own: a die placed along it fits
    before = np.array([p[0] + t0 * x for x in np.arange(start, 0.0, spacing)]).reshape(-1, 3)
    if sac is None:
        x = np.arange(spacing, 0.01 + 1e-12, spacing)
        r_after = np.full(len(x), radius[-1])
        end = p[-1]
    else:
        sac_radius, offset = sac
        far = offset + sac_radius
        x = np.arange(spacing, far - 0.05 * sac_radius, spacing)
        sphere = np.sqrt(np.maximum(sac_radius ** 2 - (x - offset) ** 2, 0.0))
        r_after = np.where(x < offset, np.maximum(radius[-1], sphere), np.maximum(sphere, 0.1 * sac_radius))
        end = p[-1] + t1 * offset
    centre = np.vstack([before, p, p[-1] + t1 * x[:, None]])
    radii = np.concatenate([np.full(len(before), radius[0]), radius, r_after])
    v, t = lumen_mesh(centre, radii, segments)
    return v, t, end


def box_mesh(lower, upper) -> tuple[np.ndarray, np.ndarray]:
    """The box [lower, upper] (m), 12 triangles, outward-wound."""
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    v = np.array([[hi[0] if k & 1 else lo[0], hi[1] if k & 2 else lo[1], hi[2] if k & 4 else lo[2]]
                  for k in range(8)])
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    t = [[a, b, c] for a, b, c, _ in quads] + [[a, c, d] for a, _, c, d in quads]
    return _outward(v, np.array(t, dtype=np.int64))


def cylinder_mesh(base, top, radius, segments: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder (a post) from `base` to `top` (m) of `radius`, outward-wound."""
    return lumen_mesh(np.array([base, top], dtype=float), radius, segments)


def _outward(v: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The triangles turned so that the enclosed volume is positive."""
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    if np.einsum("ij,ij->i", a, np.cross(b, c)).sum() < 0:
        t = t[:, [0, 2, 1]]
    return v, t


def write_stl(path, vertices, triangles, units: str = "mm") -> None:
    """Writes a binary STL (trimesh) in `units` (``mm``: the vertices, in m, times 1000)."""
    import trimesh

    scale = {"mm": 1e3, "m": 1.0}[units]
    trimesh.Trimesh(np.asarray(vertices) * scale, np.asarray(triangles), process=False).export(str(path))
