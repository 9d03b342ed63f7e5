"""Patchwork terrain: a map of typed ground patches, its heightfield, and its meshes.

`MakeTerrainMap(config, seed)` turns a terrain config into a `TerrainMap`: a heightfield (see
`nauts_drake.world.terrain`) whose every triangle carries a terrain type. The types come from
the config's patches (drawn with seeded jitter and wobbly borders), each triangle taking the
type at its centroid. The same per-triangle types decide

- the collision geometry: the triangles of one type form one open, rigid-hydroelastic mesh
  with that type's friction (`AddTerrainCollision`);
- the look: the visual mesh is cut into square tiles, each one OBJ with one textured material
  per type (`TerrainVisualTiles`);
- `TerrainMap.terrain_type_at(x, y)`, the answer metrics and demonstrators use.

So what `terrain_type_at` says is exactly the ground the wheel touches there.

Heights: each type has its own band-limited random bumps (`TerrainType.bump_amplitude`,
`bump_wavelengths`); they are blended across borders (Gaussian blur of the type masks, width
`config.blend`), a gentle `relief` is added, then the patches' hazards (a sharp height offset:
a ditch or a ledge; transverse ripples: a washboard; `PatchHazards`), and everything fades to
level near the start. With `config.hazard_resolution` the hazards go on a finer grid than the
ground (`RefineForHazards`): the map's grid is the fine one, the ground between hazards keeps
the coarse triangles' planes exactly, and the collision meshes keep those triangles whole.

Every random draw comes from the scenario seed through `numpy.random.default_rng([seed, stream])`
with one fixed stream number per purpose (`STREAMS`), so adding, say, rocks never changes the
ground.

Frames: world frame W, z up; metres.
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    GeometryInstance,
    IllustrationProperties,
    Mesh,
    PerceptionProperties,
    ProximityProperties,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from scipy import ndimage

from nauts_drake.io import AtomicWriteText
from nauts_drake.spec.world import (
    PATCH_SHAPES,
    FlatTerrain,
    PatchworkTerrain,
    RoughTerrain,
    TerrainPatch,
)
from nauts_drake.world.meshes import ObjBuilder, WorldCacheDir, WriteObj
from nauts_drake.world.terrain import Heightfield, MakeHeightfield
from nauts_drake.world.terrain_types import GetTerrainType
from nauts_drake.world.textures import PATTERN_SIZE, TEXTURE_SIZE

STREAMS = {"layout": 1, "heights": 2, "rocks": 3, "trees": 4, "logs": 5, "branches": 6,
           "grass": 7}
"""The random stream of each purpose: `default_rng([seed, STREAMS[purpose], ...])`."""

VISUAL_TILE_SIZE = 8.0
"""Side of a visual terrain tile, metres (each tile maps each texture once)."""
ILLUSTRATION_STRIDE = 2
"""The illustration (recording) meshes of the ground use every 2nd grid line."""
PERCEPTION_TEXTURE_SIZE = 512
"""The camera's ground textures: 512 px per 8 m tile (the 2 m pattern at full detail, 1.6 cm
per pixel); recordings get 128 px (6 cm per pixel)."""


def Rng(seed: int, purpose: str, *more: int) -> np.random.Generator:
    """The generator of one purpose (`STREAMS`) under a scenario seed."""
    return np.random.default_rng([int(seed), STREAMS[purpose], *more])


class TerrainMap:
    """The ground: a heightfield whose triangles each carry a terrain type.

    `tri_type[i, j, 0]` is the type index of the lower triangle (00, 10, 11) of grid cell
    (i, j), `tri_type[i, j, 1]` of the upper one (00, 11, 01) -- the triangles of
    `Heightfield.to_obj()`.
    """

    def __init__(self, field: Heightfield, type_names: tuple[str, ...], tri_type: np.ndarray,
                 coarse: CoarseTriangles | None = None):
        self.field = field
        self.type_names = tuple(type_names)
        self.tri_type = np.asarray(tri_type, dtype=np.uint8)
        expected = (field.z.shape[0] - 1, field.z.shape[1] - 1, 2)
        if self.tri_type.shape != expected:
            raise ValueError(f"tri_type has shape {self.tri_type.shape}, expected {expected}")
        self.coarse = coarse
        """Where the grid was refined for hazards (`RefineForHazards`): the coarse triangles
        the fine ones lie in; None on a single grid."""
        self._distance_cache: dict[str, np.ndarray] = {}

    @classmethod
    def Uniform(cls, field: Heightfield, type_name: str) -> TerrainMap:
        """Every triangle of `field` of the one type `type_name`."""
        shape = (field.z.shape[0] - 1, field.z.shape[1] - 1, 2)
        return cls(field, (type_name,), np.zeros(shape, np.uint8))

    def type_index_at(self, x, y) -> np.ndarray | int:
        i, j, upper = self.field.triangle_index(x, y)
        out = self.tri_type[i, j, np.asarray(upper, int)]
        return int(out) if np.ndim(out) == 0 else out

    def terrain_type_at(self, x, y) -> str | np.ndarray:
        """Name of the terrain type of the ground triangle under world point (x, y); points off
        the map get the type at its edge. Arrays in, array of names out."""
        index = self.type_index_at(x, y)
        if np.ndim(index) == 0:
            return self.type_names[index]
        return np.asarray(self.type_names, dtype=object)[index]

    def area(self, name: str) -> float:
        """Ground area of a type, square metres."""
        if name not in self.type_names:
            return 0.0
        k = self.type_names.index(name)
        return float(np.count_nonzero(self.tri_type == k)) * 0.5 * self.field.dx * self.field.dy

    def depth_inside(self, name: str, x, y) -> np.ndarray | float:
        """Distance (m) from (x, y) to the nearest ground of another type, on the grid-cell
        raster (about one cell accurate); 0 where the cell under (x, y) is not all `name`."""
        if name not in self._distance_cache:
            k = self.type_names.index(name) if name in self.type_names else -1
            mask = np.all(self.tri_type == k, axis=2)
            # Padding with "inside": the map's own edge is not a border between types.
            self._distance_cache[name] = ndimage.distance_transform_edt(
                np.pad(mask, 1, constant_values=True),
                sampling=(self.field.dx, self.field.dy))[1:-1, 1:-1]
        i, j, _ = self.field.triangle_index(x, y)
        out = self._distance_cache[name][i, j]
        return float(out) if np.ndim(out) == 0 else out

    def type_counts(self) -> dict[str, int]:
        """Triangle count of each type."""
        return {name: int(np.count_nonzero(self.tri_type == k))
                for k, name in enumerate(self.type_names)}


@dc.dataclass(frozen=True)
class CoarseTriangles:
    """The coarse grid under a refined map: `factor` fine cells per coarse cell along each
    axis; per coarse cell (I, J), its lower (0) and upper (1) triangle's type and whether it is
    `flat`, i.e. no hazard moved any fine vertex in it (its fine triangles then lie in its
    plane, and one coarse triangle can stand for them)."""

    factor: int
    tri_type: np.ndarray
    """(nx_coarse - 1, ny_coarse - 1, 2) type indices."""
    flat: np.ndarray
    """(nx_coarse - 1, ny_coarse - 1, 2) bool."""


# --- Building the map ------------------------------------------------------------------------


@dc.dataclass(frozen=True)
class PatchDraw:
    """One drawn patch: where it landed after the seeded jitter."""

    type: str
    shape: str
    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float
    edge_noise: float
    wobble: tuple[tuple[float, float, float, float], ...]
    """Components (kx, ky, phase, weight) of the border wobble."""
    height_offset: float = 0.0
    """`TerrainPatch.height_offset`, metres."""
    ripples: tuple[float, ...] = ()
    """`TerrainPatch.ripples`: (amplitude, wavelength) in metres, or () for none."""

    def along(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Distance from the patch's centre along its x axis, metres."""
        return np.cos(self.yaw) * (x - self.center[0]) + np.sin(self.yaw) * (y - self.center[1])

    def signed_distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Approximate signed distance to the (wobbly) border, metres; < 0 inside."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        dx, dy = x - self.center[0], y - self.center[1]
        u, v = c * dx + s * dy, -s * dx + c * dy
        a, b = self.size[0] / 2, self.size[1] / 2
        if self.shape == "ellipse":
            d = (np.hypot(u / max(a, 1e-9), v / max(b, 1e-9)) - 1.0) * min(a, b)
        else:
            qx, qy = np.abs(u) - a, np.abs(v) - b
            d = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)) + np.minimum(np.maximum(qx, qy), 0)
        if self.edge_noise > 0:
            wob = sum(w * np.sin(kx * x + ky * y + ph) for kx, ky, ph, w in self.wobble)
            d = d + self.edge_noise * wob
        return d


