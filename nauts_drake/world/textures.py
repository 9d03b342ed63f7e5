"""Procedural, tileable textures for the terrain types and the objects, and a small PNG writer.

Each *look* (a terrain type's ground, rock, bark, ...) is a square RGB image that tiles
seamlessly (every noise field is periodic and every stamp wraps around the edges), so that the
terrain's visual tiles can repeat it edge to edge. Looks are fixed (not drawn from the scenario
seed): the camera learns what gravel looks like, not what one seed's gravel looks like. The
colours were chosen so that a 64 x 48 camera tells the terrain types apart by hue, brightness
and grain (see docs/scenarios.md).

Drake's RenderEngineVtk clamps texture coordinates to [0, 1] (no repeat; measured), which is why
the terrain is cut into tiles that each map the texture once.
"""

from __future__ import annotations

import functools
import struct
import zlib
from collections.abc import Callable

import numpy as np

TEXTURE_SIZE = 128
"""Side of a look's pattern, pixels. On the ground the pattern spans `PATTERN_SIZE` metres
(1.6 cm per pixel): leaves, pebbles and chips come out at their real sizes."""
PATTERN_SIZE = 2.0
"""Metres of ground one pattern of a ground look covers."""


def WritePng(path_or_file, image: np.ndarray) -> bytes:
    """Encodes an (h, w, 3) uint8 image as PNG; writes it to `path_or_file` if given (a path or
    a binary file object; None just returns the bytes)."""
    image = np.ascontiguousarray(image, dtype=np.uint8)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"expected an (h, w, 3) image, got {image.shape}")
    h, w, _ = image.shape
    raw = b"".join(b"\x00" + image[row].tobytes() for row in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(tag + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", crc)

    data = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))
    if path_or_file is not None:
        if hasattr(path_or_file, "write"):
            path_or_file.write(data)
        else:
            with open(path_or_file, "wb") as f:
                f.write(data)
    return data


@functools.cache
def MakeTexture(look: str, size: int = TEXTURE_SIZE) -> np.ndarray:
    """The (size, size, 3) uint8 pattern of `look` (one of `LOOKS`); deterministic. The same
    look at any size (stamp sizes scale with it)."""
    painter = _PAINTERS.get(look)
    if painter is None:
        raise ValueError(f"unknown look {look!r}; known looks: {', '.join(sorted(_PAINTERS))}")
    rng = np.random.default_rng(zlib.crc32(look.encode()))
    image = painter(rng, size)
    out = np.clip(np.round(image * 255.0), 0, 255).astype(np.uint8)
    out.setflags(write=False)
    return out


def TiledTexture(look: str, size: int, repeats: int = 1) -> np.ndarray:
    """`look`'s pattern repeated `repeats` x `repeats` times in a `size` px square image
    (block-averaged or enlarged from TEXTURE_SIZE px per repeat where the sizes divide, the
    nearest pixel where they do not: a coarse ground grid makes odd repeat counts)."""
    tiled = np.tile(MakeTexture(look), (repeats, repeats, 1))
    n = tiled.shape[0]
    if n % size and size % n:
        nearest = np.arange(size) * n // size
        return np.ascontiguousarray(tiled[nearest][:, nearest])
    if size < n:
        f = n // size
        tiled = tiled.reshape(size, f, size, f, 3).mean(axis=(1, 3)).round().astype(np.uint8)
    elif size > n:
        f = size // n
        tiled = np.kron(tiled, np.ones((f, f, 1), np.uint8))
    return tiled


def MeanColor(look: str) -> tuple[float, float, float]:
    """Average RGB of a look in [0, 1] (for maps and plain-colour fallbacks)."""
    return tuple(float(c) for c in MakeTexture(look).reshape(-1, 3).mean(axis=0) / 255.0)


# --- Painters: each returns a float (size, size, 3) image in [0, 1] --------------------------


def _noise(rng: np.random.Generator, n: int, wavelength: float, octaves: int = 1) -> np.ndarray:
    """Periodic band-limited noise with features about `wavelength` pixels, in [-1, 1]."""
    k = np.fft.fftfreq(n)[:, None] ** 2 + np.fft.fftfreq(n)[None, :] ** 2
    total = np.zeros((n, n))
    for octave in range(octaves):
        lam = wavelength / 2 ** octave
        spectrum = np.exp(-k * (lam / 2.0) ** 2) * (np.sqrt(k) > 0.5 / n)
        field = np.real(np.fft.ifft2(np.fft.fft2(rng.standard_normal((n, n))) * spectrum))
        total += field / (np.max(np.abs(field)) + 1e-12) / 2 ** octave
    return total / (np.max(np.abs(total)) + 1e-12)


