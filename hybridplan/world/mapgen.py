"""Synthetic map_server images of a warehouse: outer walls, rows of shelves (some drawn as
grey unknown blocks, as SLAM leaves them), a slanted wall, grey unknown rooms and specks of
noise. Used for the bundled example map and the map benchmark; values are 8-bit grey
(0 black = occupied, 205 grey = unknown, 254 white = free)."""

from __future__ import annotations

import numpy as np

__all__ = ["warehouse_image"]

FREE, UNKNOWN, OCCUPIED = 254, 205, 0


def warehouse_image(
    rows: int = 1000, cols: int = 1700, resolution: float = 0.03, seed: int = 0, specks: int = 600
) -> np.ndarray:
    """A ``(rows, cols)`` uint8 warehouse map with ``resolution`` [m/pixel] (sizes in metres
    are converted to pixels, so the layout scales with the map)."""
    rng = np.random.default_rng(seed)
    img = np.full((rows, cols), FREE, dtype=np.uint8)
    px = lambda m: max(1, int(round(m / resolution)))  # noqa: E731
    wall = px(0.2)
    img[:wall], img[-wall:], img[:, :wall], img[:, -wall:] = (OCCUPIED,) * 4
    # unknown band beyond a wall on the right (SLAM did not see behind it)
    img[:, cols - wall - px(1.5) : cols - wall] = UNKNOWN
    img[:, cols - wall - px(1.5) - wall : cols - wall - px(1.5)] = OCCUPIED
    aisle, depth, length = px(2.4), px(1.0), px(6.0)
    x = px(3.0)
    k = 0
    while x + depth < cols - px(4.0):
        y = px(2.5)
        while y + length < rows - px(2.5):
            jitter = int(rng.integers(-2, 3))
            r0, c0 = y + jitter, x
            if k % 5 == 3:  # a shelf the scan only saw the outline of
                img[r0 : r0 + length, c0 : c0 + depth] = UNKNOWN
                img[r0 : r0 + length, c0 : c0 + 2] = OCCUPIED
            else:
                img[r0 : r0 + length, c0 : c0 + depth] = OCCUPIED
            k += 1
            y += length + px(2.0)
        x += depth + aisle
    # a slanted wall near the top left and an unknown room at the bottom left
    n = px(5.0)
    t = np.arange(n)
    rr = px(0.8) + (t * 0.35).astype(int)
    cc = px(0.8) + t
    for dr in range(3):
        img[np.clip(rr + dr, 0, rows - 1), np.clip(cc, 0, cols - 1)] = OCCUPIED
    img[rows - px(2.0) : rows - wall, wall : wall + px(2.0)] = UNKNOWN
    # specks of one or two pixels in the free space
    r = rng.integers(wall, rows - wall, specks)
    c = rng.integers(wall, cols - wall, specks)
    free = img[r, c] == FREE
    img[r[free], c[free]] = OCCUPIED
    two = free & (rng.random(specks) < 0.3)
    img[r[two], np.minimum(c[two] + 1, cols - 1)] = OCCUPIED
    return img