def DrawPatches(patches: list[TerrainPatch], seed: int) -> list[PatchDraw]:
    """Every patch copy, jittered by the seed's layout stream (in config order)."""
    rng = Rng(seed, "layout")
    draws = []
    for patch in patches:
        GetTerrainType(patch.type)
        if patch.shape not in PATCH_SHAPES:
            raise ValueError(f"patch shape must be one of {PATCH_SHAPES}, got {patch.shape!r}")
        if len(patch.center) != 2 or len(patch.size) != 2:
            raise ValueError("patch center and size must be [x, y]")
        for _ in range(max(patch.count, 0)):
            jx, jy = (rng.uniform(-1, 1, 2) * np.asarray(patch.center_jitter, float))
            sx, sy = (rng.uniform(-1, 1, 2) * np.asarray(patch.size_jitter, float))
            yaw = patch.yaw + rng.uniform(-1, 1) * patch.yaw_jitter
            wobble = []
            for _k in range(6):
                wavelength = rng.uniform(1.5, 3.5)
                theta, phase = rng.uniform(0, 2 * np.pi, 2)
                k = 2 * np.pi / wavelength
                wobble.append((k * np.cos(theta), k * np.sin(theta), phase, 1 / 6 ** 0.5))
            draws.append(PatchDraw(
                type=patch.type, shape=patch.shape,
                center=(patch.center[0] + jx, patch.center[1] + jy),
                size=(max(patch.size[0] + sx, 0.1), max(patch.size[1] + sy, 0.1)), yaw=yaw,
                edge_noise=patch.edge_noise, wobble=tuple(wobble),
                height_offset=float(patch.height_offset),
                ripples=tuple(float(r) for r in patch.ripples)))
    return draws


