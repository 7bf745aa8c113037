"""Image files of occupancy maps: a small reader of binary (P5) and ASCII (P2) PGM, and
Pillow for everything else (PNG...), as grey shades in [0, 1] with an opacity mask."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..errors import WorldError

__all__ = ["read_pgm", "read_image", "MAX_PIXELS"]

#: Largest image accepted [pixels]; larger ones are refused before they are decoded.
MAX_PIXELS = 100_000_000


def _header_tokens(data: bytes, n: int, src: str) -> tuple[list[bytes], int]:
    """The first ``n`` whitespace-separated tokens of a PGM header (comments skipped) and
    the offset just after the last one."""
    toks: list[bytes] = []
    i = 2
    while len(toks) < n:
        while i < len(data) and data[i : i + 1].isspace():
            i += 1
        if i < len(data) and data[i : i + 1] == b"#":
            while i < len(data) and data[i : i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        j = i
        while j < len(data) and not data[j : j + 1].isspace() and data[j : j + 1] != b"#":
            j += 1
        if j == i:
            raise WorldError(f"{src}: truncated PGM header")
        toks.append(data[i:j])
        i = j
    return toks, i


def read_pgm(path: str | Path, max_pixels: int = MAX_PIXELS) -> tuple[np.ndarray, int]:
    """Read a binary (P5) or ASCII (P2) PGM image.

    Returns
    -------
    image : numpy.ndarray
        ``(H, W)`` integer grey values, row 0 at the top.
    maxval : int
        The white value of the file (255 for 8-bit images).

    Raises
    ------
    WorldError
        When the file is unreadable, not a PGM, truncated, or larger than ``max_pixels``.
    """
    src = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as e:
        raise WorldError(f"{src}: cannot read the image ({e.strerror})") from e
    magic = data[:2]
    if magic not in (b"P2", b"P5"):
        raise WorldError(f"{src}: not a PGM image (magic {magic!r}, expected P2 or P5)")
    toks, off = _header_tokens(data, 3, src)
    try:
        w, h, maxval = (int(t) for t in toks)
    except ValueError:
        raise WorldError(f"{src}: bad PGM header {b' '.join(toks)[:60]!r}") from None
    if w <= 0 or h <= 0 or not (0 < maxval < 65536):
        raise WorldError(f"{src}: bad PGM header: width {w}, height {h}, maxval {maxval}")
    if w * h > max_pixels:
        raise WorldError(
            f"{src}: image is {w} x {h} = {w * h} pixels, above the limit of {max_pixels}"
        )
    if magic == b"P5":
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype("u1")
        start = off + 1  # exactly one whitespace byte after maxval
        need = w * h * dtype.itemsize
        if len(data) - start < need:
            raise WorldError(
                f"{src}: truncated PGM data ({len(data) - start} bytes, expected {need})"
            )
        img = np.frombuffer(data, dtype=dtype, count=w * h, offset=start).reshape(h, w)
    else:
        body = data[off:].split(b"#")[0] if b"#" in data[off:] else data[off:]
        try:
            vals = np.array(body.split(), dtype=np.int64)
        except ValueError:
            raise WorldError(f"{src}: non-numeric value in ASCII PGM data") from None
        if len(vals) < w * h:
            raise WorldError(f"{src}: truncated PGM data ({len(vals)} values, expected {w * h})")
        img = vals[: w * h].reshape(h, w)
    if img.max(initial=0) > maxval:
        raise WorldError(f"{src}: PGM value {int(img.max())} above maxval {maxval}")
    return img.astype(np.int64), maxval


def read_image(path: Path, src: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Grey shade in [0, 1] ``(H, W)`` and opacity mask (None when opaque) of an image file."""
    try:
        with path.open("rb") as f:
            head = f.read(2)
    except OSError as e:
        raise WorldError(f"{src}: cannot read the image ({e.strerror})") from e
    if head in (b"P2", b"P5"):
        img, maxval = read_pgm(path)
        return img / maxval, None
    from PIL import Image, UnidentifiedImageError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(path)
            w, h = im.size
            if w * h > MAX_PIXELS:
                raise WorldError(
                    f"{src}: image is {w} x {h} = {w * h} pixels, above the limit of {MAX_PIXELS}"
                )
            im.load()
    except UnidentifiedImageError:
        raise WorldError(f"{src}: not an image (expected PGM or PNG)") from None
    except (OSError, ValueError, Image.DecompressionBombError) as e:
        raise WorldError(f"{src}: cannot decode the image ({e})") from None
    alpha = None
    if im.mode in ("I;16", "I;16B", "I;16L", "I"):
        a = np.asarray(im, dtype=np.float64)
        shade = a / (65535.0 if a.max(initial=0) > 255 or im.mode.startswith("I;16") else 255.0)
    else:
        if im.mode not in ("L", "LA", "RGB", "RGBA"):
            im = im.convert("RGBA" if "A" in im.mode or "transparency" in im.info else "RGB")
        a = np.asarray(im, dtype=np.float64)
        if a.ndim == 2:
            shade = a / 255.0
        else:
            ch = a.shape[2]
            colour = a[..., :3] if ch >= 3 else a[..., :1]
            shade = colour.mean(axis=2) / 255.0  # the channel average, as map_server
            if ch in (2, 4):
                alpha = a[..., -1] < 255
    return np.clip(shade, 0.0, 1.0), alpha
