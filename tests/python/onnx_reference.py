"""onnxruntime's descriptors for the test of `submerge describe onnx`: reads the RGB
pixels of each image (an .npy of H x W x 3 uint8 per image, listed in order), normalises
them as submerge does ((x / 255 - mean) / std, ImageNet's), runs the model and
L2-normalises each output row.

Usage: python3 onnx_reference.py MODEL.onnx OUT.npy PIXELS.npy [PIXELS.npy ...]
"""

import sys

import numpy as np
import onnxruntime as ort

MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)


def main():
    model, out, pixels = sys.argv[1], sys.argv[2], sys.argv[3:]
    batch = np.stack(
        [((np.load(p).astype(np.float32) / 255.0 - MEAN) / STD).transpose(2, 0, 1) for p in pixels]
    ).astype(np.float32)
    session = ort.InferenceSession(model, providers=["CPUExecutionProvider"])
    name = session.get_inputs()[0].name
    y = session.run(None, {name: batch})[0].reshape(len(pixels), -1).astype(np.float64)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    np.save(out, y)


if __name__ == "__main__":
    main()
