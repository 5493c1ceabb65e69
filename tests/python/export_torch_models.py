"""Writes small PyTorch models (random weights, fixed seed) exported as users export them,
for the tests of `submerge describe onnx`. Needs torch, onnx and onnxscript; the files it
writes are committed, so the tests need none of them.

- gem_cnn_torchscript.onnx: a CNN with GeM pooling and a linear layer (as CosPlace and
  EigenPlaces, at toy size), exported by the TorchScript exporter (`dynamo=False`, opset
  17), weights inside the file, dynamic batch.
- gem_cnn_dynamo.onnx (+ gem_cnn_dynamo.onnx.data): the same model exported as
  `torch.onnx.export` does by default since PyTorch 2.9 (the dynamo exporter; opset 20 with
  PyTorch 2.15),
  with the weights in a separate file and `value_info` shape hints that carry the symbolic
  batch on intermediate tensors.
- salad_dynamo.onnx (+ .onnx.data): a SALAD-style head (cluster scores, a dustbin assigned
  in place, a few Sinkhorn iterations in log space, and `log_a[-1] = ...`, which exports as
  a ScatterND with index -1) on a small CNN, exported by the dynamo exporter.
- salad_torchscript.onnx: the same model by the TorchScript exporter.

Both styles are exported with an example batch of 2: with 1, the dynamo exporter writes
that batch into Reshape nodes of models that flatten per image.

Usage: python3 tests/python/export_torch_models.py tests/data
"""

import math
import sys
from pathlib import Path

import torch
from torch import nn
import torch.nn.functional as F


class GeM(nn.Module):
    """Generalised mean pooling: (mean of x^p)^(1/p) over the spatial axes."""

    def __init__(self, p=3.0, eps=1e-6):
        super().__init__()
        self.p = nn.Parameter(torch.ones(1) * p)
        self.eps = eps

    def forward(self, x):
        return F.adaptive_avg_pool2d(x.clamp(min=self.eps).pow(self.p), 1).pow(1.0 / self.p)


def backbone(channels=16):
    return nn.Sequential(
        nn.Conv2d(3, 8, 3, stride=2, padding=1),
        nn.BatchNorm2d(8),
        nn.ReLU(),
        nn.Conv2d(8, channels, 3, stride=2, padding=1),
        nn.ReLU(),
    )


class GemCnn(nn.Module):
    def __init__(self):
        super().__init__()
        self.features = backbone()
        self.pool = GeM()
        self.fc = nn.Linear(16, 24)

    def forward(self, x):
        x = self.pool(self.features(x)).flatten(1)
        return F.normalize(self.fc(x), p=2, dim=1)


class SaladHead(nn.Module):
    """Optimal-transport aggregation with a dustbin, after Izquierdo and Civera's SALAD:
    scores of each local feature for m clusters plus a dustbin, a Sinkhorn solver in log
    space with uniform mass over features and clusters, and the dustbin's mass set last."""

    def __init__(self, channels=16, clusters=6, dims=4, iterations=3):
        super().__init__()
        self.m = clusters
        self.iterations = iterations
        self.cluster_features = nn.Conv2d(channels, dims, 1)
        self.score = nn.Conv2d(channels, clusters, 1)
        self.dust_bin = nn.Parameter(torch.tensor(1.0))
        self.token = nn.Linear(channels, 8)

    def forward(self, x):
        b, _, h, w = x.shape
        f = self.cluster_features(x).flatten(2)  # b x d x n
        p = self.score(x).flatten(2)  # b x m x n
        m, n = self.m, h * w
        # As SALAD writes it: the scores and the dustbin row assigned into an empty tensor,
        # and the dustbin's mass set through index -1.
        scores = torch.empty(b, m + 1, n, dtype=p.dtype)
        scores[:, :m, :] = p
        scores[:, m, :] = self.dust_bin
        norm = -torch.tensor(math.log(n + m))
        log_a, log_b = norm.expand(m + 1).contiguous(), norm.expand(n).contiguous()
        log_a[-1] = log_a[-1] + math.log(n - m)
        u = torch.zeros_like(scores[:, :, 0])
        v = torch.zeros_like(scores[:, 0, :])
        for _ in range(self.iterations):
            u = log_a - torch.logsumexp(scores + v.unsqueeze(1), 2)
            v = log_b - torch.logsumexp(scores + u.unsqueeze(2), 1)
        plan = (scores + u.unsqueeze(2) + v.unsqueeze(1)).exp()[:, :-1, :]  # b x m x n
        local = F.normalize((f.unsqueeze(2) * plan.unsqueeze(1)).sum(-1), dim=1).flatten(1)
        token = F.normalize(self.token(x.mean((2, 3))), dim=-1)
        return F.normalize(torch.cat([token, local], -1), dim=-1)


class Salad(nn.Module):
    def __init__(self):
        super().__init__()
        self.features = backbone()
        self.head = SaladHead()

    def forward(self, x):
        return self.head(self.features(x))


def export(model, path, size, dynamo):
    model.eval()
    example = (torch.rand(2, 3, *size),)
    names = dict(input_names=["images"], output_names=["descriptor"])
    if dynamo:
        batch = ({0: torch.export.Dim("batch")},)
        torch.onnx.export(model, example, str(path), dynamic_shapes=batch, external_data=True, **names)
    else:
        batch = {"images": {0: "batch"}, "descriptor": {0: "batch"}}
        torch.onnx.export(
            model, example, str(path), dynamic_axes=batch, opset_version=17, dynamo=False, **names
        )


def main():
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "tests/data")
    out.mkdir(parents=True, exist_ok=True)
    for name, make, size in [("gem_cnn", GemCnn, (40, 56)), ("salad", Salad, (32, 48))]:
        for dynamo in (False, True):
            torch.manual_seed(5)
            model = make()
            with torch.no_grad():
                for prm in model.parameters():
                    prm.add_(torch.randn_like(prm) * 0.1)
            style = "dynamo" if dynamo else "torchscript"
            export(model, out / f"{name}_{style}.onnx", size, dynamo)


if __name__ == "__main__":
    main()
