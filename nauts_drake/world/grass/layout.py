"""Where the tufts of a tall-grass field stand: seeded placement over the field's ground, the tuft
variants (heights) and the cells resting grass is drawn in (`PlaceGrass` -> `GrassLayout`).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from nauts_drake.spec.world import TallGrassField
from nauts_drake.world.patchwork import Rng, TerrainMap

VARIANTS = 8
"""Distinct tuft meshes per field (their heights spread over the field's height range)."""


@dc.dataclass
class GrassLayout:
    """Where a field's tufts stand (all arrays have one row per tuft)."""

    config: TallGrassField
    base: np.ndarray
    """(N, 3) foot of each tuft in the world, metres."""
    yaw: np.ndarray
    """(N,) rotation of each tuft's blade pattern about z, radians."""
    variant: np.ndarray
    """(N,) which of the VARIANTS tuft meshes it is drawn with."""
    variant_height: np.ndarray
    """(VARIANTS,) height of each variant, metres."""
    cell: np.ndarray
    """(N,) index of the drawing cell holding the tuft."""
    cell_center: np.ndarray
    """(C, 2) centre of each drawing cell, metres."""

    @property
    def height(self) -> np.ndarray:
        return self.variant_height[self.variant]

    def __len__(self) -> int:
        return len(self.base)


def PlaceGrass(field: TallGrassField, index: int, tmap: TerrainMap, seed: int,
               keep_clear: list[tuple[float, float, float]],
               keep_clear_mode: str = "remove") -> GrassLayout:
    """Tufts on a jittered grid over the `field.ground` ground (seeded), away from `keep_clear`
    discs (x, y, radius). With `keep_clear_mode` `remove` each tuft's yaw and variant are drawn
    before the discs drop tufts (a disc moved changes only the tufts near it); with `redraw`
    after (the tufts beyond a moved disc turn)."""
    rng = Rng(seed, "grass", index)
    if field.density <= 0:
        raise ValueError(f"grass density must be positive, got {field.density}")
    f = tmap.field
    spacing = 1.0 / np.sqrt(field.density)
    xs = np.arange(f.x0 + spacing / 2, f.x_max, spacing)
    ys = np.arange(f.y0 + spacing / 2, f.y_max, spacing)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    X = X.ravel() + rng.uniform(-0.4, 0.4, X.size) * spacing
    Y = Y.ravel() + rng.uniform(-0.4, 0.4, Y.size) * spacing
    keep = tmap.terrain_type_at(X, Y) == field.ground
    if keep_clear_mode == "remove":
        X, Y = X[keep], Y[keep]
        yaw = rng.uniform(-np.pi, np.pi, len(X))
        variant = rng.integers(0, VARIANTS, len(X))
        keep = np.ones(len(X), bool)
    for cx, cy, r in keep_clear:
        keep &= np.hypot(X - cx, Y - cy) >= r
    X, Y = X[keep], Y[keep]
    n = len(X)
    if keep_clear_mode == "remove":
        yaw, variant = yaw[keep], variant[keep]
    else:
        yaw = rng.uniform(-np.pi, np.pi, n)
        variant = rng.integers(0, VARIANTS, n)
    h_lo, h_hi = field.height
    variant_height = np.linspace(h_lo, h_hi, VARIANTS)
    base = np.stack([X, Y, f.height(X, Y) if n else np.zeros(0)], axis=1)
    cs = max(field.cell_size, 0.5)
    ci = np.floor((X - f.x0) / cs).astype(int)
    cj = np.floor((Y - f.y0) / cs).astype(int)
    keys, cell = np.unique(np.stack([ci, cj], 1), axis=0, return_inverse=True) if n else \
        (np.zeros((0, 2), int), np.zeros(0, int))
    cell_center = np.stack([f.x0 + (keys[:, 0] + 0.5) * cs, f.y0 + (keys[:, 1] + 0.5) * cs], 1)
    return GrassLayout(field, base, yaw, variant, variant_height, cell.ravel(), cell_center)
