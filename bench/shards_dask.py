"""`vpr-eval`'s benchmark form unsharded (one process, 2 threads) against 2 Dask workers x 1
thread, alternating, on the same files; then the merge of 100 partials alone.
    python bench/shards_dask.py DATA_DIR [--rounds 2] [--shards 2,8]
DATA_DIR holds db.npy, queries.npy, db_positions.npy, query_positions.npy
(bench/vpr_benchmark_data.py). Prints a table of wall seconds."""
import argparse
import os
import resource
import shutil
import statistics
import subprocess
import tempfile
import time

import psutil
from dask.distributed import Client, LocalCluster

import submerge

BIN = os.path.join(os.path.dirname(__file__), "..", "target", "release", "submerge")


def flags(data):
    return ["--database", f"m={data}/db.npy", "--queries", f"{data}/queries.npy",
            "--db-positions", f"{data}/db_positions.npy", "--query-positions", f"{data}/query_positions.npy"]


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def own_cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def workers_cpu(client):
    """CPU seconds (user + sys) that the Dask worker processes have used so far."""
    def cpu():
        t = psutil.Process().cpu_times()
        return t.user + t.system
    return sum(client.run(cpu).values())


def unsharded(data, out):
    """Wall and CPU seconds of the one-process command."""
    t, c = time.perf_counter(), children_cpu()
    subprocess.run([BIN, "--quiet", "--threads", "2", "vpr-eval", *flags(data), "--json", out], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t, children_cpu() - c


def sharded(client, data, shards, out):
    """Wall and CPU seconds (the workers' and this process's) of the sharded call."""
    c = workers_cpu(client) + own_cpu()
    t = time.perf_counter()
    r = submerge.vpr_eval(database={"m": f"{data}/db.npy"}, queries=f"{data}/queries.npy",
                          db_positions=f"{data}/db_positions.npy", query_positions=f"{data}/query_positions.npy",
                          executor=client, shards=shards, threads=1, progress=False)
    with open(out, "w") as f:
        f.write(r.to_json())
    wall = time.perf_counter() - t
    return wall, workers_cpu(client) + own_cpu() - c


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
    tmp = tempfile.mkdtemp(prefix=".submerge-bench-", dir=os.getcwd())
    try:
        run(a, tmp)
    finally:
        shutil.rmtree(tmp)


def run(a, tmp):
    """The table (and the merge of 100) with files in `tmp`."""
    t = time.perf_counter()
    client = Client(LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None))
    print(f"cluster start: {time.perf_counter() - t:.2f} s")
    whole = os.path.join(tmp, "whole.json")
    counts = [int(x) for x in a.shards.split(",")]
    runs = {n: [] for n in [0] + counts}
    print("| round | run | wall s | CPU s | same JSON |\n|---:|---|---:|---:|---|")
    for r in range(1, a.rounds + 1):
        w, c = unsharded(a.data, whole)
        runs[0].append((w, c))
        print(f"| {r} | unsharded, 1 process x 2 threads | {w:.2f} | {c:.2f} | |", flush=True)
        for n in counts:
            out = os.path.join(tmp, f"s{n}.json")
            w, c = sharded(client, a.data, n, out)
            runs[n].append((w, c))
            same = open(out, "rb").read() == open(whole, "rb").read()
            print(f"| {r} | {n} shards, 2 Dask workers x 1 thread | {w:.2f} | {c:.2f} | {same} |", flush=True)
    base = [statistics.median(x[i] for x in runs[0]) for i in (0, 1)]
    print("\nmedians: | run | wall s | overhead | CPU s | overhead |\n|---|---:|---:|---:|---:|")
    for n, xs in runs.items():
        med = [statistics.median(x[i] for x in xs) for i in (0, 1)]
        name = "unsharded" if n == 0 else f"{n} shards"
        over = ["" if n == 0 else f"{100 * (m / b - 1):+.1f}%" for m, b in zip(med, base)]
        print(f"| {name} | {med[0]:.2f} | {over[0]} | {med[1]:.2f} | {over[1]} |")
    client.close()
    if a.merge_100:
        wall, mb, size = merge_of_100(a.data, tmp)
        print(f"merge of 100 partials ({size:.1f} MB in all): {wall:.2f} s, peak {mb:.0f} MB")


if __name__ == "__main__":
    main()
