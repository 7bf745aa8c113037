"""Synthetic map_server images of a warehouse: outer walls, rows of shelves (some drawn as
grey unknown blocks, as SLAM leaves them), a slanted wall, grey unknown rooms and specks of
noise. Used for the bundled example map and the map benchmark; values are 8-bit grey
(0 black = occupied, 205 grey = unknown, 254 white = free)."""

from __future__ import annotations

import numpy as np

__all__ = ["warehouse_image", "street_image", "rooms_image"]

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


def street_image(
    rows: int = 512, cols: int = 512, seed: int = 0, unknown: float = 0.1
) -> np.ndarray:
    """A ``(rows, cols)`` uint8 street map at about 1 m/pixel: city blocks (occupied, a fraction
    ``unknown`` of them grey unknown) between streets 3 to 9 pixels wide, with a border wall,
    some blocks split by an alley and specks of one pixel in the streets."""
    rng = np.random.default_rng(seed)
    img = np.full((rows, cols), OCCUPIED, dtype=np.uint8)

    def cuts(n: int) -> list[tuple[int, int]]:
        out, x = [], 1 + int(rng.integers(2, 6))
        while x < n - 12:
            width = int(rng.integers(3, 10))
            out.append((x, min(n - 1, x + width)))
            x += width + int(rng.integers(12, 45))
        return out

    r_streets, c_streets = cuts(rows), cuts(cols)
    for a, b in r_streets:
        img[a:b, 1:-1] = FREE
    for a, b in c_streets:
        img[1:-1, a:b] = FREE
    # blocks: between consecutive streets; some grey, some split by an alley
    r_edges = [(r_streets[k][1], r_streets[k + 1][0]) for k in range(len(r_streets) - 1)]
    c_edges = [(c_streets[k][1], c_streets[k + 1][0]) for k in range(len(c_streets) - 1)]
    for r0, r1 in r_edges:
        for c0, c1 in c_edges:
            u = rng.random()
            if u < unknown:
                img[r0:r1, c0:c1] = UNKNOWN
            elif u < unknown + 0.25 and c1 - c0 > 10:
                m = (c0 + c1) // 2
                img[r0:r1, m - 1 : m + 2] = FREE
    # specks in the streets
    n = rows * cols // 2000
    r, c = rng.integers(1, rows - 1, n), rng.integers(1, cols - 1, n)
    free = img[r, c] == FREE
    img[r[free], c[free]] = OCCUPIED
    return img


def rooms_image(rows: int = 512, cols: int = 512, seed: int = 0) -> np.ndarray:
    """A ``(rows, cols)`` uint8 floor plan at about 0.1 m/pixel: rooms 40 to 90 pixels a side
    with walls 2 pixels thick, each room opened to its right and lower neighbours by a door
    10 to 14 pixels wide, a few pieces of furniture per room and a border wall."""
    rng = np.random.default_rng(seed)
    img = np.full((rows, cols), FREE, dtype=np.uint8)

    def lines(n: int) -> list[int]:
        out, x = [0], 0
        while True:
            x += int(rng.integers(40, 91))
            if x > n - 40:
                break
            out.append(x)
        return out + [n - 2]

    rl, cl = lines(rows), lines(cols)
    for r in rl:
        img[r : r + 2, :] = OCCUPIED
    for c in cl:
        img[:, c : c + 2] = OCCUPIED
    for i in range(len(rl) - 1):
        for j in range(len(cl) - 1):
            r0, r1, c0, c1 = rl[i] + 2, rl[i + 1], cl[j] + 2, cl[j + 1]
            door = int(rng.integers(10, 15))
            if j + 1 < len(cl) - 1:  # a door in the right wall
                d = int(rng.integers(r0 + 2, max(r0 + 3, r1 - door - 2)))
                img[d : d + door, c1 : c1 + 2] = FREE
            if i + 1 < len(rl) - 1:  # a door in the lower wall
                d = int(rng.integers(c0 + 2, max(c0 + 3, c1 - door - 2)))
                img[r1 : r1 + 2, d : d + door] = FREE
            for _ in range(int(rng.integers(0, 3))):  # furniture, away from the doors
                hh, ww = int(rng.integers(4, 12)), int(rng.integers(4, 12))
                if r1 - r0 > hh + 24 and c1 - c0 > ww + 24:
                    a = int(rng.integers(r0 + 12, r1 - hh - 12))
                    b = int(rng.integers(c0 + 12, c1 - ww - 12))
                    img[a : a + hh, b : b + ww] = OCCUPIED
    return img
