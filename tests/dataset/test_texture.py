"""Vertex colours of textured meshes (rio3d.dataset.texture), as real 3RScan meshes store
them: an OBJ with texture coordinates, its material library and a PNG."""

import numpy as np
import pytest
from PIL import Image

from rio3d.dataset.obj import read_obj
from rio3d.dataset.scan import MESH_FILE, MTL_FILE, Scan
from rio3d.dataset.texture import material_texture, mesh_vertex_colors, texture_vertex_colors
from rio3d.errors import DatasetError

# two triangles; vertices 0, 1 sample the left half of a 2 x 2 texture, 2 and 3 the right;
# vertex 4 is used by no face
OBJ = """mtllib mesh.refined.mtl
v 0 0 0
v 0 1 0
v 1 0 0
v 1 1 0
v 5 5 5
vt 0.25 0.25
vt 0.25 0.75
vt 0.75 0.25
vt 0.75 0.75
usemtl mat0
f 1/1 3/3 2/2
f 2/2 3/3 4/4
"""
MTL = "newmtl mat0\nKd 1 1 1\nmap_Kd mesh.refined_0.png\n"
# rows run down from the image's top; OBJ's v runs up from its bottom
TEX = np.array([[[0, 0, 255], [255, 255, 0]],      # top: v = 0.75
                [[255, 0, 0], [0, 255, 0]]], np.uint8)  # bottom: v = 0.25


def write_scan(folder, texture=True, mtl=True):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / MESH_FILE).write_text(OBJ)
    if mtl:
        (folder / MTL_FILE).write_text(MTL)
    if texture:
        Image.fromarray(TEX).save(folder / "mesh.refined_0.png")
    return folder


def test_vertices_take_their_texels_and_unused_ones_grey(tmp_path):
    mesh = read_obj(write_scan(tmp_path / "s") / MESH_FILE)
    c = texture_vertex_colors(mesh, TEX)
    np.testing.assert_array_equal(c, [[255, 0, 0], [0, 0, 255], [0, 255, 0], [255, 255, 0],
                                      [128, 128, 128]])


def test_a_vertex_shared_by_faces_takes_the_mean_of_its_corners(tmp_path):
    mesh = read_obj(write_scan(tmp_path / "s") / MESH_FILE)
    mesh.face_uvs = mesh.face_uvs.copy()
    mesh.face_uvs[1, 0] = 3  # vertex 2 (index 1) samples the top right texel in face 2
    c = texture_vertex_colors(mesh, TEX)
    np.testing.assert_array_equal(c[1], [128, 128, 128])  # mean of blue and yellow, rounded


def test_scan_vertex_colors_from_texture_from_the_obj_or_none(tmp_path):
    assert Scan(write_scan(tmp_path / "a")).vertex_colors[3].tolist() == [255, 255, 0]
    assert Scan(write_scan(tmp_path / "b", texture=False)).vertex_colors is None
    assert Scan(write_scan(tmp_path / "c", mtl=False)).vertex_colors is None
    d = tmp_path / "d"
    d.mkdir()
    (d / MESH_FILE).write_text("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n")
    np.testing.assert_array_equal(Scan(d).vertex_colors, np.eye(3) * 255)


def test_an_unreadable_texture_names_the_file(tmp_path):
    folder = write_scan(tmp_path / "s", texture=False)
    (folder / "mesh.refined_0.png").write_bytes(b"not a png")
    with pytest.raises(DatasetError, match=r"mesh\.refined_0\.png"):
        mesh_vertex_colors(read_obj(folder / MESH_FILE), folder)


def test_material_texture_picks_the_named_material(tmp_path):
    lib = tmp_path / "m.mtl"
    lib.write_text("newmtl a\nmap_Kd a.png\nnewmtl b\nmap_Kd -bm 1 b.png\n")
    assert material_texture(lib, "b") == tmp_path / "b.png"
    assert material_texture(lib, None) == tmp_path / "a.png"
    assert material_texture(tmp_path / "missing.mtl") is None