def _base(n: int, rgb, rng, variation: float, wavelength: float, octaves: int = 3):
    grain = _noise(rng, n, wavelength, octaves)
    return np.clip(np.asarray(rgb, float)[None, None, :] * (1.0 + variation * grain[..., None]),
                   0.0, 1.0)


def _stamp(image: np.ndarray, rng: np.random.Generator, count: int, length: tuple[float, float],
           width: tuple[float, float], colors, angle: float | None = None,
           jitter: float = 0.08) -> None:
    """Paints `count` ellipses (semi-axes length/2, width/2 px) that wrap around the edges.
    Sizes are given for a 128 px texture and scale with the image (same look at any size)."""
    n = image.shape[0]
    scale = n / 128
    colors = np.asarray(colors, float)
    for _ in range(count):
        a = rng.uniform(*length) / 2 * scale
        b = rng.uniform(*width) / 2 * scale
        theta = rng.uniform(0, np.pi) if angle is None else angle + rng.normal(0, 0.15)
        cx, cy = rng.uniform(0, n, 2)
        color = colors[rng.integers(len(colors))] * (1 + rng.uniform(-jitter, jitter))
        r = int(np.ceil(max(a, b))) + 1
        ys, xs = np.mgrid[-r:r + 1, -r:r + 1]
        px, py = xs + (cx - np.floor(cx)), ys + (cy - np.floor(cy))
        u = px * np.cos(theta) + py * np.sin(theta)
        v = -px * np.sin(theta) + py * np.cos(theta)
        inside = (u / a) ** 2 + (v / b) ** 2 <= 1.0
        rows = (ys[inside] + int(cy)) % n
        cols = (xs[inside] + int(cx)) % n
        image[rows, cols] = np.clip(color, 0, 1)


