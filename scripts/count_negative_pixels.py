#!/usr/bin/env python3
"""Counts pixels with a negative (or non-finite) channel in EXR files: the figure of
issue 16 ("2.3% of pixels have a negative channel, the lowest -37").

    python scripts/count_negative_pixels.py out/frame_00000.exr [...]

Needs numpy and OpenEXR, or bpy (Blender as a Python module), to read the files.
"""
import sys

import numpy as np


def read_exr(path):
    try:
        import OpenEXR  # noqa: F401
        import Imath
        f = OpenEXR.InputFile(path)
        dw = f.header()["dataWindow"]
        w, h = dw.max.x - dw.min.x + 1, dw.max.y - dw.min.y + 1
        pt = Imath.PixelType(Imath.PixelType.FLOAT)
        return np.stack([np.frombuffer(f.channel(c, pt), np.float32).reshape(h, w)
                         for c in "RGB"], -1)
    except ImportError:
        import bpy
        img = bpy.data.images.load(path)
        img.colorspace_settings.name = "Non-Color"
        px = np.array(img.pixels[:], dtype=np.float32).reshape(img.size[1], img.size[0], -1)
        return px[..., :3]


def main(paths):
    for p in paths:
        rgb = read_exr(p)
        bad = (~np.isfinite(rgb)) | (rgb < 0)
        frac = bad.any(-1).mean()
        lowest = np.nanmin(np.where(np.isfinite(rgb), rgb, np.nan))
        print(f"{p}: {100 * frac:.2f}% of {rgb.shape[0] * rgb.shape[1]} pixels have a "
              f"negative or non-finite channel; lowest {lowest:.4g}")


if __name__ == "__main__":
    main(sys.argv[1:])
