"""Benchmark of `submerge describe onnx` on real VPR architectures against the Python
pipeline users run: PIL decoding and resizing, then onnxruntime. In one run, alternating.

Models (random weights, exported by `torch.onnx.export`'s default dynamo exporter, with
batch norm statistics taken on the images so that descriptors vary between images):
- CosPlace-style ResNet-50: torchvision's ResNet-50 to layer4, GeM, L2 norm, FC 2048 -> 512,
  L2 norm;
- MobileNetV3-Large features, GeM, L2 norm.

Images: 64 JPEGs of 640 x 480 (quality 90), made from the Corridor images of
../shared/data when present, else from smooth noise. Both pipelines resize them to
224 x 224 (PIL's bilinear resize) and normalise with ImageNet's mean and deviation.

Times are wall seconds of the whole work: submerge's whole command (loading the model,
decoding, inference, writing); Python's session creation and its loop (decoding,
resizing, inference) after the imports. Needs torch, torchvision, onnx, onnxscript,
onnxruntime, pillow and numpy.

Usage: python3 bench/onnx_models_bench.py [--submerge target/release/submerge]
       [--rounds 2] [--threads 2] [--work DIR]
"""

import argparse
import glob
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from PIL import Image

MEAN = np.array([0.485, 0.456, 0.406], np.float32)
STD = np.array([0.229, 0.224, 0.225], np.float32)


def make_images(folder, n=64):
    folder.mkdir(parents=True, exist_ok=True)
    corridor = sorted(glob.glob("../shared/data/vpr-corridor/ref/*.jpg"))
    rng = np.random.default_rng(0)
    for i in range(n):
        if corridor:
            base = Image.open(corridor[i % len(corridor)]).convert("RGB").resize((640, 480), Image.BICUBIC)
            a = np.asarray(base).astype(np.int16)
        else:
            y, x = np.mgrid[0:480, 0:640]
            a = (128 + 100 * np.sin(x / (20 + i) + i)[..., None] * np.cos(y / 30)[..., None]) * np.ones(3)
        a = a + rng.integers(-12, 13, (480, 640, 3))
        Image.fromarray(a.clip(0, 255).astype(np.uint8)).save(folder / f"{i:04d}.jpg", quality=90)


def export_models(folder, images):
    import torch
    import torch.nn.functional as F
    import torchvision
    from torch import nn

    class GeM(nn.Module):
        def __init__(self, p=3.0, eps=1e-6):
            super().__init__()
            self.p, self.eps = nn.Parameter(torch.ones(1) * p), eps

        def forward(self, x):
            return F.adaptive_avg_pool2d(x.clamp(min=self.eps).pow(self.p), 1).pow(1.0 / self.p)

    class CosPlace(nn.Module):
        def __init__(self):
            super().__init__()
            r = torchvision.models.resnet50(weights=None)
            self.backbone = nn.Sequential(*list(r.children())[:-2])
            self.gem, self.fc = GeM(), nn.Linear(2048, 512)

        def forward(self, x):
            x = F.normalize(self.gem(self.backbone(x)).flatten(1), dim=1)
            return F.normalize(self.fc(x), dim=1)

    class Mobile(nn.Module):
        def __init__(self):
            super().__init__()
            self.backbone = torchvision.models.mobilenet_v3_large(weights=None).features
            self.gem = GeM()

        def forward(self, x):
            return F.normalize(self.gem(self.backbone(x)).flatten(1), dim=1)

    x = torch.from_numpy(np.stack([pixels(f) for f in images[:32]]))
    torch.manual_seed(0)
    for name, model in [("cosplace_r50", CosPlace()), ("mobilenetv3", Mobile())]:
        for m in model.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.momentum = None
                m.reset_running_stats()
        model.train()
        with torch.no_grad():
            for k in range(0, 32, 8):
                model(x[k : k + 8])
        model.eval()
        torch.onnx.export(
            model, (torch.rand(2, 3, 224, 224),), str(folder / f"{name}.onnx"),
            input_names=["images"], output_names=["descriptor"],
            dynamic_shapes={"x": {0: torch.export.Dim("batch")}},
        )


def pixels(path):
    rgb = Image.open(path).convert("RGB").resize((224, 224), Image.BILINEAR)
    return ((np.asarray(rgb, np.float32) / 255 - MEAN) / STD).transpose(2, 0, 1)


def python_pipeline(model, images, threads):
    import onnxruntime as ort

    start = time.perf_counter()
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    session = ort.InferenceSession(model, options, providers=["CPUExecutionProvider"])
    name = session.get_inputs()[0].name
    rows = [session.run(None, {name: pixels(f)[None]})[0][0] for f in images]
    seconds = time.perf_counter() - start
    d = np.array(rows, np.float64)
    return seconds, d / np.linalg.norm(d, axis=1, keepdims=True)


def submerge(binary, model, folder, out, batch, threads):
    start = time.perf_counter()
    subprocess.run(
        [binary, "--threads", str(threads), "describe", "onnx", "--model", model,
         "--images", str(folder), "--batch", str(batch), "--out", out, "-q"],
        check=True, capture_output=True,
    )
    return time.perf_counter() - start, np.load(out).astype(np.float64)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--submerge", default="target/release/submerge")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--work", default=None)
    a = ap.parse_args()
    work = Path(a.work or tempfile.mkdtemp(prefix="onnx-bench-"))
    folder = work / "jpg"
    if not folder.exists():
        make_images(folder)
    images = sorted(str(p) for p in folder.glob("*.jpg"))
    if not (work / "mobilenetv3.onnx").exists():
        export_models(work, images)
    print(f"| model | pipeline | seconds ({a.rounds} rounds) | ms per image | vs PIL + onnxruntime | largest difference | lowest cosine |")
    print("|---|---|---|---:|---:|---:|---:|")
    for name in ["mobilenetv3", "cosplace_r50"]:
        model = str(work / f"{name}.onnx")
        times = {"python": [], 1: [], 8: []}
        results = {}
        for _ in range(a.rounds):
            for key in times:
                if key == "python":
                    t, d = python_pipeline(model, images, a.threads)
                else:
                    t, d = submerge(a.submerge, model, folder, str(work / f"{name}_{key}.npy"), key, a.threads)
                times[key].append(t)
                results[key] = d
        base = min(times["python"])
        for key, label in [("python", "PIL + onnxruntime"), (1, "submerge --batch 1"), (8, "submerge --batch 8")]:
            best = min(times[key])
            diff = np.abs(results[key] - results["python"]).max()
            cos = (results[key] * results["python"]).sum(1).min()
            shown = " / ".join(f"{t:.2f}" for t in times[key])
            print(f"| {name} | {label} | {shown} | {best / len(images) * 1000:.1f} | {best / base:.2f}x | {diff:.1e} | {cos:.7f} |")


if __name__ == "__main__":
    main()
