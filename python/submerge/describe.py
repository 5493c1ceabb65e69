"""Descriptors of images, computed by submerge's own extractors (``submerge describe``):
ORB-BOW (DBoW2 bags of words, as ORB-SLAM3 computes them), HDC (hyperdimensional
aggregation of ORB or other local features) and ONNX models (when the package was built
with ``--features onnx``).

``images`` is a folder (its image files in the order of their names), a list of paths, an
``N x H x W`` (grey) or ``N x H x W x 3`` (RGB) ``uint8`` array, or a list of such images.
Rows follow the order of the images.
"""

from __future__ import annotations

import os
from typing import Any, Optional, Sequence, Tuple

import numpy as np

from . import BowDescriptors, PathLike, SubmergeError, _count, _native, _show, _threads

__all__ = ["hdc", "onnx", "orb_bow", "train_vocabulary", "HAS_ONNX"]

#: Whether this build has ``onnx``.
HAS_ONNX: bool = _native.HAS_ONNX


def _images(images: Any) -> Any:
    if isinstance(images, (str, os.PathLike)):
        return os.fspath(images)
    if isinstance(images, np.ndarray):
        if images.ndim not in (3, 4):
            raise SubmergeError(
                f"`images`: expected N x H x W or N x H x W x 3 uint8, found shape {images.shape}"
            )
        return [_pixels(i) for i in images]
    items = list(images)
    if all(isinstance(i, (str, os.PathLike)) for i in items):
        return [os.fspath(i) for i in items]
    return [_pixels(i) for i in items]


def _pixels(image: Any) -> np.ndarray:
    a = np.asarray(image)
    if a.dtype != np.uint8:
        raise SubmergeError(f"`images`: expected uint8 pixels, found {a.dtype}")
    return np.ascontiguousarray(a)


def orb_bow(
    images: Any,
    vocabulary: PathLike,
    *,
    features: int = 1000,
    threads: Optional[int] = None,
    progress: bool = True,
) -> BowDescriptors:
    """The ORB-BOW descriptor of every image with a DBoW2 text vocabulary (ORB-SLAM3's
    ``ORBvoc.txt`` or one from :func:`train_vocabulary`), ``features`` ORB features per
    image. Pass the result to :func:`submerge.evaluate` as a descriptor."""
    indptr, indices, data, words, timestamps = _native.orb_bow(
        _images(images), os.fspath(vocabulary), _count(features, "features", 1), _threads(threads), _show(progress)
    )
    return BowDescriptors(indptr, indices, data, words, timestamps)


def hdc(
    images: Any = None,
    *,
    local_features: Optional[PathLike] = None,
    dims: int = 4096,
    grid_x: int = 5,
    grid_y: int = 7,
    seed: int = 1,
    features: int = 1000,
    basis: Optional[PathLike] = None,
    save_basis: Optional[PathLike] = None,
    threads: Optional[int] = None,
    progress: bool = True,
) -> np.ndarray:
    """HDC descriptors (``N x dims`` float32) of the ORB features of ``images``, or of the
    local features in ``local_features`` (``.npz``). ``grid_x`` x ``grid_y`` position
    attractors; ``seed`` draws the projection (or ``basis`` reads a saved one;
    ``save_basis`` saves the one used). Rows follow the images' order."""
    rows = _native.hdc(
        None if images is None else _images(images),
        None if local_features is None else os.fspath(local_features),
        _count(dims, "dims", 1),
        _count(grid_x, "grid_x", 1),
        _count(grid_y, "grid_y", 1),
        _count(seed, "seed"),
        _count(features, "features", 1),
        None if basis is None else os.fspath(basis),
        None if save_basis is None else os.fspath(save_basis),
        _threads(threads),
        _show(progress),
    )
    return rows


def onnx(
    images: Any,
    model: PathLike,
    *,
    size: Optional[Tuple[int, int]] = None,
    mean: Optional[Sequence[float]] = None,
    std: Optional[Sequence[float]] = None,
    batch: int = 1,
    threads: Optional[int] = None,
    progress: bool = True,
) -> np.ndarray:
    """Descriptors (``N x D`` float32, L2-normalised) of ``images`` by an ONNX model
    (tract, pure Rust): RGB scaled to [0, 1], resized to ``size`` = (height, width) (the
    model's own when fixed), normalised by ``mean`` and ``std`` (ImageNet's by default),
    ``batch`` images per inference call (1, the default, is the fastest: calls run in
    parallel). Needs a build with ``--features onnx``; with ``--features
    onnx,libjpeg-turbo`` JPEGs are decoded as PIL decodes them, so that the model sees the
    pixels of a PIL pipeline."""
    if not HAS_ONNX:
        raise SubmergeError(
            "this submerge was built without ONNX support; install it with "
            'MATURIN_PEP517_ARGS="--features onnx" pip install .'
        )
    rows = _native.onnx(
        _images(images),
        os.fspath(model),
        None if size is None else (int(size[0]), int(size[1])),
        None if mean is None else [float(x) for x in mean],
        None if std is None else [float(x) for x in std],
        _count(batch, "batch", 1),
        _threads(threads),
        _show(progress),
    )
    return rows


def train_vocabulary(
    images: Any,
    out: PathLike,
    *,
    k: int = 10,
    levels: int = 6,
    seed: int = 1,
    features: int = 1000,
    threads: Optional[int] = None,
    progress: bool = True,
) -> str:
    """Trains a DBoW2 vocabulary (``k`` branches, ``levels`` levels) on the ORB features of
    ``images`` and writes it to ``out`` in ORB-SLAM's text format; returns the summary line."""
    return _native.train_vocabulary(
        _images(images),
        os.fspath(out),
        _count(k, "k", 2),
        _count(levels, "levels", 1),
        _count(seed, "seed"),
        _count(features, "features", 1),
        _threads(threads),
        _show(progress),
    )
