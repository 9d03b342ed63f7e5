"""Terrain: seeded, sized as configured, and `height()` agrees with the mesh it writes."""

from __future__ import annotations

import numpy as np
import pytest

from nauts_drake.spec.world import FlatTerrain, RoughTerrain
from nauts_drake.world.terrain import MakeHeightfield, WriteHeightfieldObj

SMALL = RoughTerrain(size_x=6.0, size_y=4.0, center=[0.0, 0.0], resolution=0.25,
                     bump_amplitude=0.15, wavelengths=[1.0, 2.0], flat_radius=0.5)


def _parse_obj(text):
    verts, faces = [], []
    for line in text.splitlines():
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:]])
        elif line.startswith("f "):
            faces.append([int(tok.split("//")[0]) - 1 for tok in line.split()[1:]])
    return np.array(verts), np.array(faces)


def test_same_seed_same_field_different_seed_different_field():
    a, b, c = (MakeHeightfield(SMALL, s) for s in (3, 3, 4))
    assert np.array_equal(a.z, b.z)
    assert np.max(np.abs(a.z - c.z)) > 0.02


def test_amplitude_and_level_start():
    field = MakeHeightfield(SMALL, 1)
    assert np.max(np.abs(field.z)) == pytest.approx(0.15, abs=0.02)
    assert abs(field.height(0.0, 0.0)) < 1e-9  # level inside flat_radius around the start
    assert field.triangle_count() == 2 * 24 * 16


def test_height_interpolates_on_the_mesh_triangles():
    field = MakeHeightfield(SMALL, 2)
    verts, faces = _parse_obj(field.to_obj())
    rng = np.random.default_rng(0)
    for face in faces[rng.choice(len(faces), 200, replace=False)]:
        w = rng.dirichlet([1.0, 1.0, 1.0])
        p = w @ verts[face]  # a random point on the triangle
        assert field.height(p[0], p[1]) == pytest.approx(p[2], abs=1e-3)  # OBJ has 4 decimals


def test_obj_faces_point_up_and_have_normals():
    field = MakeHeightfield(SMALL, 5)
    text = field.to_obj()
    assert text.count("\nvn ") == text.count("\nv ")
    verts, faces = _parse_obj(text)
    a, b, c = (verts[faces[:, k]] for k in range(3))
    assert np.all(np.cross(b - a, c - a)[:, 2] > 0)


def test_flat_terrain_is_flat():
    field = MakeHeightfield(FlatTerrain(size_x=10, size_y=10), 0)
    assert field.height(np.array([-4.0, 0.0, 4.9]), np.array([0.0, 3.0, -4.9])) == \
        pytest.approx([0.0, 0.0, 0.0])


def test_mesh_file_is_content_addressed(tmp_path):
    field = MakeHeightfield(SMALL, 1)
    first = WriteHeightfieldObj(field, tmp_path)
    again = WriteHeightfieldObj(MakeHeightfield(SMALL, 1), tmp_path)
    other = WriteHeightfieldObj(MakeHeightfield(SMALL, 2), tmp_path)
    assert first == again != other
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
