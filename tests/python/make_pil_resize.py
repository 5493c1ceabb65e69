"""Writes tests/data/pil_bilinear.npz: a random 48 x 64 RGB image (`input`, H x W x 3 uint8)
and PIL's `Image.resize((W, H), Image.BILINEAR)` of it at several sizes (`out_HxW`), which
the test of submerge's resize must reproduce exactly.

Usage: python3 tests/python/make_pil_resize.py tests/data
"""

import sys
from pathlib import Path

import numpy as np
from PIL import Image

# (40, 61) and (27, 54) have their vertical pass first in Pillow 13, (28, 54) just not.
SIZES = [(11, 16), (40, 61), (48, 20), (100, 90), (13, 64), (48, 64), (28, 54), (27, 54)]


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "tests/data")
    rng = np.random.default_rng(7)
    # Smooth structure plus noise, so that both passes matter.
    y, x = np.mgrid[0:48, 0:64]
    base = 128 + 90 * np.sin(x / 5.0)[..., None] * np.cos(y / 7.0)[..., None]
    img = np.clip(base + rng.integers(-40, 41, (48, 64, 3)), 0, 255).astype(np.uint8)
    arrays = {"input": img}
    for h, w in SIZES:
        arrays[f"out_{h}x{w}"] = np.asarray(Image.fromarray(img).resize((w, h), Image.BILINEAR))
    np.savez(out / "pil_bilinear.npz", **arrays)


if __name__ == "__main__":
    main()
