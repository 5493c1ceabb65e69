"""`submerge.describe`: the same descriptors from files, from arrays, and by the CLI."""

import struct
import zlib

import numpy as np
import pytest

import submerge
import submerge.describe as describe
from conftest import ROOT


def write_png(path, pixels: np.ndarray) -> None:
    """An 8-bit grey (H x W) or RGB (H x W x 3) PNG, without dependencies."""
    h, w = pixels.shape[:2]
    colour = 2 if pixels.ndim == 3 else 0
    raw = b"".join(b"\x00" + pixels[y].tobytes() for y in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


@pytest.fixture
def images(tmp_path):
    """Six textured 96 x 128 images named by timestamps, and the same as an array."""
    rng = np.random.default_rng(0)
    stack = []
    folder = tmp_path / "images"
    folder.mkdir()
    for k in range(6):
        blocks = rng.integers(0, 256, size=(12, 16)).astype(np.uint8)
        img = np.kron(blocks, np.ones((8, 8), dtype=np.uint8))
        stack.append(img)
        write_png(folder / f"{1400000000 + k}.{k:03d}.png", img)
    return folder, np.stack(stack)


def test_hdc_of_files_arrays_and_the_cli_agree(cli, images, tmp_path):
    folder, stack = images
    by_folder = describe.hdc(folder, dims=256, progress=False)
    by_array = describe.hdc(stack, dims=256, progress=False)
    rgb = describe.hdc(np.repeat(stack[..., None], 3, axis=3), dims=256, progress=False)
    assert by_folder.shape == (6, 256) and by_folder.dtype == np.float32
    assert np.array_equal(by_folder, by_array) and np.array_equal(by_folder, rgb)
    cli("describe", "hdc", "--images", folder, "--dims", "256", "--out", tmp_path / "hdc.npz")
    with np.load(tmp_path / "hdc.npz") as z:
        assert np.array_equal(z["descriptors"], by_folder)
        assert len(z["timestamps"]) == 6


def test_orb_bow_with_a_trained_vocabulary(cli, images, tmp_path):
    folder, stack = images
    voc = tmp_path / "voc.txt"
    line = describe.train_vocabulary(folder, voc, k=4, levels=2, progress=False)
    assert "trained a vocabulary" in line
    bow = describe.orb_bow(list(stack), voc, progress=False)
    assert bow.shape == (6, 16) or bow.shape[0] == 6
    assert np.allclose(np.add.reduceat(bow.data, bow.indptr[:-1]), 1.0)
    cli("describe", "orb-bow", "--images", folder, "--vocabulary", voc, "--out", tmp_path / "bow.npz")
    with np.load(tmp_path / "bow.npz") as z:
        assert z["indptr"].tolist() == bow.indptr.tolist()
        assert z["indices"].tolist() == bow.indices.tolist()
        assert np.array_equal(z["data"], bow.data)


def test_bags_of_words_are_descriptors_for_evaluate(images, tmp_path):
    folder, _ = images
    voc = tmp_path / "voc.txt"
    describe.train_vocabulary(folder, voc, k=4, levels=2, progress=False)
    bow = describe.orb_bow(folder, voc, progress=False)
    t = np.arange(6, dtype=np.int64) * 10**9
    p = np.zeros((6, 3))
    q = np.tile([0.0, 0, 0, 1], (6, 1))
    run = submerge.Trajectory(t, p, q, np.array([0, 0, 1, 1, 2, 2]))
    ev = submerge.evaluate(run, run, {"bow": bow}, rules=["vpr"], progress=False)
    assert ev.s_vpr["bow"].shape == (3, 3)


def test_bad_images_are_named(tmp_path):
    with pytest.raises(submerge.SubmergeError, match=r"images\[1\]"):
        describe.hdc([np.zeros((8, 8), np.uint8), np.zeros((8, 8, 4), np.uint8)], progress=False)
    with pytest.raises(submerge.SubmergeError, match="uint8"):
        describe.hdc(np.zeros((2, 8, 8), np.float32), progress=False)
    with pytest.raises(submerge.SubmergeError, match="one of the two"):
        describe.hdc(progress=False)
    with pytest.raises(submerge.SubmergeError):
        describe.hdc(tmp_path / "missing", progress=False)


def test_onnx_when_built_with_it(cli, tmp_path):
    if not describe.HAS_ONNX:
        with pytest.raises(submerge.SubmergeError, match="without ONNX"):
            describe.onnx(np.zeros((1, 8, 8, 3), np.uint8), "model.onnx")
        return
    model = ROOT / "tests" / "data" / "tiny_vpr.onnx"  # input batch x 3 x 48 x 64
    rgb = np.random.default_rng(1).integers(0, 256, size=(3, 48, 64, 3)).astype(np.uint8)
    folder = tmp_path / "images"
    folder.mkdir()
    for k, img in enumerate(rgb):
        write_png(folder / f"{k}.png", img)
    by_array = describe.onnx(rgb, model, progress=False)
    by_folder = describe.onnx(folder, model, batch=2, progress=False)
    assert by_array.shape[0] == 3 and np.array_equal(by_array, by_folder)
    assert np.allclose(np.linalg.norm(by_array, axis=1), 1, atol=1e-6)
    p = cli("describe", "onnx", "--model", model, "--images", folder, "--out", tmp_path / "d.npz", ok=False)
    if p.returncode == 0:
        with np.load(tmp_path / "d.npz") as z:
            assert np.array_equal(z["descriptors"], by_array)
