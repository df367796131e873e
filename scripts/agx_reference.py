#!/usr/bin/env python3
"""Blender's AgX as an independent reference for bubble's `--view agx`.

Writes an EXR of known linear Rec.709 values (Blender's scene-linear space), has Blender
save it through its colour management with view transform 'AgX' (display sRGB, look None,
exposure 0, gamma 1) as an 8-bit PNG, reads the PNG back and writes
crates/render/tests/data/agx_blender.csv: r,g,b (linear input) -> R8,G8,B8 (Blender's
output). crates/render/tests/agx_blender.rs compares bubble's AgX to it.

The samples: greys over 17 stops; twelve hues (primaries, secondaries, pastels) at seven
exposures; the hue circle at full and at Rec.709-overshooting saturation (one channel
negative, as thin-film colours are) from -4 to +10 stops; the Rec.2020 and AP1 primaries
and spectral-like colours, which linear Rec.709 holds only with negative channels; very
bright light up to 2^20 times middle grey (beyond the view's +15 stops); and
deterministic pseudo-random colours, some with negative channels.

Run with a Python that has bpy (`pip install bpy`; Blender 5.3.1's module was used), e.g.
    python scripts/agx_reference.py
It is not part of the test command: the CSV is committed.
"""

import csv
import math
import os
import sys
import tempfile

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "crates", "render", "tests", "data", "agx_blender.csv")


def samples():
    out = []
    # Greys from -10 to +7 stops around middle grey.
    for k in range(-20, 15):
        v = 0.18 * 2.0 ** (k / 2.0)
        out.append((v, v, v))
    # Primaries, secondaries and pastels at several exposures.
    hues = [
        (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1), (1, 0, 1),
        (1, 0.5, 0.2), (0.2, 0.5, 1), (0.6, 1, 0.3), (1, 0.3, 0.6),
        (0.9, 0.8, 0.7), (0.3, 0.35, 0.4),
    ]
    for h in hues:
        for ev in (-6, -3, -1, 0, 1, 3, 6):
            s = 0.18 * 2.0 ** ev
            out.append(tuple(c * s for c in h))
    # Deterministic pseudo-random colours in [0, 4).
    x = 12345
    for _ in range(60):
        c = []
        for _ in range(3):
            x = (1103515245 * x + 12345) % (1 << 31)
            c.append(4.0 * x / (1 << 31))
        out.append(tuple(c))
    out.append((0.0, 0.0, 0.0))
    # The hue circle: saturation 1 (one channel 0) and 1.25 (one channel negative), from
    # -4 to +10 stops.
    for k in range(24):
        a = 2.0 * math.pi * k / 24.0
        for sat in (1.0, 1.25):
            base = [1.0 + sat * math.cos(a - 2.0 * math.pi * i / 3.0) for i in range(3)]
            top = max(base)
            for ev in (-4, -1, 1, 4, 7, 10):
                s = 0.18 * 2.0 ** ev / top
                out.append(tuple(c * s for c in base))
    # Outside Rec.709: the Rec.2020 and AP1 primaries and spectral-like colours in linear
    # Rec.709, at several exposures.
    wide = [
        (1.6605, -0.1246, -0.0182), (-0.5876, 1.1329, -0.1006), (-0.0728, -0.0083, 1.1187),
        (1.7051, -0.1302, -0.0240), (-0.6218, 1.1408, -0.1289), (-0.0833, -0.0106, 1.1529),
        (-0.3, 0.9, 1.1), (1.2, -0.2, 0.9), (0.9, 1.0, -0.25), (-0.15, 0.3, 1.0),
        (1.0, 0.25, -0.1), (-0.4, 1.0, 0.2),
    ]
    for w in wide:
        for ev in (-5, -2, 0, 2, 5, 9):
            s = 0.18 * 2.0 ** ev
            out.append(tuple(c * s for c in w))
    # Very bright: saturated and neutral light far up the shoulder and past the LUT.
    for ev in (12, 14, 16, 18, 20):
        s = 0.18 * 2.0 ** ev
        for h in ((1, 0.05, 0.02), (0.1, 1, 0.3), (0.2, 0.3, 1), (1, 1, 1), (1, 0.6, 0.1)):
            out.append(tuple(c * s for c in h))
    # Pseudo-random colours in [-0.5, 8), exposure-scaled from -6 to +6 stops.
    for _ in range(120):
        c = []
        for _ in range(4):
            x = (1103515245 * x + 12345) % (1 << 31)
            c.append(x / (1 << 31))
        s = 2.0 ** (12.0 * c[3] - 6.0)
        out.append(tuple((8.5 * v - 0.5) * s for v in c[:3]))
    return out


def main():
    vals = samples()
    n = len(vals)
    tmp = tempfile.mkdtemp()
    exr = os.path.join(tmp, "agx_in.exr")
    png = os.path.join(tmp, "agx_out.png")

    img = bpy.data.images.new("agx_in", width=n, height=1, float_buffer=True, alpha=False)
    px = []
    for r, g, b in vals:
        px += [r, g, b, 1.0]
    img.pixels = px
    scene = bpy.context.scene
    settings = scene.render.image_settings
    # EXR output of save_render is scene-linear (no view transform); 32-bit float keeps the
    # values exact. (`Image.save()` of a float image bakes a display encoding in.)
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    img.save_render(exr, scene=scene)

    src = bpy.data.images.load(exr)
    src.colorspace_settings.name = "Linear Rec.709"
    got = list(src.pixels)
    for i, c in enumerate(vals):
        for k in range(3):
            v = got[i * src.channels + k]
            assert abs(v - c[k]) <= 1e-6 * max(1.0, abs(c[k])), (i, k, v, c[k])
    scene.display_settings.display_device = "sRGB"
    scene.view_settings.view_transform = "AgX"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.sequencer_colorspace_settings.name = "sRGB"
    settings.file_format = "PNG"
    settings.color_mode = "RGB"
    settings.color_depth = "8"
    src.save_render(png, scene=scene)

    back = bpy.data.images.load(png)
    back.colorspace_settings.name = "Non-Color"  # the stored bytes, undecoded
    data = list(back.pixels)
    ch = back.channels
    rows = []
    for i, (r, g, b) in enumerate(vals):
        p = data[i * ch: i * ch + 3]
        rows.append((r, g, b, *[int(round(v * 255.0)) for v in p]))
    with open(OUT, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["r_linear", "g_linear", "b_linear", "r8", "g8", "b8"])
        for row in rows:
            w.writerow([f"{row[0]:.7g}", f"{row[1]:.7g}", f"{row[2]:.7g}", *row[3:]])
    print(f"{n} samples -> {os.path.normpath(OUT)} (Blender {bpy.app.version_string})")


if __name__ == "__main__":
    sys.exit(main())
