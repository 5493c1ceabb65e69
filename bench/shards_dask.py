"""`vpr-eval`'s benchmark form unsharded (one process, 2 threads) against 2 Dask workers x 1
thread, alternating, on the same files; then the merge of 100 partials alone.
    python bench/shards_dask.py DATA_DIR [--rounds 2] [--shards 2,8]
DATA_DIR holds db.npy, queries.npy, db_positions.npy, query_positions.npy
(bench/vpr_benchmark_data.py). Prints a table of wall seconds."""
import argparse
import os
import resource
import subprocess
import tempfile
import time

from dask.distributed import Client, LocalCluster

import submerge

BIN = os.path.join(os.path.dirname(__file__), "..", "target", "release", "submerge")


def flags(data):
    return ["--database", f"m={data}/db.npy", "--queries", f"{data}/queries.npy",
            "--db-positions", f"{data}/db_positions.npy", "--query-positions", f"{data}/query_positions.npy"]


def unsharded(data, out):
    t = time.perf_counter()
    subprocess.run([BIN, "--quiet", "--threads", "2", "vpr-eval", *flags(data), "--json", out], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def sharded(client, data, shards, out):
    t = time.perf_counter()
    r = submerge.vpr_eval(database={"m": f"{data}/db.npy"}, queries=f"{data}/queries.npy",
                          db_positions=f"{data}/db_positions.npy", query_positions=f"{data}/query_positions.npy",
                          executor=client, shards=shards, threads=1, progress=False)
    with open(out, "w") as f:
        f.write(r.to_json())
    return time.perf_counter() - t


def merge_of_100(data, tmp):
    """100 partials of the same inputs, then `submerge merge` alone: wall s and peak MB."""
    parts = []
    for i in range(100):
        p = os.path.join(tmp, f"{i}.part")
        subprocess.run([BIN, "--quiet", "--threads", "2", "vpr-eval", *flags(data), "--shard", f"{i}/100", "--partial", p], check=True)
        parts.append(p)
    out = subprocess.run(["/usr/bin/time", "-f", "%e %M", BIN, "--quiet", "--threads", "2", "merge", *parts, "--json", os.path.join(tmp, "m.json")],
                         check=True, capture_output=True, text=True)
    wall, kb = out.stderr.split()[-2:]
    size = sum(os.path.getsize(p) for p in parts)
    return float(wall), int(kb) / 1024, size / 1e6


def main():
    p = argparse.ArgumentParser()
    p.add_argument("data")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--shards", default="2,8")
    p.add_argument("--merge-100", action="store_true")
    a = p.parse_args()
    tmp = tempfile.mkdtemp(dir=os.getcwd())
    t = time.perf_counter()
    client = Client(LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None))
    print(f"cluster start: {time.perf_counter() - t:.2f} s")
    whole = os.path.join(tmp, "whole.json")
    print("| round | run | wall s | same JSON |\n|---:|---|---:|---|")
    for r in range(1, a.rounds + 1):
        print(f"| {r} | unsharded, 1 process x 2 threads | {unsharded(a.data, whole):.2f} | |", flush=True)
        for n in [int(x) for x in a.shards.split(",")]:
            out = os.path.join(tmp, f"s{n}.json")
            w = sharded(client, a.data, n, out)
            same = open(out, "rb").read() == open(whole, "rb").read()
            print(f"| {r} | {n} shards, 2 Dask workers x 1 thread | {w:.2f} | {same} |", flush=True)
    client.close()
    if a.merge_100:
        wall, mb, size = merge_of_100(a.data, tmp)
        print(f"merge of 100 partials ({size:.1f} MB in all): {wall:.2f} s, peak {mb:.0f} MB")


if __name__ == "__main__":
    main()
