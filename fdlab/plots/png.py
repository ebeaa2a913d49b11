"""PNG files of rendered plots, written from the canvas's pixels with zlib.

Pillow, which matplotlib's ``savefig`` uses, picks a filter for every row of the image
by trying all five PNG filters; for a 1320 x 792 plot that is about 50 ms of the
encoding, more than drawing the data of the plot costs. A plot is mostly flat colour,
which deflate packs about as well unfiltered: rows with PNG filter 0 ("None") at zlib
level 1 encode in about 15 ms and make files of the same size within a few percent
(measured on the 65 plots of the paper campaign: 78 KB against Pillow's 81 KB).

The file is 8-bit RGB (the figures are opaque: their alpha channel is 255 everywhere),
with a ``Software`` text chunk naming fdlab.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from fdlab.atomic import atomic_path

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: zlib level of the image data: 1 packs plots within a few percent of level 6 at half
#: the time (see the module doc)
ZLIB_LEVEL = 1


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (struct.pack(">I", len(data)) + kind + data
            + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)) & 0xFFFFFFFF))


def png_bytes(rgba: np.ndarray) -> bytes:
    """The PNG file of the pixels ``rgba`` (height x width x 4 or x 3, uint8), as RGB."""
    pixels = np.asarray(rgba)
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] not in (3, 4):
        raise ValueError(f"expected height x width x 3 or 4 uint8 pixels, got "
                         f"{pixels.dtype} {pixels.shape}")
    height, width = pixels.shape[:2]
    if height == 0 or width == 0:
        raise ValueError(f"a PNG needs at least one pixel, got {width} x {height}")
    rows = np.zeros((height, 1 + 3 * width), np.uint8)  # byte 0 of each row: filter 0
    rows[:, 1:].reshape(height, width, 3)[...] = pixels[:, :, :3]
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8-bit RGB
    return b"".join((_SIGNATURE, _chunk(b"IHDR", header),
                     _chunk(b"tEXt", b"Software\x00fdlab"),
                     _chunk(b"IDAT", zlib.compress(rows.tobytes(), ZLIB_LEVEL)),
                     _chunk(b"IEND", b"")))


def write_png(path: str | Path, rgba: np.ndarray) -> Path:
    """Write the pixels ``rgba`` as a PNG file at ``path``, atomically."""
    path = Path(path)
    data = png_bytes(rgba)
    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)
    return path


def write_canvas(path: str | Path, canvas) -> Path:
    """Write what an Agg ``canvas`` (``FigureCanvasAgg``) has drawn as a PNG file at
    ``path``, atomically."""
    return write_png(path, np.asarray(canvas.buffer_rgba()))
