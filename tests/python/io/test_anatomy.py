"""Anatomy in scene files: meshes read with trimesh, units and pose applied, every
bad mesh refused in one line (docs/scene-format.md)."""

import struct

import numpy as np
import pytest
import trimesh

from ctrkit.errors import SceneError
from ctrkit.io.anatomy import MAX_TRIANGLES, load_anatomy
from ctrkit.io.scene_file import load_scene


def lumen(radius=5.0, length=100.0):
    """A closed straight lumen along z from 0 (mm): trimesh's cylinder, moved up."""
    m = trimesh.creation.cylinder(radius=radius, height=length, sections=32)
    m.apply_translation([0, 0, length / 2])
    return m


def write_scene(tmp_path, body: str, name="scene.yaml"):
    p = tmp_path / name
    p.write_text(body)
    return p


def scene_with(tmp_path, mesh_name, units="mm", side="inside", extra=""):
    return write_scene(tmp_path, f"anatomy:\n  - {{mesh: {mesh_name}, units: {units}, side: {side}}}\n"
                                 f"clearance: 0.0003\n{extra}")


@pytest.mark.parametrize("suffix", ["stl", "obj", "ply"])
def test_reads_each_format_in_mm_and_posed(tmp_path, suffix):
    lumen().export(tmp_path / f"vessel.{suffix}")
    p = write_scene(tmp_path, f"anatomy:\n  - mesh: vessel.{suffix}\n    units: mm\n    side: inside\n"
                              "    pose: {position: [0.01, 0, 0], rotation: [[0, -1, 0], [1, 0, 0], [0, 0, 1]]}\n"
                              "clearance: 0.0003\n")
    scene = load_scene(p)
    assert scene.dice == () and scene.clearance == 0.0003 and scene.anatomy[0].side == "inside"
    a = load_anatomy(scene)
    assert a.num_meshes == 1
    # The lumen's axis is at x = 10 mm in the base frame: 5 mm (the facets' apothem) inside.
    d = a.exact(np.array([[0.01, 0.0, 0.05], [0.0, 0.0, 0.05]]))["distance"]
    assert d[0] == pytest.approx(0.005 * np.cos(np.pi / 32), abs=1e-9)
    assert d[1] < 0  # the base origin is outside this lumen


def test_units_m_and_the_grid(tmp_path):
    m = lumen()
    m.apply_scale(1e-3)
    m.export(tmp_path / "vessel.stl")
    a = load_anatomy(load_scene(scene_with(tmp_path, "vessel.stl", units="m")), grid=True, threads=1)
    info = a.field_info()
    assert info["built"] and info["fine_bricks"] > 0
    f = a.field(np.array([[0.0, 0.001, 0.05]]))["distance"][0]
    e = a.exact(np.array([[0.0, 0.001, 0.05]]))["distance"][0]
    assert abs(f - e) < 0.5 * 0.0005


def test_an_obstacle_may_be_open(tmp_path):
    m = trimesh.creation.box([10, 10, 10])
    m.update_faces(np.arange(len(m.faces)) > 1)  # one side off
    m.export(tmp_path / "post.stl")
    a = load_anatomy(load_scene(scene_with(tmp_path, "post.stl", side="outside")))
    assert a.exact(np.array([[0.0, 0.0, 0.02]]))["distance"][0] == pytest.approx(0.015, abs=1e-12)


def refusal(tmp_path, scene_path):
    with pytest.raises(SceneError) as e:
        load_anatomy(load_scene(scene_path))
    message = str(e.value)
    assert "\n" not in message
    return message


def test_each_bad_mesh_is_refused_in_one_line(tmp_path):
    # Open where side: inside needs a closed surface.
    m = lumen()
    m.update_faces(np.arange(len(m.faces)) > 0)
    m.export(tmp_path / "open.stl")
    msg = refusal(tmp_path, scene_with(tmp_path, "open.stl"))
    assert msg.startswith(f"{tmp_path}/scene.yaml: anatomy[1] mesh 'open.stl': the surface is open: ")
    assert "side: inside needs a closed surface" in msg
    # NaN.
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv 10 0 0\nv nan 10 0\nv 0 0 10\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    msg = refusal(tmp_path, scene_with(tmp_path, "nan.obj", side="outside"))
    assert msg.endswith("anatomy[1] mesh 'nan.obj': vertex 2 has a non-finite coordinate (nan)")
    # Degenerate: three corners on a line.
    (tmp_path / "flat.obj").write_text("v 0 0 0\nv 10 0 0\nv 20 0 0\nv 0 10 0\nf 1 2 3\nf 1 2 4\n")
    assert "triangle 0 is degenerate (zero area" in refusal(tmp_path, scene_with(tmp_path, "flat.obj", side="outside"))
    # Wrong units: a lumen written in mm declared as m is 100 m long.
    lumen().export(tmp_path / "mm.stl")
    msg = refusal(tmp_path, scene_with(tmp_path, "mm.stl", units="m"))
    assert "the mesh is 1e+05 mm across" in msg and "check its units (m or mm)" in msg
    # Missing file (the C++ reader says so).
    with pytest.raises(SceneError, match=r"anatomy\[1\] mesh: no such file 'gone.stl' \(looked for .*/gone.stl\)$"):
        load_scene(scene_with(tmp_path, "gone.stl"))
    # Not a mesh.
    (tmp_path / "junk.ply").write_bytes(b"\x00\x01junk" * 100)
    assert "anatomy[1] mesh 'junk.ply': " in refusal(tmp_path, scene_with(tmp_path, "junk.ply"))


def test_ten_million_triangles_are_refused_from_the_header(tmp_path):
    # A binary STL declaring 10 M triangles, as a sparse file: refused from its
    # header, before anything is read or allocated.
    p = tmp_path / "huge.stl"
    with open(p, "wb") as f:
        f.write(b"\0" * 80 + struct.pack("<I", 10_000_000))
        f.truncate(84 + 50 * 10_000_000)
    msg = refusal(tmp_path, scene_with(tmp_path, "huge.stl"))
    assert msg.endswith(f"anatomy[1] mesh 'huge.stl': 10000000 triangles, more than the budget of {MAX_TRIANGLES} "
                        "(simplify the mesh, e.g. decimate it)")
    q = tmp_path / "huge.ply"
    q.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                 "element face 10000000\nproperty list uchar int vertex_indices\nend_header\n")
    assert "10000000 triangles, more than the budget" in refusal(tmp_path, scene_with(tmp_path, "huge.ply"))


def test_scene_round_trips_its_anatomy(tmp_path):
    lumen().export(tmp_path / "vessel.stl")
    scene = load_scene(scene_with(tmp_path, "vessel.stl"))
    again = write_scene(tmp_path, scene.to_yaml(), "again.yaml")
    back = load_scene(again)
    assert back.anatomy[0].mesh == "vessel.stl" and back.anatomy[0].units == "mm" and back.clearance == 0.0003
