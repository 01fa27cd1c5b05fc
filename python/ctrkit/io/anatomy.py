"""The anatomy of a scene: its meshes (STL, OBJ or PLY, read with trimesh) in the
robot's base frame, checked and turned into the C++ ``Anatomy`` (exact distances,
and the distance grid of the loop). docs/scene-format.md and docs/clearance.md.

What is refused, each in one line naming the scene file, the mesh and the value:
a missing or unreadable file; a file over :data:`MAX_MESH_BYTES`; more triangles
than :data:`MAX_TRIANGLES` (read from the file's header where it has one, before
the mesh is loaded); and, checked in C++ (``ctrkit::AnatomyMesh``): non-finite
or degenerate triangles, an open surface where ``side: inside`` needs a closed
one, a size that its ``units`` make absurd for a robot (outside 1 mm to 2 m).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from .. import _core
from ..errors import SceneError

__all__ = ["MAX_MESH_BYTES", "MAX_TRIANGLES", "AnatomyEntry", "MeshData", "load_anatomy", "read_mesh"]

#: Triangles one mesh may have (``ctrkit::MeshLimits``).
MAX_TRIANGLES = int(_core.MESH_MAX_TRIANGLES)
#: Largest mesh file read, bytes (a binary STL of MAX_TRIANGLES is 50 MB).
MAX_MESH_BYTES = 256 * 2 ** 20


@dataclass(frozen=True)
class AnatomyEntry:
    """One ``anatomy:`` item of a scene file."""
    mesh: str         #: the file as the scene names it
    path: Path        #: resolved against the scene file's folder
    units: str        #: "m" or "mm"
    scale: float      #: m per mesh unit
    side: str         #: "inside" (a lumen the robot works in) or "outside" (an obstacle)
    position: np.ndarray  #: the mesh frame's origin in the base frame, m
    rotation: np.ndarray  #: the mesh frame in the base frame (3 x 3)

    def to_dict(self) -> dict:
        """The entry as scene-file YAML data."""
        d = {"mesh": self.mesh, "units": self.units, "side": self.side}
        if np.any(self.position != 0) or np.any(self.rotation != np.eye(3)):
            d["pose"] = {"position": [float(v) for v in self.position],
                         "rotation": [[float(v) for v in row] for row in self.rotation]}
        return d


@dataclass(frozen=True)
class MeshData:
    """A mesh as read: vertices (N x 3, the file's units) and triangles (M x 3)."""
    vertices: np.ndarray
    triangles: np.ndarray


def _declared_triangles(path: Path, size: int) -> Optional[int]:
    """The triangle count a binary STL or a PLY header declares (None otherwise)."""
    suffix = path.suffix.lower()
    with open(path, "rb") as f:
        if suffix == ".stl":
            head = f.read(84)
            if len(head) == 84 and 84 + 50 * struct.unpack("<I", head[80:84])[0] == size:
                return struct.unpack("<I", head[80:84])[0]
        elif suffix == ".ply":
            header = f.read(65536).split(b"end_header", 1)[0]
            for line in header.splitlines():
                words = line.split()
                if len(words) == 3 and words[0] == b"element" and words[1] == b"face" and words[2].isdigit():
                    return int(words[2])
    return None


def _counted_triangles(path: Path) -> Optional[int]:
    """The faces of an ASCII STL or an OBJ, counted in its text (None for others)."""
    suffix = path.suffix.lower()
    if suffix not in (".stl", ".obj"):
        return None
    text = path.read_bytes()
    if suffix == ".stl":
        return text.count(b"endfacet")
    return text.count(b"\nf ") + (1 if text.startswith(b"f ") else 0)


def read_mesh(path, what: str) -> MeshData:
    """Reads an STL, OBJ or PLY file with trimesh (no processing: the checks see the
    file's own triangles). ``what`` starts every message (SceneError)."""
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"{what}: no such file ({path})")
    size = path.stat().st_size

    def too_many(count):
        if count is not None and count > MAX_TRIANGLES:
            raise SceneError(f"{what}: {count} triangles, more than the budget of {MAX_TRIANGLES} "
                             "(simplify the mesh, e.g. decimate it)")

    too_many(_declared_triangles(path, size))  # from the header: nothing else read
    if size > MAX_MESH_BYTES:
        raise SceneError(f"{what}: the file is {size / 2 ** 20:.0f} MiB, more than the {MAX_MESH_BYTES // 2 ** 20} MiB "
                         "a mesh may be (simplify the mesh, e.g. decimate it)")
    if _declared_triangles(path, size) is None:
        too_many(_counted_triangles(path))
    import trimesh  # a run-time dependency (installed with viser); imported only when a mesh is read

    try:
        mesh = trimesh.load(str(path), file_type=path.suffix.lower()[1:], process=False, force="mesh")
    except Exception as exc:  # trimesh raises many kinds for a corrupt file
        raise SceneError(f"{what}: cannot be read as {path.suffix.lower()[1:].upper()} "
                         f"({type(exc).__name__}: {' '.join(str(exc).split())[:120]})") from None
    vertices = np.ascontiguousarray(getattr(mesh, "vertices", np.zeros((0, 3))), dtype=float).reshape(-1, 3)
    faces = np.ascontiguousarray(getattr(mesh, "faces", np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
    return MeshData(vertices, faces)


def load_anatomy(scene, *, grid: bool = False, spacing: float = 5e-4, band: float = 3e-3,
                 threads: int = 0) -> "_core.Anatomy":
    """The C++ ``Anatomy`` of a scene's meshes in the base frame (m): each read,
    scaled by its units, posed, and checked. ``grid``: also build the distance grid
    (the loop's; ``spacing`` and ``band`` in m, docs/clearance.md). A scene without
    anatomy is a SceneError."""
    if not scene.anatomy:
        raise SceneError(f"{scene.source or scene.name}: the scene has no anatomy")
    anatomy = _core.Anatomy()
    for k, entry in enumerate(scene.anatomy, start=1):
        what = f"{scene.source or scene.name}: anatomy[{k}] mesh '{entry.mesh}'"
        data = read_mesh(entry.path, what)
        v = data.vertices * entry.scale
        with np.errstate(invalid="ignore", over="ignore"):
            v = np.ascontiguousarray(v @ entry.rotation.T + entry.position)
        try:
            anatomy.add(_core.AnatomyMesh(what, v, data.triangles, entry.side))
        except _core.AnatomyError as exc:
            raise SceneError(str(exc)) from None
    if grid:
        try:
            anatomy.build_field(spacing, band, threads)
        except ValueError as exc:
            raise SceneError(f"{scene.source or scene.name}: anatomy: {exc}") from None
    return anatomy