def MakeTerrainMap(config, seed: int) -> TerrainMap:
    """The terrain map a terrain config (any `TerrainConfig`) and a scenario seed decide."""
    if isinstance(config, FlatTerrain | RoughTerrain):
        return TerrainMap.Uniform(MakeHeightfield(config, seed), config.terrain_type)
    if not isinstance(config, PatchworkTerrain):
        raise TypeError(f"unknown terrain config {type(config).__name__}")
    if config.resolution <= 0 or config.size_x <= 0 or config.size_y <= 0:
        raise ValueError("terrain size and resolution must be positive")
    if config.hazard_resolution > 0 and any(p.height_offset or p.ripples
                                            for p in config.patches):
        return RefineForHazards(_PatchworkMap(config, seed, hazards=False), config, seed)
    return _PatchworkMap(config, seed, hazards=True)


def _PatchworkMap(config: PatchworkTerrain, seed: int, hazards: bool) -> TerrainMap:
    """The map on `config.resolution`, with the patches' hazards or without them."""
    GetTerrainType(config.base)
    res = config.resolution
    nx = int(round(config.size_x / res)) + 1
    ny = int(round(config.size_y / res)) + 1
    x0 = config.center[0] - config.size_x / 2
    y0 = config.center[1] - config.size_y / 2
    draws = DrawPatches(config.patches, seed)
    names = [config.base] + [d.type for d in draws]
    type_names = tuple(dict.fromkeys(names))
    index = {name: k for k, name in enumerate(type_names)}

    draw_type = np.array([index[config.base]] + [index[d.type] for d in draws], np.uint8)

    def classify(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return draw_type[TopDraw(draws, x, y) + 1]

    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    lower = classify(x0 + (i + 2 / 3) * res, y0 + (j + 1 / 3) * res)
    upper = classify(x0 + (i + 1 / 3) * res, y0 + (j + 2 / 3) * res)
    tri_type = np.stack([lower, upper], axis=-1)

    X, Y = np.meshgrid(x0 + np.arange(nx) * res, y0 + np.arange(ny) * res, indexing="ij")
    vertex_draw = TopDraw(draws, X, Y)
    vertex_type = draw_type[vertex_draw + 1]
    z = np.zeros((nx, ny))
    sigma = max(config.blend / res / 2.0, 1e-6)
    weights = []
    for name in type_names:
        mask = (vertex_type == index[name]).astype(float)
        weights.append(ndimage.gaussian_filter(mask, sigma, mode="nearest"))
    total = np.maximum(sum(weights), 1e-12)
    for k, name in enumerate(type_names):
        t = GetTerrainType(name)
        bumps = BandNoise(Rng(seed, "heights", k), (nx, ny), res, *t.bump_wavelengths)
        z += weights[k] / total * t.bump_amplitude * bumps
    if config.relief > 0:
        lam = config.relief_wavelength
        z += config.relief * BandNoise(Rng(seed, "heights", 1000), (nx, ny), res, 0.6 * lam,
                                       1.6 * lam)
    if hazards and any(d.height_offset or d.ripples for d in draws):  # worlds without build
        z += PatchHazards(draws, vertex_draw, X, Y, sigma)              # as before
    z *= StartFade(config, X, Y)
    return TerrainMap(Heightfield(x0, y0, res, res, z), type_names, tri_type)


def StartFade(config: PatchworkTerrain, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """The factor (0 to 1) that levels the ground near `config.flat_center`."""
    r = np.hypot(X - config.flat_center[0], Y - config.flat_center[1])
    fade = np.clip((r - config.flat_radius) / max(config.flat_radius, 1e-9), 0.0, 1.0)
    return fade * fade * (3 - 2 * fade)


def RefineForHazards(coarse: TerrainMap, config: PatchworkTerrain, seed: int) -> TerrainMap:
    """`coarse` (the map without hazards) on the grid of `config.hazard_resolution`, with the
    hazards added there. Each fine vertex starts on the coarse surface (its triangles'
    barycentric heights) and each fine triangle takes the type of the coarse triangle it lies
    in, so away from the hazards the ground is the coarse one exactly; the hazards are blended
    over `config.blend` metres and faded near the start as on a single grid."""
    field = coarse.field
    factor = int(round(config.resolution / config.hazard_resolution))
    res = field.dx / factor
    nx, ny = (field.z.shape[0] - 1) * factor + 1, (field.z.shape[1] - 1) * factor + 1
    X, Y = np.meshgrid(field.x0 + np.arange(nx) * res, field.y0 + np.arange(ny) * res,
                       indexing="ij")
    draws = DrawPatches(config.patches, seed)
    sigma = max(config.blend / res / 2.0, 1e-6)
    hazards = PatchHazards(draws, TopDraw(draws, X, Y), X, Y, sigma) * StartFade(config, X, Y)
    z = field.height(X, Y) + hazards
    tri_type = OfParentTriangles(coarse.tri_type, factor)
    moved = hazards != 0.0
    cells = (field.z.shape[0] - 1, field.z.shape[1] - 1)
    flat = np.ones(cells + (2,), bool)
    for da in range(factor + 1):  # every fine vertex in each coarse triangle, its edges too
        for db in range(factor + 1):
            here = moved[da:da + factor * cells[0]:factor, db:db + factor * cells[1]:factor]
            if db <= da:
                flat[..., 0] &= ~here
            if da <= db:
                flat[..., 1] &= ~here
    return TerrainMap(Heightfield(field.x0, field.y0, res, res, z), coarse.type_names, tri_type,
                      CoarseTriangles(factor, coarse.tri_type, flat))


def OfParentTriangles(per_coarse: np.ndarray, factor: int) -> np.ndarray:
    """A (cells_x, cells_y, 2) value per coarse triangle, given to each fine triangle of the
    grid `factor` times finer: the value of the coarse triangle it lies in. The fine cell
    (i, j) lies in coarse cell (i // factor, j // factor); at (a, b) = (i, j) % factor inside
    it, its lower triangle lies in the coarse upper one when a < b, its upper one when a <= b."""
    i = np.arange(per_coarse.shape[0] * factor)[:, None]
    j = np.arange(per_coarse.shape[1] * factor)[None, :]
    a, b = i % factor, j % factor
    parent = per_coarse[i // factor, j // factor]
    return np.stack([np.where(a < b, parent[..., 1], parent[..., 0]),
                     np.where(a <= b, parent[..., 1], parent[..., 0])], axis=-1)


def TopDraw(draws: list[PatchDraw], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """At each point, the index of the last patch copy that covers it (later patches cover
    earlier ones); -1 where none does (the base)."""
    top = np.full(np.shape(x), -1, np.int64)
    for k, draw in enumerate(draws):
        top[draw.signed_distance(x, y) <= 0] = k
    return top


def PatchHazards(draws: list[PatchDraw], vertex_draw: np.ndarray, X: np.ndarray, Y: np.ndarray,
                 sigma: float) -> np.ndarray:
    """The heights the patches' hazards add at the grid vertices (X, Y), metres, given the
    patch that covers each (`TopDraw`): each vertex takes that patch's height offset (sharp
    walls), and each patch's ripples are weighted by its blurred cover (blur `sigma` grid
    cells, as the bumps)."""
    z = np.zeros(np.shape(X))
    for k, draw in enumerate(draws):
        cover = vertex_draw == k
        if draw.height_offset:
            z[cover] += draw.height_offset
        if draw.ripples and draw.ripples[0] > 0:
            amplitude, wavelength = draw.ripples
            weight = ndimage.gaussian_filter(cover.astype(float), sigma, mode="nearest")
            z += weight * amplitude * np.sin(2 * np.pi * draw.along(X, Y) / wavelength)
    return z


def BandNoise(rng: np.random.Generator, shape: tuple[int, int], spacing: float,
              shortest: float, longest: float) -> np.ndarray:
    """Random field on a grid with wavelengths in [shortest, longest] (clipped to 2.5 grid
    spacings), scaled so that its largest |value| is 1."""
    shortest = max(shortest, 2.5 * spacing)
    longest = max(longest, shortest * 1.01)
    kx = np.fft.fftfreq(shape[0], spacing)[:, None]
    ky = np.fft.fftfreq(shape[1], spacing)[None, :]
    f = np.hypot(kx, ky)  # cycles per metre
    lo, hi = 1.0 / longest, 1.0 / shortest
    band = np.clip((f - 0.7 * lo) / (0.3 * lo), 0, 1) * np.clip((1.3 * hi - f) / (0.3 * hi), 0, 1)
    noise = np.real(np.fft.ifft2(np.fft.fft2(rng.standard_normal(shape)) * band))
    peak = np.max(np.abs(noise))
    return noise / peak if peak > 0 else noise


# --- Meshes and registration -----------------------------------------------------------------


def TypeCollisionObj(tmap: TerrainMap, type_index: int) -> str:
    """OBJ text (top surface only, faces up) of the ground triangles of one type."""
    vertices, faces = TypeCollisionMesh(tmap, type_index)
    # One `%` over all rows: the same text as row by row, in about half the time.
    return (f"# nauts-drake terrain: {tmap.type_names[type_index]}\n"
            + ("v %.4f %.4f %.4f\n" * len(vertices)) % tuple(vertices.ravel().tolist())
            + ("f %d %d %d\n" * len(faces)) % tuple(faces.ravel().tolist()))


def TypeCollisionMesh(tmap: TerrainMap, type_index: int) -> tuple[np.ndarray, np.ndarray]:
    """The ground triangles of one type: vertices (n, 3) world metres, faces (m, 3) 1-based
    (OBJ's) and counter-clockwise seen from above. On a map refined for hazards, each flat
    coarse triangle is one face (its fine vertices on its edges lie on them, so its neighbours'
    fine faces meet it without a gap) and only the others are cut in fine faces."""
    field = tmap.field
    nx, ny = field.z.shape
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b = idx[:-1, :-1], idx[1:, :-1]
    c, d = idx[1:, 1:], idx[:-1, 1:]
    lower, upper = tmap.tri_type[..., 0] == type_index, tmap.tri_type[..., 1] == type_index
    coarse_faces = np.zeros((0, 3), np.int64)
    if tmap.coarse is not None:
        k, coarse = tmap.coarse.factor, tmap.coarse
        ca, cb = idx[:-1:k, :-1:k], idx[k::k, :-1:k]
        cc, cd = idx[k::k, k::k], idx[:-1:k, k::k]
        whole = coarse.flat & (coarse.tri_type == type_index)
        coarse_faces = np.concatenate([np.stack([ca, cb, cc], -1)[whole[..., 0]],
                                       np.stack([ca, cc, cd], -1)[whole[..., 1]]])
        # The fine faces of the flat coarse triangles are those faces: drop them.
        in_flat = OfParentTriangles(coarse.flat, k)
        lower &= ~in_flat[..., 0]
        upper &= ~in_flat[..., 1]
    faces = np.concatenate([coarse_faces, np.stack([a, b, c], -1)[lower],
                            np.stack([a, c, d], -1)[upper]])
    used, faces = np.unique(faces, return_inverse=True)
    vertices = np.stack([field.x0 + (used // ny) * field.dx, field.y0 + (used % ny) * field.dy,
                         field.z.ravel()[used]], axis=1)
    return vertices, faces.reshape(-1, 3) + 1


@dc.dataclass
class VisualTile:
    """One square of the visual terrain, plus the static objects drawn into it: `mesh` at the
    ground grid's resolution for the camera (perception role), `illustration` on every
    `ILLUSTRATION_STRIDE`-th grid line for recordings (a quarter of the triangles: recordings
    embed every mesh)."""

    bounds: tuple[float, float, float, float]
    """[x_min, y_min, x_max, y_max], metres."""
    mesh: ObjBuilder
    illustration: ObjBuilder
    pattern_repeats: int = 1
    """Times a ground look's pattern repeats across the tile's nominal side."""

    def Add(self, material: str, vertices, faces, normals=None, uvs=None) -> None:
        """Draws an object into both meshes."""
        self.mesh.Add(material, vertices, faces, normals, uvs)
        self.illustration.Add(material, vertices, faces, normals, uvs)


def TerrainVisualTiles(tmap: TerrainMap, tile_size: float = VISUAL_TILE_SIZE) -> list[VisualTile]:
    """The ground cut into tiles of about `tile_size`: each tile's triangles grouped by the
    type's look, texture coordinates spanning [0, 1] over the tile (so textures tile)."""
    field = tmap.field
    nx, ny = field.z.shape
    cells = max(int(round(tile_size / field.dx)), 1)
    # On a map refined for hazards, the illustration keeps the coarse grid's stride in metres.
    stride = ILLUSTRATION_STRIDE * (tmap.coarse.factor if tmap.coarse is not None else 1)
    gx, gy = np.gradient(field.z, field.dx, field.dy)
    normals = np.stack([-gx, -gy, np.ones_like(field.z)], axis=-1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    tiles = []
    for i0 in range(0, nx - 1, cells):
        for j0 in range(0, ny - 1, cells):
            i1, j1 = min(i0 + cells, nx - 1), min(j0 + cells, ny - 1)
            coarse_i = np.unique(np.append(np.arange(i0, i1 + 1, stride), i1))
            coarse_j = np.unique(np.append(np.arange(j0, j1 + 1, stride), j1))
            span = (cells * field.dx, cells * field.dy)
            tiles.append(VisualTile(
                bounds=(field.x0 + i0 * field.dx, field.y0 + j0 * field.dy,
                        field.x0 + i1 * field.dx, field.y0 + j1 * field.dy),
                mesh=_GridMesh(tmap, np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), normals,
                               span),
                illustration=_GridMesh(tmap, coarse_i, coarse_j, normals, span),
                pattern_repeats=max(int(round(span[0] / PATTERN_SIZE)), 1)))
    return tiles


def _GridMesh(tmap: TerrainMap, rows: np.ndarray, cols: np.ndarray, normals: np.ndarray,
              span: tuple[float, float]) -> ObjBuilder:
    """The ground over grid lines `rows` x `cols` (a sub-grid), one material per type (each
    triangle takes the type under its centroid), uv from 0 at the first grid line to 1 at
    `span` metres from it."""
    field = tmap.field
    ii, jj = np.meshgrid(rows, cols, indexing="ij")
    xs, ys = field.x0 + ii * field.dx, field.y0 + jj * field.dy
    verts = np.stack([xs, ys, field.z[ii, jj]], -1).reshape(-1, 3)
    uvs = np.stack([(xs - xs[0, 0]) / span[0], (ys - ys[0, 0]) / span[1]], -1).reshape(-1, 2)
    local = np.arange(ii.size).reshape(ii.shape)
    a, b = local[:-1, :-1].ravel(), local[1:, :-1].ravel()
    c, d = local[1:, 1:].ravel(), local[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    centroid = verts[faces].mean(axis=1)
    kind = np.asarray(tmap.type_index_at(centroid[:, 0], centroid[:, 1]))
    builder = ObjBuilder()
    n = normals[ii, jj].reshape(-1, 3)
    for k, name in enumerate(tmap.type_names):
        if np.any(kind == k):
            builder.Add(GetTerrainType(name).look, verts, faces[kind == k], n, uvs)
    return builder


def TileAt(tiles: list[VisualTile], x: float, y: float) -> VisualTile:
    """The tile whose bounds hold (x, y) (the nearest one for points off the map)."""
    best, best_d = tiles[0], np.inf
    for tile in tiles:
        x0, y0, x1, y1 = tile.bounds
        d = np.hypot(max(x0 - x, 0, x - x1), max(y0 - y, 0, y - y1))
        if d < best_d:
            best, best_d = tile, d
    return best


def AddTerrainCollision(plant: MultibodyPlant, tmap: TerrainMap,
                        cache_dir: Path | None = None) -> list[Path]:
    """Registers one open rigid-hydroelastic mesh per terrain type on the world body, each with
    its type's friction; returns the OBJ paths (content-addressed)."""
    directory = WorldCacheDir(cache_dir)
    paths = []
    for k, name in enumerate(tmap.type_names):
        if not np.any(tmap.tri_type == k):
            continue
        text = TypeCollisionObj(tmap, k)
        digest = hashlib.sha256(text.encode()).hexdigest()[:16]
        path = directory / f"ground_{name}_{digest}.obj"
        if not path.exists():
            AtomicWriteText(path, text)
        props = ProximityProperties()
        AddRigidHydroelasticProperties(props)
        mu = GetTerrainType(name).friction
        AddContactMaterial(friction=CoulombFriction(mu, mu), properties=props)
        plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), Mesh(str(path)),
                                        f"terrain_{name}", props)
        paths.append(path)
    return paths


def AddVisualTiles(plant: MultibodyPlant, tiles: list[VisualTile],
                   cache_dir: Path | None = None, name: str = "terrain_tile") -> list[Path]:
    """Writes each tile's OBJs (+ MTL, textures) and registers them on the world body: the full
    mesh for perception, the coarse one for illustration (the OBJ's materials give colours)."""
    directory = WorldCacheDir(cache_dir)
    paths = []
    for k, tile in enumerate(tiles):
        for mesh, role in ((tile.mesh, "perception"), (tile.illustration, "illustration")):
            if mesh.empty():
                continue
            size = PERCEPTION_TEXTURE_SIZE if role == "perception" else TEXTURE_SIZE
            path = WriteObj(mesh, f"{name}_{role[:5]}", directory, texture_size=size,
                            texture_repeats=tile.pattern_repeats)
            instance = GeometryInstance(RigidTransform(), Mesh(str(path)), f"{name}_{k}_{role}")
            if role == "perception":
                instance.set_perception_properties(PerceptionProperties())
            else:
                instance.set_illustration_properties(IllustrationProperties())
            plant.RegisterVisualGeometry(plant.world_body(), instance)
            paths.append(path)
    return paths
