#!/usr/bin/env python3
"""Generated inputs of the VPR benchmark protocol at any size, for `bench/vpr_benchmark.sh`.

A city of streets on a grid (one every `--block` metres, both directions), database images
every metre or so along the streets, queries at random places on the streets a few metres
off. Descriptors are unit vectors that vary smoothly with the position (random Fourier
features of the position, length scale `--scale` metres) plus noise of their own, so that
nearby images are similar and R@N is neither 0 nor 1. Written in chunks (memory stays small
whatever the size):

    DIR/db.npy, DIR/queries.npy          float32, rows x dim
    DIR/db_positions.npy, DIR/query_positions.npy   float64, rows x 2 (UTM east, north)
    DIR/positions.npz                    utmDb, utmQ, posDistThr (Patch-NetVLAD's layout)

    python3 bench/vpr_benchmark_data.py --db 1000000 --queries 2000 --dim 512 --out DIR
"""

import argparse
import os

import numpy as np

CHUNK = 65536


def street_points(rng, n, block, side):
    """`n` points on the streets of a `side` x `side` metre grid (streets every `block` m)."""
    lines = int(side // block) + 1
    horizontal = rng.random(n) < 0.5
    along = rng.random(n) * side
    street = rng.integers(0, lines, n) * block
    east = np.where(horizontal, along, street)
    north = np.where(horizontal, street, along)
    return np.stack([east + 500000.0, north + 4000000.0], axis=1)


def descriptors(points, w, b, noise, rng):
    """Unit rows: cos(points W + b) plus Gaussian noise, normalised."""
    x = np.cos(points @ w + b)
    x += rng.standard_normal(x.shape) * noise
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    return x.astype(np.float32)


def write(path, n, dim, points, w, b, noise, rng):
    out = np.lib.format.open_memmap(path, mode="w+", dtype=np.float32, shape=(n, dim))
    for start in range(0, n, CHUNK):
        end = min(n, start + CHUNK)
        out[start:end] = descriptors(points[start:end], w, b, noise, rng)
    out.flush()
    del out


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--db", type=int, default=1_000_000)
    p.add_argument("--queries", type=int, default=2000)
    p.add_argument("--dim", type=int, default=512)
    p.add_argument("--block", type=float, default=100.0, help="metres between streets")
    p.add_argument("--scale", type=float, default=15.0, help="length scale of the descriptors (m)")
    p.add_argument("--noise", type=float, default=1.5, help="noise per value")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", required=True)
    args = p.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    # street length = db images (about one per metre)
    lines = max(2, int(np.sqrt(args.db / (2 * args.block))))
    side = lines * args.block
    db_points = street_points(rng, args.db, args.block, side)
    q_points = street_points(rng, args.queries, args.block, side)
    q_points += rng.uniform(-3.0, 3.0, q_points.shape)
    w = rng.standard_normal((2, args.dim)) / args.scale
    b = rng.uniform(0, 2 * np.pi, args.dim)
    write(os.path.join(args.out, "db.npy"), args.db, args.dim, db_points, w, b, args.noise, rng)
    write(os.path.join(args.out, "queries.npy"), args.queries, args.dim, q_points, w, b, args.noise, rng)
    np.save(os.path.join(args.out, "db_positions.npy"), db_points)
    np.save(os.path.join(args.out, "query_positions.npy"), q_points)
    np.savez(os.path.join(args.out, "positions.npz"), utmDb=db_points, utmQ=q_points, posDistThr=25)
    print(f"{args.db} database and {args.queries} query descriptors of {args.dim} values, "
          f"streets every {args.block:g} m over {side:g} m, in {args.out}")


if __name__ == "__main__":
    main()
