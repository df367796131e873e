#!/usr/bin/env python3
"""The cycles_compare.py frame worked out without a path tracer, to tell which colour
convention makes Bubble's and Cycles' rims (README, "Against Cycles").

A free-standing film (IOR 1.0 on both sides, so no ray bends) on a perfect sphere is met at
the same angle θ at every bounce: a camera ray gives R·L(d0) (the outer reflection) plus
T²·Σ_k R^k·L(d_{k+1}) (through the front, k reflections inside, out), with d_{k+1} the
chord directions, up to the frame's depth of 12 hits. L is studio.exr looked up
bilinearly in Bubble's equirect convention (crates/render/src/env/coords.rs), each pixel
4×4 supersampled. R(θ), T = 1 − R per channel come from one of three colour models:
- `d65`: tmm + colour-science under D65 (Bubble's colour, film_angle_compare.py's
  "tmm D65"), products in linear Rec.709;
- `d65-ap1`: the same colours, products in ACEScg (AP1), as Bubble's `lut` tracer
  multiplies;
- `spectral`: per wavelength, as tmm has it and Bubble's `spectral` tracer multiplies:
  R(λ), T(λ) from tmm's Airy sum, the environment uplifted to a spectrum by Bubble's three
  smooth bands (crates/render/src/film/spectral.rs, `uplift`), each path's product
  R(λ)·…·L(λ) integrated under D65;
- `cycles`: Cycles' thin film (Belcour-Barla series to m = 3, equal-energy CMFs
  normalised per Rec.709 channel, clamped to [0, 1]; film_angle_compare.py's "BB m<=3",
  which matches Cycles' renders), products in Rec.709.
`spectral, mapped` is `spectral` brought into Rec.709 per pixel the way Bubble writes its
EXR (desaturated toward the grey of the same luminance until no channel is negative).
It prints the ring means of each model and, given cycles_compare.py's output folder, of
the Bubble and Cycles renders there (same rings, same pixels).

    /work/bpyvenv/bin/python scripts/cycles_compare.py --bubble target/debug/bubble \\
        --film-model lut --spp 128 --ref-spp 128 --width 240 --height 180 --out cmp_lut
    /work/bpyvenv/bin/python scripts/rim_rings.py --renders cmp_lut --spp 128
Needs bpy (to read EXR), numpy, tmm and colour-science.
"""

import argparse
import glob
import math
import os
import sys
import warnings

import numpy as np

warnings.filterwarnings("ignore")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import film_angle_compare as fac  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--renders", help="a cycles_compare.py --out folder to compare with")
    p.add_argument("--spp", type=int, default=128, help="the spp of the renders to read")
    p.add_argument("--width", type=int, default=240)
    p.add_argument("--height", type=int, default=180)
    p.add_argument("--thickness", type=float, default=500.0)
    p.add_argument("--ior", type=float, default=1.33)
    p.add_argument("--radius", type=float, default=1.0)
    p.add_argument("--env", default=os.path.join(REPO, "assets", "hdri", "studio.exr"))
    p.add_argument("--rings", type=int, default=5)
    p.add_argument("--depth", type=int, default=12)
    return p.parse_args()


def load_exr(path):
    """Linear RGB, row 0 at the top."""
    import bpy

    img = bpy.data.images.load(os.path.abspath(path))
    w, h = img.size
    px = np.array(img.pixels[:], dtype=np.float64).reshape(h, w, 4)
    bpy.data.images.remove(img)
    return px[::-1, :, :3]


def env_lookup(env, d):
    """Bilinear equirect lookup, Bubble's convention (u = 0.5 + atan2(x, -z)/2π, v = θ/π)."""
    h, w, _ = env.shape
    u = 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2 * math.pi)
    v = np.arctan2(np.hypot(d[..., 0], d[..., 2]), d[..., 1]) / math.pi
    x = u * w - 0.5
    y = np.clip(v * h - 0.5, 0, h - 1)
    x0 = np.floor(x).astype(int)
    y0 = np.minimum(np.floor(y).astype(int), h - 2)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    x0 %= w
    x1 = (x0 + 1) % w
    a = env[y0, x0] * (1 - fx) + env[y0, x1] * fx
    b = env[y0 + 1, x0] * (1 - fx) + env[y0 + 1, x1] * fx
    return a * (1 - fy) + b * fy


