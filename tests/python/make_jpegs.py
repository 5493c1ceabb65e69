"""Writes tests/data/jpeg/: small JPEGs as PIL encodes them (baseline 4:2:0, baseline
4:4:4, progressive, grey; 64 x 48, a smooth pattern plus noise) and `pil_pixels.npz`, the
pixels PIL 13 (libjpeg-turbo 3.2) decodes from each (`<name>`: H x W x 3 uint8 for colour,
H x W for grey), which submerge's libjpeg-turbo decoding must reproduce exactly.

Usage: python3 tests/python/make_jpegs.py tests/data/jpeg
"""

import sys
from pathlib import Path

import numpy as np
from PIL import Image


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "tests/data/jpeg")
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(3)
    y, x = np.mgrid[0:48, 0:64]
    base = np.stack([128 + 100 * np.sin(x / 6.0 + c) * np.cos(y / 5.0) for c in range(3)], -1)
    rgb = Image.fromarray(np.clip(base + rng.integers(-30, 31, base.shape), 0, 255).astype(np.uint8))
    files = {
        "baseline_420": (rgb, dict(quality=85)),
        "baseline_444": (rgb, dict(quality=85, subsampling=0)),
        "progressive": (rgb, dict(quality=85, progressive=True)),
        "grey": (rgb.convert("L"), dict(quality=85)),
    }
    pixels = {}
    for name, (img, options) in files.items():
        path = out / f"{name}.jpg"
        img.save(path, **options)
        decoded = Image.open(path)
        pixels[name] = np.asarray(decoded if decoded.mode == "L" else decoded.convert("RGB"))
    np.savez(out / "pil_pixels.npz", **pixels)


if __name__ == "__main__":
    main()
