"""How tall grass is drawn: the blade meshes of a tuft, the lighter copy recordings get, their
colours, and where hidden geometry is parked.
"""

from __future__ import annotations

import numpy as np

from nauts_drake.spec.world import TallGrassField
from nauts_drake.world.textures import MeanColor

HIDE_Z = -1000.0
"""z of parked (hidden) grass geometry, metres: beyond every camera's far plane."""


GRASS_MATERIAL = "grass_blades"


ILLUSTRATION_BLADES = 1 / 3
"""Fraction of each tuft's blades drawn for illustration (recordings)."""


def TuftMesh(field: TallGrassField, height: float, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One tuft's blades in the tuft frame (base at the origin, z up): (vertices, faces,
    normals, uvs). Each blade is a flat strip leaning outwards, tapering to 40% of its foot's
    width, up to `height` tall (two triangles)."""
    n = max(field.blades_per_tuft, 1)
    phi = rng.uniform(0, 2 * np.pi, n)
    r = field.tuft_radius * np.sqrt(rng.uniform(0, 1, n))
    lean = rng.uniform(0.05, 0.40, n)
    lean_dir = phi + rng.normal(0, 0.4, n)
    h = height * rng.uniform(0.75, 1.0, n)
    h[np.argmax(h)] = height
    w = field.blade_width * rng.uniform(0.7, 1.3, n)
    foot = np.stack([r * np.cos(phi), r * np.sin(phi), np.zeros(n)], 1)
    d = np.stack([np.cos(lean_dir), np.sin(lean_dir), np.zeros(n)], 1)
    side = np.stack([-d[:, 1], d[:, 0], np.zeros(n)], 1) * (w / 2)[:, None]
    axis = np.sin(lean)[:, None] * d + np.cos(lean)[:, None] * [0, 0, 1]
    top = foot + h[:, None] * axis
    verts = np.stack([foot - side, foot + side, top + 0.4 * side, top - 0.4 * side], 1)
    k = 4 * np.arange(n)[:, None]
    faces = np.concatenate([k + [0, 1, 2], k + [0, 2, 3]])
    normal = np.cross(side, axis)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    u0 = rng.uniform(0.05, 0.9, n)
    uvs = np.stack([np.stack([u0, np.zeros(n)], 1), np.stack([u0 + 0.05, np.zeros(n)], 1),
                    np.stack([u0 + 0.045, np.ones(n)], 1), np.stack([u0 + 0.005, np.ones(n)],
                                                                     1)], 1)
    return verts.reshape(-1, 3), faces, np.repeat(normal, 4, axis=0), uvs.reshape(-1, 2)


def FewerBlades(tuft: tuple[np.ndarray, ...], fraction: float) -> tuple[np.ndarray, ...]:
    """The first `fraction` of a `TuftMesh`'s blades (4 vertices and 2 faces each)."""
    vertices, faces, normals, uvs = tuft
    keep = max(int(round(len(vertices) // 4 * fraction)), 1)
    kept_faces = faces[np.all(faces < 4 * keep, axis=1)]
    return vertices[:4 * keep], kept_faces, normals[:4 * keep], uvs[:4 * keep]


def BladeColors(role: str) -> dict[str, tuple[float, float, float]] | None:
    """Recordings draw the blades in the texture's mean colour (no texture to embed)."""
    return None if role == "perception" else {GRASS_MATERIAL: MeanColor(GRASS_MATERIAL)}
