#!/usr/bin/env python3
"""Run submerge's compiled AMX micro_kernel (machine code taken from a release test binary)
in Bochs and compare its 32 x 32 block with numpy.

Usage: check_micro_kernel.py [TEST_BINARY]
Without an argument: the newest target/release/deps/submerge_core-* built by
`cargo test --release -p submerge-core --lib --no-run` (CARGO_TARGET_DIR is honoured).
"""
import glob
import os
import re
import struct
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
from amxemu import assemble, missing, run  # noqa: E402

SYMBOL = "submerge_core::kernels::amx::micro_kernel"
BUILD_CMD = "cargo test --release -p submerge-core --lib --no-run"


def newest_test_binary():
    """The newest submerge_core-<hash> test executable under the target directory, or None."""
    target = os.environ.get("CARGO_TARGET_DIR") or os.path.join(ROOT, "target")
    found = [p for p in glob.glob(os.path.join(target, "release", "deps", "submerge_core-*"))
             if not p.endswith(".d") and os.path.isfile(p) and os.access(p, os.X_OK)]
    return max(found, key=os.path.getmtime) if found else None


def extract(binary):
    """The bytes of SYMBOL's compiled body in `binary` (via nm and readelf)."""
    nm = subprocess.run(["nm", "-S", "--defined-only", "-C", binary],
                        capture_output=True, text=True, check=True).stdout
    hits = [(int(ln.split()[0], 16), int(ln.split()[1], 16)) for ln in nm.splitlines()
            if ln.endswith(SYMBOL)]
    if not hits:
        sys.exit(f"{binary} has no {SYMBOL} (not an x86-64 release test binary of submerge-core?)")
    addr, size = hits[0]
    sec = subprocess.run(["readelf", "-SW", binary], capture_output=True, text=True, check=True).stdout
    m = re.search(r"\]\s+\.text\s+PROGBITS\s+([0-9a-f]+)\s+([0-9a-f]+)", sec)
    saddr, soff = int(m.group(1), 16), int(m.group(2), 16)
    with open(binary, "rb") as f:
        f.seek(addr - saddr + soff)
        body = f.read(size)
    assert body.rstrip(b"\xcc")[-1] == 0xc3, "the extracted body does not end in ret"
    return body


def bf16(x):
    """float32 -> bf16 bit patterns, rounding to nearest even."""
    u = np.asarray(x, np.float32).view(np.uint32).astype(np.uint64)
    return ((u + 0x7FFF + ((u >> 16) & 1)) >> 16).astype(np.uint16)


def f32(b):
    """bf16 bit patterns -> their values as float64."""
    return (np.asarray(b, np.uint16).astype(np.uint32) << 16).view(np.float32).astype(np.float64)


def pack(B, kp):
    """32 rows of kp bf16 -> the layout of bf16::pack_pairs (per 16 rows: kp/2 lines of 16 pairs)."""
    out = np.zeros(32 * kp, np.uint16)
    for blk in range(2):
        rows = B[blk * 16:(blk + 1) * 16]
        lines = rows.reshape(16, kp // 2, 2).transpose(1, 0, 2).reshape(-1)
        out[blk * 16 * kp:(blk + 1) * 16 * kp] = lines
    return out


def tile_config():
    """Palette 1, all 8 tiles 16 rows of 64 bytes (as amx::TileConfig)."""
    cfg = bytearray(64)
    cfg[0] = 1
    for t in range(8):
        struct.pack_into("<H", cfg, 16 + 2 * t, 64)
        cfg[48 + t] = 16
    return bytes(cfg)


def main():
    """Extract the kernel, run it on four shapes in Bochs, print PASS or FAIL."""
    why = missing()
    if why:
        sys.exit(why)
    binary = sys.argv[1] if len(sys.argv) > 1 else newest_test_binary()
    if binary is None:
        sys.exit(f"no target/release/deps/submerge_core-* test binary: run `{BUILD_CMD}` first")
    if not os.path.isfile(binary):
        sys.exit(f"{binary}: no such file")
    print(f"binary: {binary}")
    body = extract(binary)
    # The caller (products_unchecked) loads the tile configuration; a prologue does it here.
    with tempfile.TemporaryDirectory(prefix="amxemu_") as tmp:
        pro = os.path.join(tmp, "prologue.S")
        with open(pro, "w") as f:
            f.write(".intel_syntax noprefix\n.text\nldtilecfg [r9]\n")
        code = assemble(pro) + body

    CFG, A, B, C = 0x200000, 0x210000, 0x240000, 0x280000
    rng = np.random.default_rng(1)
    ok = True
    for kp, kind in [(32, "int"), (64, "int"), (96, "randn"), (256, "randn")]:
        if kind == "int":  # small integers: every sum is exact, so any order gives the same
            a = bf16(rng.integers(-8, 9, (32, kp)).astype(np.float32))
            b = bf16(rng.integers(-8, 9, (32, kp)).astype(np.float32))
        else:
            a = bf16(rng.standard_normal((32, kp)).astype(np.float32))
            b = bf16(rng.standard_normal((32, kp)).astype(np.float32))
        res, (cb,) = run(code, loads={CFG: tile_config(), A: a.astype("<u2").tobytes(),
                                      B: pack(b, kp).astype("<u2").tobytes()},
                         regs={"rdi": A, "rsi": B, "rdx": kp, "rcx": C, "r9": CFG},
                         dumps=[(C, 32 * 32 * 4)])
        if res["status"] != "returned":
            print(f"kp={kp}: the kernel faulted: {res}")
            ok = False
            continue
        got = np.frombuffer(cb, "<f4").reshape(32, 32).astype(np.float64)
        ref = f32(a) @ f32(b).T
        scale = np.abs(f32(a)) @ np.abs(f32(b)).T
        err = np.max(np.abs(got - ref) / np.maximum(scale, 1e-30))
        exact = np.array_equal(got, ref)
        # Bochs sums in its own order: f32 accumulation bound kp * 2^-24 relative to |A||B|.
        good = exact if kind == "int" else err < kp * 2**-24
        ok &= good
        print(f"kp={kp:4} {kind:6} max|C-ref|/(|A||B|)={err:.3g} exact={exact} {'ok' if good else 'FAIL'}")
    print("PASS" if ok else "FAIL")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