def colour_tables(ior, d_nm, angles):
    w = fac.cycles_weights()
    d65 = np.array([fac.srgb_d65(fac.tmm_r(ior, d_nm, a, fac.GRID5)) for a in angles])
    cyc = np.array([np.clip(fac.weigh(w, fac.belcour_barla_r(ior, d_nm, a, fac.GRID1, 3)), 0, 1)
                    for a in angles])
    return {"d65": d65, "d65-ap1": d65, "cycles": cyc}


def smoothstep(e0, e1, x):
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def spectral_tables(ior, d_nm, angles, depth):
    """Per angle and path (0: the outer reflection R; k + 1: T² R^k), the 3×3 matrix from an
    environment's linear Rec.709 colour to the path's colour, all per wavelength on the
    5 nm grid: W^T diag(P(λ)) B A⁻¹ (W: the D65 sRGB weights, B: Bubble's uplift bands,
    A = W^T B, so a path of P = 1 returns the colour unchanged)."""
    lam = fac.GRID5
    eye = np.eye(len(lam))
    wts = np.array([fac.srgb_d65(eye[k]) for k in range(len(lam))])  # 81 × 3
    t1 = smoothstep(470.0, 510.0, lam)
    t2 = smoothstep(570.0, 610.0, lam)
    bands = np.stack([t2, t1 - t2, 1.0 - t1], axis=1)  # red, green, blue
    a_inv = np.linalg.inv(wts.T @ bands)
    out = np.zeros((len(angles), depth, 3, 3))
    for i, ang in enumerate(angles):
        r = fac.tmm_r(ior, d_nm, ang, lam)
        t = 1.0 - r
        paths = [r] + [t * t * r**k for k in range(depth - 1)]
        for j, p in enumerate(paths):
            out[i, j] = wts.T @ (p[:, None] * bands) @ a_inv
    return out


def desaturate_to_rec709(x):
    """Bubble's output mapping (crates/render/src/colour/gamut.rs, `desaturate_to_gamut`,
    applied per pixel when an EXR is written in Rec.709): a colour with a negative channel
    moves toward the grey of its luminance until none is negative."""
    w = np.array([0.2126, 0.7152, 0.0722])
    y = (x * w).sum(-1, keepdims=True)
    d = x - y
    lo = d.min(-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(lo < 0, np.minimum(1.0, y / -lo), 1.0)
    return np.where(y > 0, np.maximum(y + s * d, 0.0), 0.0)


def reflect(d, n):
    return d - 2.0 * np.sum(d * n, axis=-1, keepdims=True) * n


def analytic(a, env, tables, angles):
    ss = 4
    th = math.tan(math.radians(40.0) / 2)
    aspect = a.width / a.height
    off = (np.arange(ss) + 0.5) / ss
    px = (np.arange(a.width)[:, None] + off[None, :]).reshape(-1)
    py = (np.arange(a.height)[:, None] + off[None, :]).reshape(-1)
    xs = (2 * px / a.width - 1) * th * aspect
    ys = (1 - 2 * py / a.height) * th
    d = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], -np.ones((1, 1))), axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = np.array([0.0, 0.0, 4.0])
    # ray-sphere: |o + t d| = r
    b = d @ o
    disc = b * b - (o @ o - a.radius**2)
    hit = disc > 0
    t0 = -b - np.sqrt(np.maximum(disc, 0))
    p0 = o + t0[..., None] * d
    n0 = p0 / a.radius
    cos_t = np.clip(-np.sum(d * n0, axis=-1), 0, 1)
    ang = np.degrees(np.arccos(cos_t))
    background = env_lookup(env, d)
    l_out = [env_lookup(env, reflect(d, n0))]
    # inside: the chord from p, along dd, ends at p + 2 (−p·dd) dd (|p| = r)
    p, dd = p0, d
    for _ in range(a.depth - 1):
        s = -2.0 * np.sum(p * dd, axis=-1, keepdims=True)
        p = p + s * dd
        l_out.append(env_lookup(env, dd))  # transmitted out at this hit
        dd = reflect(dd, p / a.radius)
    to_ap1 = None
    out = {}
    if "spectral" in tables:
        st = tables["spectral"]
        img = np.zeros(d.shape)
        for j, lj in enumerate(l_out):
            m = np.stack([np.interp(ang, angles, st[:, j, r, c]) for r in range(3)
                          for c in range(3)], axis=-1).reshape(ang.shape + (3, 3))
            img += np.einsum("...rc,...c->...r", m, lj)
        img = np.where(hit[..., None], img, background)
        out["spectral"] = img.reshape(a.height, ss, a.width, ss, 3).mean(axis=(1, 3))
    for name, tab in tables.items():
        if name == "spectral":
            continue
        rc = np.stack([np.interp(ang, angles, tab[:, c]) for c in range(3)], axis=-1)
        tc = 1.0 - rc
        ls = l_out
        if name == "d65-ap1":
            import colour

            if to_ap1 is None:
                to_ap1 = colour.matrix_RGB_to_RGB("sRGB", "ACEScg",
                                                  chromatic_adaptation_transform="Bradford")
            rc, tc = rc @ to_ap1.T, tc @ to_ap1.T
            ls = [x @ to_ap1.T for x in l_out]
        img = rc * ls[0]
        acc = tc * tc
        for k in range(1, len(ls)):
            img = img + acc * ls[k]
            acc = acc * rc
        if name == "d65-ap1":
            img = img @ np.linalg.inv(to_ap1).T
        img = np.where(hit[..., None], img, background)
        out[name] = img.reshape(a.height, ss, a.width, ss, 3).mean(axis=(1, 3))
    return out


