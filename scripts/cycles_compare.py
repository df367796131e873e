#!/usr/bin/env python3
"""Bubble against Blender Cycles on one frame (README, "Against Cycles").

The frame: one bubble (`icosphere:5`, 500 nm, film IOR 1.33) in front of
assets/hdri/studio.exr, the default camera, max depth 12. Both renderers run on the CPU.
Bubble's world (+Y up, camera along -Z, equirect centre column along -Z) maps onto
Blender's by (x, y, z) -> (-z, -x, y): the camera, the mesh and every environment pixel
line up. Cycles' film is a Principled BSDF with Transmission 1, IOR 1.0 (no refraction:
a free-standing film), Roughness 0, Thin Film Thickness 500 and Thin Film IOR 1.33.

Reported, per spp: the time of each renderer (Bubble: its `render_seconds`, tracing
only; Cycles: the `render.render` call) and the RMSE of each against its own reference
(`--ref-spp`) over the bubble's pixels, on values tone-mapped by x / (1 + |x|) (raw HDR
RMSE is ruled by a few fireflies; |x| keeps the map odd, so negative light counts too).
The equal-time ratio assumes RMSE ~ 1/sqrt(time): Bubble's RMSE over Cycles' RMSE scaled
to Bubble's time, RMSE_b / (RMSE_c * sqrt(t_c / t_b)). The mean bubble colour of both
references is given in rings from centre to rim (by projected radius).

Needs a Python with the `bpy` module (`pip install bpy`) and numpy, e.g.
    /work/bpyvenv/bin/python scripts/cycles_compare.py --bubble target/release/bubble
A smoke run (well under two minutes, the debug binary is enough):
    /work/bpyvenv/bin/python scripts/cycles_compare.py --bubble target/debug/bubble \\
        --spp 4,8 --ref-spp 64 --width 120 --height 90 --out /tmp/cycles_smoke
Writes OUT/report.md (the tables) and OUT/side_by_side.png (Bubble | Cycles references).
"""

import argparse
import glob
import json
import math
import os
import struct
import subprocess
import sys
import time
import zlib

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--bubble", default=os.path.join(REPO, "target", "release", "bubble"),
                   help="the bubble binary")
    p.add_argument("--spp", default="8,32,64,256,1024", help="comma-separated spp list")
    p.add_argument("--ref-spp", type=int, default=1024, help="spp of each reference")
    p.add_argument("--width", type=int, default=480)
    p.add_argument("--height", type=int, default=360)
    p.add_argument("--depth", type=int, default=12)
    p.add_argument("--mesh", default="icosphere:5")
    p.add_argument("--env", default=os.path.join(REPO, "assets", "hdri", "studio.exr"))
    p.add_argument("--film-model", default="spectral", choices=["lut", "rgb3", "spectral"])
    p.add_argument("--rings", type=int, default=5, help="rings from centre to rim")
    p.add_argument("--out", default="cycles_compare_out")
    return p.parse_args()


# ---------------------------------------------------------------- Bubble side
def run(cmd):
    r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed:\n{r.stderr.strip()}")
    return r


def export_mesh(a, out):
    """The mesh exactly as `bubble render` traces it (after the run's initial remesh)."""
    d = os.path.join(out, "mesh")
    os.makedirs(d, exist_ok=True)
    run([a.bubble, "simulate", a.mesh, "--steps", "0", "--export", d])
    objs = sorted(glob.glob(os.path.join(d, "*.obj")))
    if not objs:
        sys.exit(f"bubble simulate wrote no .obj into {d}")
    verts, faces = [], []
    with open(objs[-1]) as f:
        for line in f:
            t = line.split()
            if not t:
                continue
            if t[0] == "v":
                verts.append(tuple(float(x) for x in t[1:4]))
            elif t[0] == "f":
                faces.append(tuple(int(x.split("/")[0]) - 1 for x in t[1:]))
    return verts, faces


def render_bubble(a, spp, out):
    d = os.path.join(out, f"bubble_{spp}")
    stats = d + ".json"
    run([a.bubble, "render", a.mesh, "--env", a.env, "--frames", "1",
         "--steps-per-frame", "0", "--spp", str(spp), "--width", str(a.width),
         "--height", str(a.height), "--max-depth", str(a.depth),
         "--film-model", a.film_model, "--format", "exr", "--backend", "cpu",
         "--out", d, "--stats", stats])
    with open(stats) as f:
        seconds = json.load(f)["render_seconds"]
    exr = sorted(glob.glob(os.path.join(d, "*.exr")))[-1]
    return seconds, exr


# ---------------------------------------------------------------- Cycles side
def to_blender(p):
    x, y, z = p
    return (-z, -x, y)


