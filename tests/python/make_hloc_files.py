"""Writes HDF5 feature files as hloc writes them (h5py), for the tests of submerge's reader.

    make_hloc_files.py global SLAM.txt DESC.npy OUT_DIR
        hloc's global features of the trajectory's frames (rows of DESC.npy in time order):
        one group per image named `images/<timestamp>.png` (nested), dataset
        `global_descriptor`, in several storage variants, plus `half.npy` (the float16
        values) and `names.h5` (names without numbers, rows in lexicographic order).
    make_hloc_files.py local IMAGES_DIR OUT_DIR
        hloc's local features of per-image `.npz` files (keypoints K x 2, descriptors K x d,
        image_size): `feats.h5` (descriptors d x K, as hloc stores them) and `feats-half.h5`
        (hloc's as_half), plus `half/` (the float16 values as per-image `.npz`).
    make_hloc_files.py fixtures OUT_DIR
        the small files committed under tests/data/hloc.
"""

import sys
from pathlib import Path

import h5py
import numpy as np


def write_groups(path, items, libver="latest", **dataset_options):
    """items: (group name, {dataset: array}); as hloc's extract_features writes them."""
    with h5py.File(path, "w", libver=libver) as f:
        for name, datasets in items:
            g = f.create_group(name)
            for key, value in datasets.items():
                g.create_dataset(key, data=value, **dataset_options)
            if "keypoints" in datasets:
                g["keypoints"].attrs["uncertainty"] = 1.25


def stamps(slam):
    """The trajectory's timestamps as written (text), in time order."""
    rows = [l.split() for l in Path(slam).read_text().splitlines() if l and not l.startswith("#")]
    return sorted({r[0] for r in rows}, key=float)


def global_files(slam, desc, out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    x = np.load(desc)
    names = [f"images/{t}.png" for t in stamps(slam)]
    assert len(names) == len(x), (len(names), x.shape)
    items = [(n, {"global_descriptor": row}) for n, row in zip(names, x)]
    # reversed creation order: the reader must sort by name, not trust the file's order
    write_groups(out / "hloc.h5", items[::-1])
    half = x.astype(np.float16)
    np.save(out / "half.npy", half)
    write_groups(out / "half.h5", [(n, {"global_descriptor": r}) for n, r in zip(names, half)])
    write_groups(out / "gzip.h5", items, libver="v114", chunks=True, compression="gzip",
                 compression_opts=4, shuffle=True)
    write_groups(out / "fletcher.h5", items, libver="earliest", chunks=True,
                 compression="gzip", fletcher32=True)
    write_groups(out / "f64.h5", [(n, {"global_descriptor": r.astype(np.float64)})
                                  for n, r in zip(names, x)], libver="earliest")
    write_groups(out / "latest-gzip.h5", items, chunks=True, compression="gzip")
    write_groups(out / "names.h5", [(f"frame_{k:06d}.png", {"global_descriptor": r})
                                    for k, r in enumerate(x)])


def local_files(images, out):
    out = Path(out)
    (out / "half").mkdir(parents=True, exist_ok=True)
    items, half_items = [], []
    for p in sorted(Path(images).glob("*.npz")):
        a = np.load(p)
        k = len(a["keypoints"])
        d = {
            "keypoints": a["keypoints"].astype(np.float32),
            "descriptors": np.ascontiguousarray(a["descriptors"].T.astype(np.float32)),
            "scores": np.linspace(1, 0, k, dtype=np.float32),
            "image_size": np.asarray(a["image_size"]).astype(np.int64),
        }
        items.append((f"{p.stem}.png", d))
        h = {key: (v.astype(np.float16) if v.dtype == np.float32 else v) for key, v in d.items()}
        half_items.append((f"{p.stem}.png", h))
        np.savez(out / "half" / p.name, keypoints=h["keypoints"], descriptors=h["descriptors"].T,
                 image_size=a["image_size"])
    write_groups(out / "feats.h5", items)
    write_groups(out / "feats-half.h5", half_items)


def fixtures(out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = [f"mav0/cam0/data/{1403715273262142976 + 50_000_000 * k}.png" for k in range(6)]
    x = (np.arange(6 * 8, dtype=np.float32).reshape(6, 8) % 7 - 3) / 4
    write_groups(out / "global.h5", [(n, {"global_descriptor": r}) for n, r in zip(names, x)])
    write_groups(out / "global-half.h5",
                 [(n, {"global_descriptor": r.astype(np.float16)}) for n, r in zip(names, x)])
    rng = np.random.default_rng(3)
    items = []
    for k, count in enumerate([5, 0, 3]):
        items.append((f"{1403715273262142976 + 50_000_000 * k}.png", {
            "keypoints": (rng.random((count, 2)) * [640, 480]).astype(np.float32),
            "descriptors": rng.standard_normal((16, count)).astype(np.float32),
            "scores": rng.random(count).astype(np.float32),
            "image_size": np.array([640, 480], dtype=np.int64),
        }))
    write_groups(out / "local.h5", items)
    hostile(out / "hostile")


def hostile(out):
    """Small files that once crashed or exhausted a reader: each must give one line."""
    out.mkdir(parents=True, exist_ok=True)
    size = np.array([640, 480], dtype=np.int64)
    empty = np.zeros((0, 2), dtype=np.float32)
    write_groups(out / "keypoints-0x0.h5", [("1.png", {
        "keypoints": np.zeros((0, 0), dtype=np.float32),
        "descriptors": np.zeros((16, 0), dtype=np.float32), "image_size": size})])
    write_groups(out / "descriptors-1d.h5", [("1.png", {
        "keypoints": empty, "descriptors": np.ones(16, dtype=np.float32), "image_size": size})])
    with h5py.File(out / "declared-huge.h5", "w", libver="latest") as f:
        f.create_dataset("1.png/global_descriptor", shape=(2**38,), dtype="f2", chunks=(4096,))
    with h5py.File(out / "cycle.h5", "w", libver="latest") as f:
        g = f.create_group("a")
        g.create_group("1.png").create_dataset("global_descriptor", data=np.ones(4, np.float32))
        g["loop"] = g
    with h5py.File(out / "bfloat16.h5", "w", libver="latest") as f:
        bf16 = h5py.h5t.IEEE_F16LE.copy()
        bf16.set_fields(15, 7, 8, 0, 7)
        bf16.set_ebias(127)
        d = f.create_dataset("1.png/global_descriptor", shape=(4,), dtype=h5py.Datatype(bf16))
        d.id.write(h5py.h5s.ALL, h5py.h5s.ALL, np.full(4, 0x3F80, dtype=np.uint16), mtype=bf16)


if __name__ == "__main__":
    {"global": global_files, "local": local_files, "fixtures": fixtures}[sys.argv[1]](*sys.argv[2:])
