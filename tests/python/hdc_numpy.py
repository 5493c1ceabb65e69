"""A straightforward NumPy reimplementation of HDC aggregation, for the test of
`submerge describe hdc`: the projection and attractors are loaded from the basis file
submerge wrote (--save-basis), the local features from the per-image .npz files.

For each image: Y = descriptors @ projection.T; Y standardised per column (mean 0,
population std 1; columns with no spread set to 0); each row multiplied by the
encoding of its keypoint's x and y (fractional mixing of the two nearest attractors);
rows summed; the sum L2-normalised.

Usage: python3 hdc_numpy.py BASIS.npz OUT.npy FEATURES.npz [FEATURES.npz ...]
"""

import sys

import numpy as np


def encode(t, attractors):
    n, dims = attractors.shape
    if n == 1:
        return attractors[0]
    p = min(max(t, 0.0), 1.0) * (n - 1)
    i = min(int(np.floor(p)), n - 2)
    f = p - i
    split = int(np.floor((1.0 - f) * dims + 0.5))
    return np.concatenate([attractors[i][:split], attractors[i + 1][split:]])


def aggregate(basis, features):
    kp, desc = features["keypoints"].astype(np.float64), features["descriptors"].astype(np.float64)
    width, height = features["image_size"].astype(np.float64)
    y = desc @ basis["projection"].T
    mean = y.mean(axis=0)
    std = y.std(axis=0)
    z = np.where(std > 0, (y - mean) / np.where(std > 0, std, 1.0), 0.0)
    out = np.zeros(y.shape[1])
    for k in range(len(kp)):
        ex = encode(kp[k, 0] / width, basis["x_attractors"])
        ey = encode(kp[k, 1] / height, basis["y_attractors"])
        out += z[k] * ex * ey
    norm = np.linalg.norm(out)
    return out / norm if norm > 0 else out


def main():
    basis = np.load(sys.argv[1])
    rows = [aggregate(basis, np.load(p)) for p in sys.argv[3:]]
    np.save(sys.argv[2], np.array(rows))


if __name__ == "__main__":
    main()
