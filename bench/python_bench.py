"""The Python call next to the CLI on the same input: wall time, user+sys CPU time and peak
memory of `submerge.evaluate` on a descriptor array in memory, against `submerge evaluate`
on the same files, at 1 and 2 threads, each in a fresh process.

    submerge bench --frames 11926 --dim 2048 --submaps 60 --dir /tmp/bench_in
    python bench/python_bench.py /tmp/bench_in [--binary target/release/submerge]

Prints a Markdown table. "over the array" is the peak resident memory of the process
minus its resident memory just before the call (the descriptors already loaded): what the
call itself adds. For the CLI it is the whole process's peak (the `.npy` is memory-mapped).
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import pathlib
import subprocess
import sys

CHILD = r"""
import json, os, resource, sys, time
import numpy as np
import submerge
slam, gt, desc, threads, layout = sys.argv[1:6]
x = np.load(desc)
if layout == "fortran":
    x = np.asfortranarray(x)
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
before = rss()
t0, r0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
ev = submerge.evaluate(slam, gt, {"d": x}, threads=int(threads), progress=False)
t1, r1 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
peak = r1.ru_maxrss * 1024
print(json.dumps({"wall": t1 - t0, "cpu": (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
                  "peak": peak, "over": peak - before, "array": x.nbytes, "json": ev.to_json()}))
"""


def python_call(slam, gt, desc, threads, layout):
    out = subprocess.run([sys.executable, "-c", CHILD, slam, gt, desc, str(threads), layout],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def cli_call(binary, slam, gt, desc, threads, json_path):
    cmd = ["/usr/bin/time", "-f", "%e %U %S %M", binary, "--quiet", "--threads", str(threads), "evaluate",
           "--slam", slam, "--gt", gt, "--descriptors", f"d={desc}", "--json", json_path]
    p = subprocess.run(cmd, capture_output=True, text=True, check=True)
    wall, user, sys_, kb = p.stderr.strip().splitlines()[-1].split()
    return {"wall": float(wall), "cpu": float(user) + float(sys_), "peak": int(kb) * 1024}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--binary", default="target/release/submerge")
    a = ap.parse_args()
    d = pathlib.Path(a.dir)
    slam = str(d / "slam.txt") if (d / "slam.txt").exists() else str(next(iter(sorted(d.glob("slam*")))))
    gt = str(next(iter(sorted(d.glob("gt*")))))
    desc = str(next(iter(sorted(glob.glob(str(d / "*.npy"))))))
    mb = 1 << 20
    print("| run | threads | wall s | user+sys s | peak MB | over the array MB | same JSON |")
    print("|---|---|---|---|---|---|---|")
    for threads in (1, 2):
        json_path = str(d / f"cli-{threads}.json")
        c = cli_call(a.binary, slam, gt, desc, threads, json_path)
        text = pathlib.Path(json_path).read_text()
        print(f"| CLI `evaluate` | {threads} | {c['wall']:.2f} | {c['cpu']:.2f} | {c['peak'] / mb:.0f} | - | - |")
        for layout in ("c", "fortran"):
            p = python_call(slam, gt, desc, threads, layout)
            name = "Python, float32 C array" if layout == "c" else "Python, Fortran array (copied)"
            same = "yes" if p["json"] == text else "NO"
            print(f"| {name} | {threads} | {p['wall']:.2f} | {p['cpu']:.2f} | {p['peak'] / mb:.0f} | "
                  f"{p['over'] / mb:.0f} | {same} |")
    print(f"\ndescriptors: {os.path.getsize(desc) / mb:.0f} MB ({desc})")


if __name__ == "__main__":
    main()