def setup_cycles(a, verts, faces):
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.seed = 0
    c.max_bounces = a.depth
    for k in ("diffuse_bounces", "glossy_bounces", "transmission_bounces",
              "transparent_max_bounces", "volume_bounces"):
        setattr(c, k, a.depth)
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.blur_glossy = 0.0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = a.width, a.height, 100
    r.film_transparent = False
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    scene.view_settings.view_transform = "Standard"

    world = bpy.data.worlds.new("studio")
    scene.world = world
    world.use_nodes = True
    nt = world.node_tree
    nt.nodes.clear()
    tex = nt.nodes.new("ShaderNodeTexEnvironment")
    tex.image = bpy.data.images.load(os.path.abspath(a.env))
    tex.interpolation = "Linear"
    bg = nt.nodes.new("ShaderNodeBackground")
    wo = nt.nodes.new("ShaderNodeOutputWorld")
    nt.links.new(tex.outputs["Color"], bg.inputs["Color"])
    nt.links.new(bg.outputs["Background"], wo.inputs["Surface"])

    mesh = bpy.data.meshes.new("bubble")
    mesh.from_pydata([to_blender(v) for v in verts], [], faces)
    mesh.update()
    for poly in mesh.polygons:
        poly.use_smooth = True
    obj = bpy.data.objects.new("bubble", mesh)
    scene.collection.objects.link(obj)
    mat = bpy.data.materials.new("film")
    mat.use_nodes = True
    bsdf = mat.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    bsdf.inputs["Metallic"].default_value = 0.0
    bsdf.inputs["Roughness"].default_value = 0.0
    bsdf.inputs["IOR"].default_value = 1.0
    bsdf.inputs["Transmission Weight"].default_value = 1.0
    bsdf.inputs["Thin Film Thickness"].default_value = 500.0
    bsdf.inputs["Thin Film IOR"].default_value = 1.33
    obj.data.materials.append(mat)

    cam_data = bpy.data.cameras.new("camera")
    cam_data.sensor_fit = "VERTICAL"
    cam_data.angle_y = math.radians(40.0)
    cam = bpy.data.objects.new("camera", cam_data)
    cam.location = to_blender((0.0, 0.0, 4.0))
    # Blender cameras look along local -Z with +Y up: turn that to +X (Bubble's -Z) with
    # +Z (Bubble's +Y) up.
    cam.rotation_euler = (math.pi / 2, 0.0, -math.pi / 2)
    scene.collection.objects.link(cam)
    scene.camera = cam
    return scene


def render_cycles(scene, spp, out):
    import bpy

    scene.cycles.samples = spp
    path = os.path.join(out, f"cycles_{spp}.exr")
    scene.render.filepath = path
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    return time.perf_counter() - t0, path


# ---------------------------------------------------------------- metrics
def load_exr(path, w, h):
    """Linear RGB, row 0 at the top."""
    import bpy

    img = bpy.data.images.load(path)
    px = np.array(img.pixels[:], dtype=np.float64).reshape(img.size[1], img.size[0], 4)
    bpy.data.images.remove(img)
    if px.shape[:2] != (h, w):
        sys.exit(f"{path}: {px.shape[1]}x{px.shape[0]}, expected {w}x{h}")
    return px[::-1, :, :3]


def bubble_radius_map(a, verts):
    """Per pixel: projected radius of the pixel-centre ray as a fraction of the bubble's
    silhouette radius (<= 1 on the bubble), for the default camera at (0, 0, 4)."""
    radius = max(math.sqrt(x * x + y * y + z * z) for x, y, z in verts)
    dist = 4.0
    th = math.tan(math.radians(40.0) / 2)
    aspect = a.width / a.height
    xs = (2 * (np.arange(a.width) + 0.5) / a.width - 1) * th * aspect
    ys = (1 - 2 * (np.arange(a.height) + 0.5) / a.height) * th
    tan_r = np.sqrt(xs[None, :] ** 2 + ys[:, None] ** 2)
    tan_max = math.tan(math.asin(radius / dist))
    return tan_r / tan_max


def tone(x):
    return x / (1.0 + np.abs(x))


def rmse(img, ref, mask):
    d = tone(img[mask]) - tone(ref[mask])
    return float(np.sqrt(np.mean(d * d)))


def ring_means(img, rmap, n):
    out = []
    for k in range(n):
        m = (rmap >= k / n) & (rmap < (k + 1) / n)
        out.append(img[m].mean(axis=0) if m.any() else np.full(3, np.nan))
    return out


