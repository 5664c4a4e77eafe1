#!/usr/bin/env python3
"""A contact sheet of a photonmap EXR's layers (beauty, direct, caustic, indirect,
emission, albedo, normal, depth, standard deviation) as one sRGB PNG, 3 x 3 tiles.

    python3 scripts/aov_sheet.py render.exr sheet.png

Needs numpy, openexr and pillow (pip install numpy openexr pillow). Radiance layers are
shown like the preview PNG (clamped, sRGB); normals as 0.5 + 0.5 n; depth over its
maximum; the standard deviation (square root of the variance layer) times 5.
"""
import sys

import numpy as np
import OpenEXR
from PIL import Image


def srgb(a):
    a = np.clip(a, 0.0, 1.0)
    return (np.where(a <= 0.0031308, 12.92 * a, 1.055 * a ** (1 / 2.4) - 0.055) * 255).astype(np.uint8)


def main(exr, out):
    with OpenEXR.File(exr, separate_channels=True) as f:
        ch = {k: v.pixels for k, v in f.channels().items()}
    if "direct.R" not in ch:
        sys.exit(f"{exr} has no layers (rendered with --aov none?)")

    def rgb(prefix, names="RGB"):
        return np.stack([ch[prefix + c] for c in names], -1).astype(np.float32)

    depth = ch["depth.Z"][..., None]
    depth = np.where(depth >= 1e9, 0.0, depth)  # misses are written 1e10 m away: shown black
    tiles = [
        rgb(""), rgb("direct."), rgb("caustic."),
        rgb("indirect."), rgb("emission."), rgb("albedo."),
        rgb("normal.", "XYZ") * 0.5 + 0.5,
        np.repeat(depth / max(float(depth.max()), 1e-30), 3, -1),
        np.sqrt(rgb("variance.")) * 5.0,
    ]
    rows = [np.concatenate(tiles[i:i + 3], 1) for i in (0, 3, 6)]
    Image.fromarray(srgb(np.concatenate(rows, 0))).save(out)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
