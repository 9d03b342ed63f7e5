"""Triangle meshes for the world's geometry: building them, and writing them as OBJ files.

`ObjBuilder` gathers triangles grouped by material (each material a texture look) with vertex
normals (`vn`: Drake's VTK renderer needs them) and texture coordinates (`vt`, in [0, 1]: VTK
clamps, it does not repeat). `WriteObj` writes the OBJ, its MTL and the textures into a cache
folder under content-addressed names, atomically, so parallel processes agree on the files and
a reader never sees half a mesh.

Also here: the few shapes the obstacles and the grass are drawn with (a rock, a cylinder, a box)
and the world's cache folder.
"""

from __future__ import annotations

import dataclasses as dc
import functools
import hashlib
import io
import os
from pathlib import Path

import numpy as np

from nauts_drake.io import AtomicWriteBytes, AtomicWriteText
from nauts_drake.world.textures import TEXTURE_SIZE, TiledTexture, WritePng


def WorldCacheDir(cache_dir: Path | None = None, kind: str = "terrain") -> Path:
    """`cache_dir` if given, else $NAUTS_DRAKE_CACHE (or ~/.cache/nauts-drake) / `kind`."""
    if cache_dir:
        return Path(cache_dir)
    root = os.environ.get("NAUTS_DRAKE_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "nauts-drake")
    return Path(root) / kind


@dc.dataclass
class _Part:
    vertices: list[np.ndarray] = dc.field(default_factory=list)
    normals: list[np.ndarray] = dc.field(default_factory=list)
    uvs: list[np.ndarray] = dc.field(default_factory=list)
    faces: list[np.ndarray] = dc.field(default_factory=list)
    count: int = 0


class ObjBuilder:
    """Triangles grouped by material; each material is a texture look (or a plain colour)."""

    def __init__(self):
        self._parts: dict[str, _Part] = {}

    def Add(self, material: str, vertices: np.ndarray, faces: np.ndarray,
            normals: np.ndarray | None = None, uvs: np.ndarray | None = None) -> None:
        """Appends a mesh: vertices (n, 3) in the OBJ's frame, faces (m, 3) 0-based and
        counter-clockwise seen from outside, normals (n, 3) (default: area-weighted from the
        faces), uvs (n, 2) in [0, 1] (default: 0)."""
        vertices = np.asarray(vertices, float).reshape(-1, 3)
        faces = np.asarray(faces, int).reshape(-1, 3)
        if len(faces) == 0:
            return
        if normals is None:
            normals = VertexNormals(vertices, faces)
        if uvs is None:
            uvs = np.zeros((len(vertices), 2))
        part = self._parts.setdefault(material, _Part())
        part.vertices.append(vertices)
        part.normals.append(np.asarray(normals, float).reshape(-1, 3))
        part.uvs.append(np.clip(np.asarray(uvs, float).reshape(-1, 2), 0.0, 1.0))
        part.faces.append(faces + part.count)
        part.count += len(vertices)

    @property
    def materials(self) -> tuple[str, ...]:
        return tuple(self._parts)

    def empty(self) -> bool:
        return not self._parts

    def triangle_count(self) -> int:
        return sum(sum(len(f) for f in p.faces) for p in self._parts.values())

    def Digest(self) -> str:
        """A content hash of the mesh (its arrays, not its text: formatting 10^5 rows to hash
        them cost about 1.2 s of a tall_grass build)."""
        digest = hashlib.sha256(b"obj-v1")
        for material, part in self._parts.items():
            digest.update(material.encode() + b"\0")
            for arrays in (part.vertices, part.normals, part.uvs, part.faces):
                digest.update(np.ascontiguousarray(np.concatenate(arrays)).tobytes())
        return digest.hexdigest()

    def ToText(self, mtl_name: str | None) -> str:
        """The OBJ text (`usemtl` per material when `mtl_name` is given)."""
        out = io.StringIO()
        out.write("# nauts-drake world mesh\n")
        if mtl_name:
            out.write(f"mtllib {mtl_name}\n")
        offset = 1
        for material, part in self._parts.items():
            v = np.concatenate(part.vertices)
            n = np.concatenate(part.normals)
            t = np.concatenate(part.uvs)
            f = np.concatenate(part.faces) + offset
            _write_rows(out, "v", v, "%.3f")
            _write_rows(out, "vn", n, "%.3f")
            _write_rows(out, "vt", t, "%.3f")
            if mtl_name:
                out.write(f"usemtl {material}\n")
            _write_rows(out, "f", np.repeat(f, 3, axis=1), "%d/%d/%d", per_column=3)
            offset += len(v)
        return out.getvalue()


def _write_rows(out: io.StringIO, tag: str, rows: np.ndarray, fmt: str,
                per_column: int = 1) -> None:
    """`tag` and the row's values in `fmt` (each of `per_column` values), one line per row.
    One `%` over every row at once: the same text as formatting row by row, in half the time
    (a new tall_grass world's meshes: 0.57 s against 1.25 s, benchmarks/build_cost.py)."""
    if len(rows) == 0:
        return
    line = tag + (" " + fmt) * (rows.shape[1] // per_column) + "\n"
    out.write((line * len(rows)) % tuple(rows.ravel().tolist()))


def WriteObj(builder: ObjBuilder, stem: str, cache_dir: Path,
             colors: dict[str, tuple[float, float, float]] | None = None,
             texture_size: int = TEXTURE_SIZE, texture_repeats: int = 1) -> Path:
    """Writes the mesh (with an MTL and one PNG per textured material) into `cache_dir`.

    Materials named in `colors` get that plain diffuse colour; every other material is a texture
    look: its pattern repeated `texture_repeats` times each way over [0, 1] of texture
    coordinates, in a `texture_size` pixels square image. Returns the OBJ's path,
    `{stem}_{hash}.obj`; the hash covers the mesh, the MTL and (by their names) the textures.
    """
    colors = colors or {}
    cache_dir = Path(cache_dir)
    mtl_lines = []
    for material in builder.materials:
        mtl_lines.append(f"newmtl {material}\nKa 0.25 0.25 0.25\nKs 0 0 0\n")
        if material in colors:
            r, g, b = colors[material]
            mtl_lines.append(f"Kd {r:.4f} {g:.4f} {b:.4f}\n")
        else:
            png = TexturePath(material, cache_dir, texture_size, texture_repeats)
            mtl_lines.append(f"Kd 1 1 1\nmap_Kd {png.name}\n")
    mtl_text = "".join(mtl_lines)
    digest = hashlib.sha256((builder.Digest() + mtl_text).encode()).hexdigest()[:16]
    name = f"{stem}_{digest}"
    obj_path = cache_dir / f"{name}.obj"
    if not obj_path.exists():
        AtomicWriteText(cache_dir / f"{name}.mtl", mtl_text)
        AtomicWriteText(obj_path, builder.ToText(mtl_name=f"{name}.mtl"))
    return obj_path


def TexturePath(look: str, cache_dir: Path, size: int = TEXTURE_SIZE, repeats: int = 1) -> Path:
    """The PNG of a look (its pattern repeated `repeats` x `repeats` in a `size` px square) in
    `cache_dir`, written once (content-addressed)."""
    data = _png_bytes(look, size, repeats)
    path = Path(cache_dir) / f"tex_{look}_{hashlib.sha256(data).hexdigest()[:12]}.png"
    if not path.exists():
        AtomicWriteBytes(path, data)
    return path


@functools.cache
def _png_bytes(look: str, size: int, repeats: int) -> bytes:
    return WritePng(None, TiledTexture(look, size, repeats))


def VertexNormals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted vertex normals (unit; +z where a vertex has no face)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    face_n = np.cross(b - a, c - a)
    n = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(n, faces[:, k], face_n)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 1e-12, n / np.maximum(length, 1e-12), np.array([0.0, 0.0, 1.0]))
    return n


# --- Shapes ---------------------------------------------------------------------------------


@functools.cache
def _icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t),
         (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
         (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
         (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    faces = f
    for _ in range(subdivisions):
        midpoints: dict[tuple[int, int], int] = {}
        new_faces = []
        for a, b, c in faces:
            corners = []
            for i, j in ((a, b), (b, c), (c, a)):
                key = (min(i, j), max(i, j))
                if key not in midpoints:
                    p = verts[i] + verts[j]
                    verts.append(p / np.linalg.norm(p))
                    midpoints[key] = len(verts) - 1
                corners.append(midpoints[key])
            ab, bc, ca = corners
            new_faces += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = new_faces
    return np.array(verts), np.array(faces)


def RockMesh(semi_axes: np.ndarray, rng: np.random.Generator,
             roughness: float = 0.12) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A lumpy ellipsoid in its own frame: (vertices, faces, uvs). The lumps push the surface in
    and out by up to `roughness` of the radius (the collision shape is the plain ellipsoid)."""
    unit, faces = _icosphere(2)
    lumps = np.zeros(len(unit))
    for _ in range(5):
        d = rng.standard_normal(3)
        d /= np.linalg.norm(d)
        lumps += rng.uniform(-1, 1) * np.exp(-4.0 * (1 - unit @ d))
    lumps = roughness * lumps / max(np.max(np.abs(lumps)), 1e-9)
    vertices = unit * (1.0 + lumps)[:, None] * np.asarray(semi_axes, float)[None, :]
    uvs = np.stack([0.5 + np.arctan2(unit[:, 1], unit[:, 0]) / (2 * np.pi),
                    0.5 + 0.5 * unit[:, 2]], axis=1)
    return vertices, faces, uvs


def CylinderMesh(radius: float, length: float, segments: int = 12,
                 caps: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A cylinder along its own z, centred: (vertices, faces, normals, uvs); u goes round,
    v along the axis."""
    angles = np.linspace(0.0, 2 * np.pi, segments + 1)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    bottom = np.column_stack([radius * ring, np.full(segments + 1, -length / 2)])
    top = np.column_stack([radius * ring, np.full(segments + 1, length / 2)])
    vertices = [bottom, top]
    normals = [np.column_stack([ring, np.zeros(segments + 1)])] * 2
    uvs = [np.column_stack([angles / (2 * np.pi), np.zeros(segments + 1)]),
           np.column_stack([angles / (2 * np.pi), np.ones(segments + 1)])]
    k = np.arange(segments)
    n = segments + 1
    faces = [np.stack([k, k + 1, n + k + 1], 1), np.stack([k, n + k + 1, n + k], 1)]
    if caps:
        for sign, z in ((-1, -length / 2), (1, length / 2)):
            base = sum(len(v) for v in vertices)
            vertices.append(np.vstack([[0.0, 0.0, z], np.column_stack(
                [radius * ring[:-1], np.full(segments, z)])]))
            normals.append(np.tile([0.0, 0.0, sign], (segments + 1, 1)))
            uvs.append(np.vstack([[0.5, 0.5], 0.5 + 0.5 * ring[:-1]]))
            j = np.arange(segments)
            rim = base + 1 + j
            rim_next = base + 1 + (j + 1) % segments
            centre = np.full(segments, base)
            faces.append(np.stack([centre, rim_next, rim], 1) if sign < 0
                         else np.stack([centre, rim, rim_next], 1))
    return (np.concatenate(vertices), np.concatenate(faces), np.concatenate(normals),
            np.concatenate(uvs))


def BoxMesh(size: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A box centred at the origin: (vertices, faces, normals, uvs), 4 vertices per face."""
    half = np.asarray(size, float) / 2
    vertices, faces, normals, uvs = [], [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u_axis, v_axis = [a for a in range(3) if a != axis]
            corners = []
            for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[axis], p[u_axis], p[v_axis] = sign * half[axis], du * half[u_axis], \
                    dv * half[v_axis]
                corners.append(p)
            base = 4 * len(faces) // 2
            normal = np.zeros(3)
            normal[axis] = sign
            quad = np.array(corners)
            if np.dot(np.cross(quad[1] - quad[0], quad[2] - quad[0]), normal) < 0:
                quad = quad[::-1]
            vertices.append(quad)
            normals.append(np.tile(normal, (4, 1)))
            uvs.append(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return (np.concatenate(vertices), np.array(faces), np.concatenate(normals),
            np.concatenate(uvs))


def Transform(points: np.ndarray, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    """R @ points + p for (n, 3) points."""
    return np.asarray(points) @ np.asarray(R).T + np.asarray(p)[None, :]