def write_png(path, rgb):
    """8-bit sRGB PNG of linear `rgb` (tone-mapped x/(1+x), then the sRGB curve)."""
    t = np.clip(tone(np.maximum(rgb, 0.0)), 0.0, 1.0)
    s = np.where(t <= 0.0031308, 12.92 * t, 1.055 * np.power(t, 1 / 2.4) - 0.055)
    b = (np.clip(s, 0, 1) * 255 + 0.5).astype(np.uint8)
    h, w, _ = b.shape
    raw = b"".join(b"\x00" + b[y].tobytes() for y in range(h))

    def chunk(kind, data):
        c = struct.pack(">I", len(data)) + kind + data
        return c + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(raw, 9)))
        f.write(chunk(b"IEND", b""))


# ---------------------------------------------------------------- main
def main():
    a = parse_args()
    spps = [int(s) for s in a.spp.split(",") if s.strip()]
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    a.env = os.path.abspath(a.env)
    if not os.path.exists(a.bubble):
        sys.exit(f"{a.bubble}: no such binary (cargo build --release -p bubble-app)")

    verts, faces = export_mesh(a, out)
    rmap = bubble_radius_map(a, verts)
    mask = rmap <= 1.0

    runs = sorted(set(spps) | {a.ref_spp})
    bubble = {}
    for spp in runs:
        bubble[spp] = render_bubble(a, spp, out)
        print(f"bubble {spp:5d} spp: {bubble[spp][0]:.2f} s", flush=True)
    scene = setup_cycles(a, verts, faces)
    cycles = {}
    for spp in runs:
        cycles[spp] = render_cycles(scene, spp, out)
        print(f"cycles {spp:5d} spp: {cycles[spp][0]:.2f} s", flush=True)

    img = {(k, spp): load_exr(p, a.width, a.height)
           for k, runs_k in (("bubble", bubble), ("cycles", cycles))
           for spp, (_, p) in runs_k.items()}
    ref_b, ref_c = img[("bubble", a.ref_spp)], img[("cycles", a.ref_spp)]

    lines = [
        f"Frame: `{a.mesh}`, {os.path.basename(a.env)}, {a.width}x{a.height}, depth "
        f"{a.depth}, Bubble `--film-model {a.film_model} --backend cpu`, Cycles CPU; "
        f"RMSE over the bubble's {int(mask.sum())} pixels of x/(1+|x|), each renderer "
        f"against its own {a.ref_spp}-spp reference.",
        "",
        "| spp | Bubble time | Bubble RMSE | Cycles time | Cycles RMSE | equal-time RMSE ratio |",
        "|---|---|---|---|---|---|",
    ]
    for spp in spps:
        tb, tc = bubble[spp][0], cycles[spp][0]
        if spp == a.ref_spp:
            lines.append(f"| {spp} | {tb:.2f} s | (reference) | {tc:.2f} s | (reference) | |")
            continue
        eb = rmse(img[("bubble", spp)], ref_b, mask)
        ec = rmse(img[("cycles", spp)], ref_c, mask)
        ratio = eb / (ec * math.sqrt(tc / tb)) if ec > 0 and tb > 0 else float("nan")
        lines.append(f"| {spp} | {tb:.2f} s | {eb:.4f} | {tc:.2f} s | {ec:.4f} | {ratio:.2f} |")
    if a.ref_spp not in spps:
        lines.append(f"| {a.ref_spp} (ref) | {bubble[a.ref_spp][0]:.2f} s | | "
                     f"{cycles[a.ref_spp][0]:.2f} s | | |")
    lines += [
        "",
        f"Mean linear colour of the {a.ref_spp}-spp references in rings of projected radius "
        "(0 = centre, 1 = rim):",
        "",
        "| ring | Bubble R, G, B | Cycles R, G, B | Bubble / Cycles |",
        "|---|---|---|---|",
    ]
    for k, (mb, mc) in enumerate(zip(ring_means(ref_b, rmap, a.rings),
                                     ring_means(ref_c, rmap, a.rings))):
        fmt = lambda v: ", ".join(f"{x:.3f}" for x in v)
        rel = ", ".join(f"{x / y:.2f}" if abs(y) > 1e-6 else "-" for x, y in zip(mb, mc))
        lines.append(f"| {k / a.rings:.1f}-{(k + 1) / a.rings:.1f} | {fmt(mb)} | {fmt(mc)} | {rel} |")
    report = "\n".join(lines) + "\n"
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(report)
    write_png(os.path.join(out, "side_by_side.png"), np.concatenate([ref_b, ref_c], axis=1))
    print(report)
    print(f"wrote {out}/report.md and {out}/side_by_side.png")


if __name__ == "__main__":
    main()
