"""Procedural heightfield terrain as a rigid-hydroelastic triangle mesh.

Drake has no height-field shape, and point contact against a `Mesh` uses the mesh's convex hull
(the robot would rest on a hull, or fall through a dip). So the terrain is an *open* triangle
mesh (top surface only: a closed mesh made the contact query about 12x slower in a probe) and is
registered as *rigid hydroelastic*; the Husky's wheels and chassis are compliant hydroelastic.

`Heightfield.height(x, y)` interpolates on the very triangles that the mesh is made of, so start
poses and objects placed with it sit exactly on the simulated ground.

Frames: world frame W, z up; heights in metres.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Mesh,
    ProximityProperties,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant

from nauts_drake.io import AtomicWriteText
from nauts_drake.spec.world import FlatTerrain, PatchworkTerrain, RoughTerrain, TerrainConfig


class Heightfield:
    """A regular grid of heights z[i, j] at x_i = x0 + i*dx, y_j = y0 + j*dy.

    Each grid cell is split into two triangles along the diagonal from (i, j) to (i+1, j+1);
    `height()` interpolates barycentrically on those triangles, i.e. on the mesh itself.
    """

    def __init__(self, x0: float, y0: float, dx: float, dy: float, z: np.ndarray):
        self.x0, self.y0, self.dx, self.dy = float(x0), float(y0), float(dx), float(dy)
        self.z = np.asarray(z, dtype=float)
        if self.z.ndim != 2 or min(self.z.shape) < 2:
            raise ValueError(f"heightfield needs a 2-D grid of at least 2 x 2, got {self.z.shape}")

    @property
    def x_max(self) -> float:
        return self.x0 + (self.z.shape[0] - 1) * self.dx

    @property
    def y_max(self) -> float:
        return self.y0 + (self.z.shape[1] - 1) * self.dy

    def height(self, x: float | np.ndarray, y: float | np.ndarray) -> float | np.ndarray:
        """Ground height (m) under world point (x, y); points off the patch get the edge height."""
        i, j, fu, fw = self._Locate(x, y)
        z00 = self.z[i, j]
        z11 = self.z[i + 1, j + 1]
        lower = fu >= fw  # triangle (00, 10, 11) vs (00, 11, 01)
        z_side = np.where(lower, self.z[i + 1, j], self.z[i, j + 1])
        a, b = np.where(lower, fu, fw), np.where(lower, fw, fu)
        h = z00 + a * (z_side - z00) + b * (z11 - z_side)
        return float(h) if np.ndim(h) == 0 else h

    def triangle_index(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(i, j, upper) of the mesh triangle under (x, y): grid cell (i, j), and whether it is
        the upper triangle (00, 11, 01) rather than the lower (00, 10, 11). Clamped like
        `height()`."""
        i, j, fu, fw = self._Locate(x, y)
        return i, j, fu < fw

    def _Locate(self, x, y) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Grid cell (i, j) under (x, y), clamped to the patch, and the fractions (fu, fw) of
        the point inside it along x and y."""
        u = np.clip((np.asarray(x, float) - self.x0) / self.dx, 0.0, self.z.shape[0] - 1)
        w = np.clip((np.asarray(y, float) - self.y0) / self.dy, 0.0, self.z.shape[1] - 1)
        i = np.minimum(np.floor(u).astype(int), self.z.shape[0] - 2)
        j = np.minimum(np.floor(w).astype(int), self.z.shape[1] - 2)
        return i, j, u - i, w - j

    def to_obj(self) -> str:
        """Wavefront OBJ text of the top surface, with per-vertex normals (VTK needs `vn`)."""
        nx, ny = self.z.shape
        xs = self.x0 + np.arange(nx) * self.dx
        ys = self.y0 + np.arange(ny) * self.dy
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        gx, gy = np.gradient(self.z, self.dx, self.dy)
        normals = np.stack([-gx, -gy, np.ones_like(self.z)], axis=-1)
        normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
        idx = np.arange(nx * ny).reshape(nx, ny) + 1  # OBJ indices are 1-based
        a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
        c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
        # Counter-clockwise seen from above, so face normals point up (+z).
        faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
        lines = ["# nauts-drake heightfield"]
        verts = np.stack([X.ravel(), Y.ravel(), self.z.ravel()], 1)
        lines += [f"v {p[0]:.4f} {p[1]:.4f} {p[2]:.4f}" for p in verts]
        lines += [f"vn {n[0]:.4f} {n[1]:.4f} {n[2]:.4f}" for n in normals.reshape(-1, 3)]
        lines += [f"f {f[0]}//{f[0]} {f[1]}//{f[1]} {f[2]}//{f[2]}" for f in faces]
        return "\n".join(lines) + "\n"

    def triangle_count(self) -> int:
        return 2 * (self.z.shape[0] - 1) * (self.z.shape[1] - 1)


def MakeHeightfield(config: TerrainConfig, seed: int) -> Heightfield:
    """The heightfield a terrain config and a scenario seed decide (the seed alone randomizes)."""
    if isinstance(config, FlatTerrain):
        cx, cy = config.center
        return Heightfield(cx - config.size_x / 2, cy - config.size_y / 2,
                           config.size_x, config.size_y, np.zeros((2, 2)))
    if not isinstance(config, RoughTerrain):
        raise TypeError(f"unknown terrain config {type(config).__name__}")
    if config.resolution <= 0 or config.size_x <= 0 or config.size_y <= 0:
        raise ValueError("terrain size and resolution must be positive")
    nx = int(round(config.size_x / config.resolution)) + 1
    ny = int(round(config.size_y / config.resolution)) + 1
    cx, cy = config.center
    x0, y0 = cx - config.size_x / 2, cy - config.size_y / 2
    xs = x0 + np.arange(nx) * config.resolution
    ys = y0 + np.arange(ny) * config.resolution
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    rng = np.random.default_rng(seed)
    z = np.zeros_like(X)
    longest = max(config.wavelengths) if config.wavelengths else 1.0
    for wavelength in config.wavelengths:
        k = 2 * np.pi / wavelength
        for _ in range(config.components_per_wavelength):
            theta, phase = rng.uniform(0, 2 * np.pi, size=2)
            z += (wavelength / longest) * np.sin(
                k * (np.cos(theta) * X + np.sin(theta) * Y) + phase)
    peak = np.max(np.abs(z))
    if peak > 0:
        z *= config.bump_amplitude / peak
    r = np.hypot(X - config.flat_center[0], Y - config.flat_center[1])
    fade = np.clip((r - config.flat_radius) / max(config.flat_radius, 1e-9), 0.0, 1.0)
    z *= fade * fade * (3 - 2 * fade)  # smoothstep: level at the start, full bumps 2 radii out
    return Heightfield(x0, y0, config.resolution, config.resolution, z)


def WriteHeightfieldObj(field: Heightfield, cache_dir: Path | None = None) -> Path:
    """Writes (once) the field's OBJ under a content-addressed name in the cache; returns it.

    The file name is the hash of its content, so parallel processes agree on it, and it is written
    atomically so that a reader never sees a partial mesh.
    """
    text = field.to_obj()
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    directory = Path(cache_dir) if cache_dir else _default_cache_dir()
    path = directory / f"terrain_{digest}.obj"
    if not path.exists():
        AtomicWriteText(path, text)
    return path


def _default_cache_dir() -> Path:
    root = os.environ.get("NAUTS_DRAKE_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "nauts-drake")
    return Path(root) / "terrain"


def AddTerrain(plant: MultibodyPlant, config: FlatTerrain | RoughTerrain, seed: int,
               cache_dir: Path | None = None) -> tuple[Heightfield, Path]:
    """Registers a single-type terrain on the plant's world body; returns its heightfield and
    the path of its mesh file.

    Collision: the open top-surface mesh as rigid hydroelastic, Coulomb friction
    `config.friction`. Visual: the same mesh in `config.color` (illustration and perception
    roles, so the camera sees it). A `PatchworkTerrain` (one collision mesh per terrain type,
    textured tiles, objects and grass) is built by `nauts_drake.world.world.AddWorld`.
    """
    if isinstance(config, PatchworkTerrain):
        raise TypeError("AddTerrain builds FlatTerrain and RoughTerrain; a PatchworkTerrain is "
                        "built by nauts_drake.world.world.AddWorld")
    field = MakeHeightfield(config, seed)
    path = WriteHeightfieldObj(field, cache_dir)
    mesh = Mesh(str(path))
    props = ProximityProperties()
    AddRigidHydroelasticProperties(props)
    AddContactMaterial(friction=CoulombFriction(config.friction, config.friction),
                       properties=props)
    world = plant.world_body()
    plant.RegisterCollisionGeometry(world, RigidTransform(), mesh, "terrain", props)
    plant.RegisterVisualGeometry(world, RigidTransform(), mesh, "terrain_visual",
                                 np.asarray(config.color, dtype=float))
    return field, path