def _concrete(rng, n):
    img = _base(n, (0.66, 0.66, 0.63), rng, 0.06, n / 6)
    img *= 1.0 + 0.05 * rng.standard_normal((n, n, 1))  # fine grain
    joint = max(n // 64, 1)  # expansion joints along the pattern's edges: 2 m slabs
    img[:joint, :] *= 0.55
    img[:, :joint] *= 0.55
    return img


def _short_grass(rng, n):
    img = _base(n, (0.22, 0.48, 0.16), rng, 0.22, n / 5)
    _stamp(img, rng, 900, (2, 5), (1, 1.5), [(0.30, 0.60, 0.20), (0.16, 0.38, 0.12),
                                              (0.40, 0.58, 0.22)])
    return img


def _gravel(rng, n):
    img = _base(n, (0.50, 0.47, 0.42), rng, 0.10, n / 8)
    _stamp(img, rng, 1400, (1.5, 4), (1.5, 3.5), [(0.62, 0.60, 0.56), (0.40, 0.38, 0.35),
                                                  (0.55, 0.50, 0.43), (0.72, 0.70, 0.66)])
    return img


def _medium_rocks(rng, n):
    img = _base(n, (0.47, 0.38, 0.27), rng, 0.15, n / 6)
    _stamp(img, rng, 260, (2, 6), (2, 5), [(0.55, 0.53, 0.50), (0.38, 0.36, 0.34)])
    return img


def _large_rocks(rng, n):
    img = _base(n, (0.36, 0.31, 0.26), rng, 0.18, n / 4)
    _stamp(img, rng, 60, (5, 12), (4, 10), [(0.50, 0.49, 0.47), (0.30, 0.29, 0.28)])
    return img


def _forest(rng, n):
    img = _base(n, (0.24, 0.17, 0.11), rng, 0.25, n / 6)
    _stamp(img, rng, 1100, (5, 9), (0.8, 1.2), [(0.45, 0.28, 0.12), (0.15, 0.10, 0.06),
                                                 (0.33, 0.24, 0.12)])  # pine needles
    _stamp(img, rng, 40, (2, 4), (2, 4), [(0.18, 0.32, 0.12)])  # moss
    return img


def _tall_grass(rng, n):
    img = _base(n, (0.52, 0.52, 0.24), rng, 0.18, n / 6)
    _stamp(img, rng, 700, (6, 12), (0.8, 1.5), [(0.66, 0.62, 0.30), (0.40, 0.44, 0.18),
                                                 (0.58, 0.50, 0.24)])  # straw
    return img


def _leaf_litter(rng, n):
    img = _base(n, (0.35, 0.20, 0.10), rng, 0.2, n / 6)
    _stamp(img, rng, 700, (3, 7), (2, 4), [(0.80, 0.42, 0.10), (0.72, 0.22, 0.08),
                                            (0.85, 0.66, 0.18), (0.50, 0.28, 0.12),
                                            (0.62, 0.36, 0.16)])
    return img


def _wood_chips(rng, n):
    img = _base(n, (0.60, 0.44, 0.28), rng, 0.12, n / 8)
    _stamp(img, rng, 900, (3, 7), (1.2, 2.5), [(0.76, 0.60, 0.40), (0.50, 0.34, 0.20),
                                                (0.68, 0.50, 0.30), (0.84, 0.70, 0.50)])
    return img


def _mud(rng, n):
    img = _base(n, (0.30, 0.24, 0.17), rng, 0.22, n / 5)
    _stamp(img, rng, 60, (8, 20), (2, 5), [(0.22, 0.18, 0.14), (0.40, 0.36, 0.30)])  # puddles
    _stamp(img, rng, 300, (2, 4), (1, 2), [(0.44, 0.34, 0.22)])  # clods
    return img


def _rock(rng, n):
    img = _base(n, (0.52, 0.51, 0.49), rng, 0.25, n / 5, octaves=4)
    _stamp(img, rng, 80, (2, 5), (1, 3), [(0.36, 0.35, 0.33), (0.64, 0.63, 0.60)])
    return img


def _bark_brown(rng, n):
    img = _base(n, (0.33, 0.23, 0.15), rng, 0.2, n / 8)
    _stamp(img, rng, 260, (14, 30), (1.5, 3), [(0.20, 0.14, 0.09), (0.40, 0.30, 0.20)],
           angle=np.pi / 2)  # vertical furrows (v runs up the trunk)
    return img


def _bark_birch(rng, n):
    img = _base(n, (0.86, 0.85, 0.80), rng, 0.06, n / 8)
    _stamp(img, rng, 90, (6, 14), (1.5, 3), [(0.12, 0.12, 0.11), (0.30, 0.28, 0.25)],
           angle=0.0)  # dark horizontal lenticels
    return img


def _log_brown(rng, n):
    img = _base(n, (0.38, 0.27, 0.17), rng, 0.2, n / 8)
    _stamp(img, rng, 200, (16, 30), (1.5, 3), [(0.24, 0.17, 0.10), (0.46, 0.34, 0.22)],
           angle=0.0)
    return img


def _log_mossy(rng, n):
    img = _log_brown(rng, n)
    _stamp(img, rng, 120, (4, 10), (3, 7), [(0.25, 0.42, 0.14), (0.32, 0.50, 0.18)])
    return img


def _branch(rng, n):
    img = _base(n, (0.42, 0.36, 0.30), rng, 0.18, n / 8)
    _stamp(img, rng, 150, (10, 20), (1, 2), [(0.28, 0.24, 0.20)], angle=0.0)
    return img


def _grass_blades(rng, n):
    """Texture of the tall-grass tufts: green to straw stripes along the blade (v up)."""
    img = _base(n, (0.42, 0.52, 0.20), rng, 0.25, n / 6)
    _stamp(img, rng, 500, (20, 40), (1, 2.5), [(0.55, 0.60, 0.25), (0.30, 0.42, 0.14),
                                                (0.68, 0.62, 0.32)], angle=np.pi / 2)
    return img


_PAINTERS: dict[str, Callable[[np.random.Generator, int], np.ndarray]] = {
    "concrete": _concrete,
    "short_grass": _short_grass,
    "gravel": _gravel,
    "medium_rocks": _medium_rocks,
    "large_rocks": _large_rocks,
    "forest": _forest,
    "tall_grass": _tall_grass,
    "leaf_litter": _leaf_litter,
    "wood_chips": _wood_chips,
    "mud": _mud,
    "rock": _rock,
    "bark_brown": _bark_brown,
    "bark_birch": _bark_birch,
    "log_brown": _log_brown,
    "log_mossy": _log_mossy,
    "branch": _branch,
    "grass_blades": _grass_blades,
}

LOOKS: tuple[str, ...] = tuple(_PAINTERS)
"""Every look a texture can be made for."""