def main():
    a = parse_args()
    env = load_exr(a.env)
    angles = np.linspace(0.0, 90.0, 361)
    tables = colour_tables(a.ior, a.thickness, angles)
    tables["spectral"] = spectral_tables(a.ior, a.thickness, angles, a.depth)
    images = analytic(a, env, tables, angles)
    images["spectral, mapped"] = desaturate_to_rec709(images["spectral"])
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import cycles_compare as cc

    class A:
        width, height = a.width, a.height
    rmap = cc.bubble_radius_map(A, [(a.radius, 0.0, 0.0)])
    if a.renders:
        bub = sorted(glob.glob(os.path.join(a.renders, f"bubble_{a.spp}", "*.exr")))[-1]
        images["Bubble render"] = load_exr(bub)
        images["Cycles render"] = load_exr(os.path.join(a.renders, f"cycles_{a.spp}.exr"))
    names = list(images)
    rings = {k: cc.ring_means(v, rmap, a.rings) for k, v in images.items()}
    print(f"Ring means, {a.thickness:.0f} nm film, linear Rec.709 R, G, B:\n")
    print("| ring | " + " | ".join(names) + " |")
    print("|---|" + "---|" * len(names))
    for k in range(a.rings):
        cells = [", ".join(f"{x:.3f}" for x in rings[n][k]) for n in names]
        print(f"| {k / a.rings:.1f}-{(k + 1) / a.rings:.1f} | " + " | ".join(cells) + " |")
    pairs = [("d65", "cycles"), ("d65-ap1", "cycles"), ("spectral", "cycles")]
    if a.renders:
        pairs += [("Bubble render", "Cycles render"), ("Bubble render", "d65-ap1"),
                  ("Bubble render", "spectral"), ("Bubble render", "spectral, mapped"),
                  ("Cycles render", "cycles")]
    print("\nRatios, R, G, B:\n")
    print("| ring | " + " | ".join(f"{x} / {y}" for x, y in pairs) + " |")
    print("|---|" + "---|" * len(pairs))
    for k in range(a.rings):
        cells = [", ".join(f"{u / v:.2f}" if abs(v) > 1e-6 else "-"
                           for u, v in zip(rings[x][k], rings[y][k])) for x, y in pairs]
        print(f"| {k / a.rings:.1f}-{(k + 1) / a.rings:.1f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
