"""Deterministic noise for the sensors: a counter-based stream per sensor.

Why counter-based: the k-th noise sample of a stream is a *pure function* of (scenario seed,
stream name, k). A sensor keeps only its sample counter k (and its biases) in discrete state, so

- rerunning a Simulator from a fresh or reset context replays exactly the same noise;
- two contexts of one diagram never share random-number-generator state;
- adding or removing one sensor does not change any other sensor's noise.

The samples are drawn in blocks of `BLOCK` from `numpy.random.default_rng([seed, crc32(name),
block])` and the most recent blocks are cached (a memo of the pure function, so the cache
cannot make results depend on history).
"""

from __future__ import annotations

import zlib

import numpy as np

BLOCK = 1024
"""Samples drawn at once per stream."""
_CACHED_BLOCKS = 2


class NoiseStream:
    """Standard-normal and uniform vectors of size `dim`, indexed by sample number k >= 0."""

    def __init__(self, seed: int, name: str, dim: int):
        if dim <= 0:
            raise ValueError(f"noise stream dimension must be positive, got {dim}")
        self._key = (int(seed) & 0xFFFF_FFFF_FFFF_FFFF, zlib.crc32(name.encode()))
        self._name = name
        self._dim = dim
        self._normal: dict[int, np.ndarray] = {}
        self._uniform: dict[int, np.ndarray] = {}

    @property
    def name(self) -> str:
        return self._name

    def Normal(self, k: int) -> np.ndarray:
        """The k-th standard-normal vector (dim,) of this stream (a read-only view)."""
        return self._Sample(self._normal, "normal", k)

    def Uniform(self, k: int) -> np.ndarray:
        """The k-th vector (dim,) of independent uniforms on [0, 1)."""
        return self._Sample(self._uniform, "uniform", k)

    def _Sample(self, cache: dict[int, np.ndarray], kind: str, k: int) -> np.ndarray:
        if k < 0:
            raise ValueError(f"noise sample index must be non-negative, got {k}")
        block, index = divmod(int(k), BLOCK)
        values = cache.get(block)
        if values is None:
            if len(cache) >= _CACHED_BLOCKS:
                cache.pop(next(iter(cache)))
            # The kind is part of the seed so normal and uniform draws are independent.
            rng = np.random.default_rng([*self._key, block, 0 if kind == "normal" else 1])
            values = (rng.standard_normal((BLOCK, self._dim)) if kind == "normal"
                      else rng.random((BLOCK, self._dim)))
            values.flags.writeable = False
            cache[block] = values
        return values[index]
