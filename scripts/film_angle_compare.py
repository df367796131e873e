#!/usr/bin/env python3
"""A flat soap film's reflected colour by angle: tmm + colour-science against Bubble and
Cycles (README, "Against Cycles": why the bubble's rim differs).

Each renderer's number is exactly the film's reflectance colour at one angle of incidence:
- Bubble: `bubble film --rgb --model spectral` (the full 5 nm integral that a converged
  `--film-model spectral` render of a white environment gives).
- Cycles: a render of a flat film (Principled BSDF, Transmission 1, IOR 1.0, Roughness 0,
  Thin Film Thickness/IOR) seen by an orthographic camera at the angle, under a world that
  is white (1, 1, 1) above the film and black below: the reflected ray sees 1, the
  transmitted ray 0, so every pixel is the film's reflectance F(θ) in scene-linear
  Rec.709. `--transmission` also renders the world flipped, whose pixel is Cycles' T,
  to check R + T = 1.
- Expected, "tmm D65": tmm's R(λ) (s and p averaged) on 380-780 nm every 5 nm, times D65,
  against the CIE 1931 2° observer, Y of a perfect reflector 1, XYZ -> linear sRGB; the
  shared film_colour_shared.csv's definition.
- "tmm E/ch": the same R(λ) weighted the way Cycles builds its thin-film table
  (ShaderManager::compute_thin_film_table): no illuminant (equal energy), the CIE 1931
  CMFs turned into Rec.709 channel sensitivities, each channel normalised to area 1, so a
  flat spectrum is grey.
- "BB m<=3": Cycles' Belcour-Barla series (kernel/closure/bsdf_util.h,
  iridescence_airy_summation_channel) evaluated per wavelength with the same per-channel
  weights: the exact Airy Fourier series cut after m = 3, then clamped to [0, 1]. With
  all terms it equals tmm (checked: the largest |R| difference over the table is printed).

Needs tmm, colour-science and numpy; bpy (Python 3.13, `pip install bpy`) for the Cycles
column (left out without it or with --no-cycles). E.g.
    /work/bpyvenv/bin/python scripts/film_angle_compare.py --bubble target/debug/bubble
Writes OUT/film_angle.md and OUT/film_angle.csv.
"""

import argparse
import csv
import math
import os
import subprocess
import sys
import tempfile
import warnings

import numpy as np

warnings.filterwarnings("ignore")  # colour-science's notes about missing SciPy/Matplotlib

import colour  # noqa: E402
import tmm  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# XYZ (D65) -> linear Rec.709: the matrix Cycles falls back on and what Blender's OCIO
# config gives (its scene linear is Rec.709), IEC 61966-2-1 to 7 digits.
XYZ_TO_709 = np.array([
    [3.2404542, -1.5371385, -0.4985314],
    [-0.9692660, 1.8760108, 0.0415560],
    [0.0556434, -0.2040259, 1.0572252],
])


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--bubble", default=os.path.join(REPO, "target", "debug", "bubble"))
    p.add_argument("--thickness", default="400,500", help="film thicknesses, nm")
    p.add_argument("--angles", default="0,30,45,60,65,70,75,80,85", help="degrees")
    p.add_argument("--ior", type=float, default=1.33)
    p.add_argument("--no-cycles", action="store_true", help="leave out the Cycles renders")
    p.add_argument("--transmission", action="store_true",
                   help="also render Cycles' transmission (R + T check)")
    p.add_argument("--spp", type=int, default=256)
    p.add_argument("--out", default="film_angle_out")
    p.add_argument("--reference-csv", metavar="PATH",
                   help="also write the tmm D65 column as film_ior,thickness_nm,angle_deg,"
                        "r_linear,g_linear,b_linear (the film_colour_shared.csv layout)")
    return p.parse_args()


# ------------------------------------------------------------------ spectra (tmm)
def tmm_r(ior, d_nm, angle_deg, lambdas):
    """Unpolarised R(λ) of air | film | air from tmm's coherent transfer matrices."""
    th = math.radians(angle_deg)
    out = []
    for lam in lambdas:
        rs = tmm.coh_tmm("s", [1.0, ior, 1.0], [np.inf, d_nm, np.inf], th, lam)["R"]
        rp = tmm.coh_tmm("p", [1.0, ior, 1.0], [np.inf, d_nm, np.inf], th, lam)["R"]
        out.append(0.5 * (rs + rp))
    return np.array(out)


def belcour_barla_r(ior, d_nm, angle_deg, lambdas, terms):
    """Cycles' Airy series per wavelength: R12 + Rs + 2 Σ_{m=1..terms} C_m p^m cos(m 2π OPD/λ)
    per polarisation (Belcour & Barla 2017, eq. 10, as bsdf_util.h writes it), averaged."""
    c1 = math.cos(math.radians(angle_deg))
    s1 = 1.0 - c1 * c1
    c2 = math.sqrt(1.0 - s1 / ior**2)
    total = np.zeros(len(lambdas))
    for pol in ("s", "p"):
        if pol == "s":
            r12 = (c1 - ior * c2) / (c1 + ior * c2)
        else:
            r12 = (ior * c1 - c2) / (ior * c1 + c2)
        r23 = -r12  # film -> air: the same interface from the other side
        R12 = r12 * r12
        R23 = r23 * r23
        # Cycles: phasor = phasor23 * -phasor12 (reflection phases 0 or π).
        p = math.copysign(1.0, r23) * -math.copysign(1.0, r12)
        T121 = 1.0 - R12
        r123 = math.sqrt(R12 * R23)
        Rs = T121**2 * R23 / (1.0 - R12 * R23)
        R = np.full(len(lambdas), R12 + Rs)
        cm = Rs - T121
        opd = 2.0 * ior * d_nm * c2
        for m in range(1, terms + 1):
            cm *= r123
            R += 2.0 * cm * p**m * np.cos(2.0 * math.pi * m * opd / np.asarray(lambdas))
        total += 0.5 * R
    return total


# ------------------------------------------------------------------ colour
GRID5 = np.arange(380.0, 781.0, 5.0)
GRID1 = np.arange(360.0, 831.0, 1.0)


def srgb_d65(r5):
    """colour-science: R(λ) on GRID5 under D65, CIE 1931 2°, perfect reflector Y = 1, linear sRGB."""
    shape = colour.SpectralShape(380, 780, 5)
    sd = colour.SpectralDistribution(dict(zip(GRID5, r5)))
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    ill = colour.SDS_ILLUMINANTS["D65"].copy().align(shape)
    xyz = colour.sd_to_XYZ(sd, cmfs=cmfs, illuminant=ill, method="Integration") / 100.0
    return colour.XYZ_to_RGB(xyz, "sRGB", apply_cctf_encoding=False)


def cycles_weights():
    """Cycles' channel sensitivities on GRID1: Rec.709 from the CIE 1931 CMFs under equal
    energy, each channel scaled to sum 1 (the table's DC normalisation)."""
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    xyz = np.array([cmfs[l] for l in GRID1])
    w = xyz @ XYZ_TO_709.T
    return w / w.sum(axis=0)


def weigh(w, r1):
    return r1 @ w


# ------------------------------------------------------------------ Bubble
def bubble_rgb(binary, ior, d_nm, angle_deg):
    r = subprocess.run([binary, "film", "--rgb", "--model", "spectral", "--ior", str(ior),
                        "--thickness-nm", str(d_nm), "--angle-deg", str(angle_deg)],
                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f"{binary} film failed: {r.stderr.strip()}")
    rows = [l for l in r.stdout.splitlines() if l.strip()]
    return np.array([float(x) for x in rows[-1].split(",")[-3:]])


# ------------------------------------------------------------------ Cycles
class CyclesFilm:
    """A flat film on z = 0 (normal +Z), an orthographic camera, a world white for +z."""

    def __init__(self, ior, spp):
        import bpy

        self.bpy = bpy
        bpy.ops.wm.read_factory_settings(use_empty=True)
        scene = bpy.context.scene
        scene.render.engine = "CYCLES"
        c = scene.cycles
        c.device = "CPU"
        c.samples = spp
        c.use_adaptive_sampling = False
        c.use_denoising = False
        c.max_bounces = 4
        c.glossy_bounces = 4
        c.transmission_bounces = 4
        c.caustics_reflective = True
        c.caustics_refractive = True
        c.blur_glossy = 0.0
        c.sample_clamp_direct = 0.0
        c.sample_clamp_indirect = 0.0
        r = scene.render
        r.resolution_x = r.resolution_y = 64
        r.resolution_percentage = 100
        r.image_settings.file_format = "OPEN_EXR"
        r.image_settings.color_depth = "32"
        scene.view_settings.view_transform = "Standard"
        self.scene = scene

        world = bpy.data.worlds.new("halves")
        scene.world = world
        world.use_nodes = True
        nt = world.node_tree
        nt.nodes.clear()
        tc = nt.nodes.new("ShaderNodeTexCoord")
        sep = nt.nodes.new("ShaderNodeSeparateXYZ")
        gt = nt.nodes.new("ShaderNodeMath")
        gt.operation = "GREATER_THAN"
        gt.inputs[1].default_value = 0.0
        self.flip = nt.nodes.new("ShaderNodeMath")
        self.flip.operation = "MULTIPLY"
        self.flip.inputs[1].default_value = 1.0
        bg = nt.nodes.new("ShaderNodeBackground")
        bg.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
        wo = nt.nodes.new("ShaderNodeOutputWorld")
        nt.links.new(tc.outputs["Generated"], sep.inputs[0])
        nt.links.new(sep.outputs["Z"], self.flip.inputs[0])
        nt.links.new(self.flip.outputs[0], gt.inputs[0])
        nt.links.new(gt.outputs[0], bg.inputs["Strength"])
        nt.links.new(bg.outputs["Background"], wo.inputs["Surface"])

        mesh = bpy.data.meshes.new("film")
        s = 50.0
        mesh.from_pydata([(-s, -s, 0), (s, -s, 0), (s, s, 0), (-s, s, 0)], [], [(0, 1, 2, 3)])
        mesh.update()
        obj = bpy.data.objects.new("film", mesh)
        scene.collection.objects.link(obj)
        mat = bpy.data.materials.new("film")
        mat.use_nodes = True
        self.bsdf = mat.node_tree.nodes["Principled BSDF"]
        b = self.bsdf.inputs
        b["Base Color"].default_value = (1.0, 1.0, 1.0, 1.0)
        b["Metallic"].default_value = 0.0
        b["Roughness"].default_value = 0.0
        b["IOR"].default_value = 1.0
        b["Transmission Weight"].default_value = 1.0
        b["Thin Film IOR"].default_value = ior
        obj.data.materials.append(mat)

        cam_data = bpy.data.cameras.new("camera")
        cam_data.type = "ORTHO"
        cam_data.ortho_scale = 0.5
        self.cam = bpy.data.objects.new("camera", cam_data)
        scene.collection.objects.link(self.cam)
        scene.camera = self.cam

    def render(self, d_nm, angle_deg, transmission=False):
        from mathutils import Vector

        bpy = self.bpy
        self.bsdf.inputs["Thin Film Thickness"].default_value = d_nm
        self.flip.inputs[1].default_value = -1.0 if transmission else 1.0
        th = math.radians(angle_deg)
        view = Vector((math.sin(th), 0.0, -math.cos(th)))  # towards the film
        self.cam.location = -10.0 * view
        self.cam.rotation_euler = view.to_track_quat("-Z", "Y").to_euler()
        path = os.path.join(tempfile.mkdtemp(), "film.exr")
        self.scene.render.filepath = path
        bpy.ops.render.render(write_still=True)
        img = bpy.data.images.load(path)
        px = np.array(img.pixels[:], dtype=np.float64).reshape(-1, 4)[:, :3]
        bpy.data.images.remove(img)
        return px.mean(axis=0)


def products_table(ior, thicknesses, angles):
    """Light that meets the film twice: through the front wall and the back wall (T·T,
    what a bubble shows of the world behind it) and through, reflected inside, through
    (T·R·T). Per wavelength (what tmm says, and what a spectral tracer multiplies) against
    the product of the channel colours (what an RGB tracer, Cycles or Bubble's `lut`,
    multiplies); both under D65."""
    out = [
        "",
        "Two meetings with the film, D65: the colour of the per-wavelength product (tmm) "
        "against the product of the colours (an RGB renderer), R, G, B.",
        "",
        "| d nm | θ° | T·T per λ | T·T of colours | ratio | T·R·T per λ | T·R·T of colours | ratio |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for d in thicknesses:
        for ang in angles:
            r = tmm_r(ior, d, ang, GRID5)
            t = 1.0 - r
            rc, tc = srgb_d65(r), srgb_d65(t)
            tt, ttc = srgb_d65(t * t), tc * tc
            trt, trtc = srgb_d65(t * r * t), tc * rc * tc

            def ratio(x, y):
                return ", ".join(f"{u / v:.2f}" if abs(v) > 1e-3 else "-" for u, v in zip(x, y))

            out.append(f"| {d:.0f} | {ang:g} | {fmt(tt)} | {fmt(ttc)} | {ratio(tt, ttc)} | "
                       f"{fmt(trt)} | {fmt(trtc)} | {ratio(trt, trtc)} |")
    return out


# ------------------------------------------------------------------ main
def fmt(v):
    return ", ".join(f"{x:.4f}" for x in v)


def rel(a, b):
    return ", ".join(f"{(x - y) / y * 100:+.1f}%" if abs(y) > 1e-3 else f"{x - y:+.4f}"
                     for x, y in zip(a, b))


def main():
    a = parse_args()
    thicknesses = [float(t) for t in a.thickness.split(",") if t.strip()]
    angles = [float(t) for t in a.angles.split(",") if t.strip()]
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    have_bubble = os.path.exists(a.bubble)
    if not have_bubble:
        print(f"{a.bubble}: no such binary, Bubble column left out", file=sys.stderr)
    cyc = None
    if not a.no_cycles:
        try:
            cyc = CyclesFilm(a.ior, a.spp)
        except ImportError:
            print("no bpy: Cycles column left out", file=sys.stderr)

    w = cycles_weights()
    rows, worst_series = [], 0.0
    for d in thicknesses:
        for ang in angles:
            r5 = tmm_r(a.ior, d, ang, GRID5)
            r1 = tmm_r(a.ior, d, ang, GRID1)
            full = belcour_barla_r(a.ior, d, ang, GRID1, 400)
            worst_series = max(worst_series, float(np.max(np.abs(full - r1))))
            row = {
                "d": d, "angle": ang,
                "tmm_d65": srgb_d65(r5),
                "tmm_e": weigh(w, r1),
                "bb3": np.clip(weigh(w, belcour_barla_r(a.ior, d, ang, GRID1, 3)), 0, 1),
                "r_mean": float(r1.mean()),
            }
            if have_bubble:
                row["bubble"] = bubble_rgb(a.bubble, a.ior, d, ang)
            if cyc is not None:
                row["cycles"] = cyc.render(d, ang)
                if a.transmission:
                    row["cycles_t"] = cyc.render(d, ang, transmission=True)
            rows.append(row)
            print(f"{d:.0f} nm {ang:4.1f}°: done", file=sys.stderr, flush=True)

    cols = ["tmm_d65", "bubble", "tmm_e", "bb3", "cycles"]
    names = {"tmm_d65": "tmm D65", "bubble": "Bubble", "tmm_e": "tmm E/ch",
             "bb3": "BB m<=3", "cycles": "Cycles"}
    cols = [c for c in cols if c in rows[0]]
    lines = [
        f"Film IOR {a.ior}, in air; linear Rec.709 of the reflected light (white light "
        "(1, 1, 1) in, so R of a perfect mirror is (1, 1, 1)). Errors per channel: Bubble "
        "against tmm D65, Cycles against tmm D65 and against tmm E/ch (Cycles' own "
        f"weighting), BB m<=3 against Cycles. Airy series with all terms vs tmm: max "
        f"|ΔR(λ)| = {worst_series:.1e}.",
        "",
        "| d nm | θ° | " + " | ".join(names[c] for c in cols) + " | Bubble−tmm | "
        "Cycles/tmm D65 | Cycles/tmm E | Cycles/BB m≤3 |",
        "|" + "---|" * (len(cols) + 6),
    ]
    for r in rows:
        cells = [f"{r['d']:.0f}", f"{r['angle']:g}"] + [fmt(r[c]) for c in cols]
        cells.append(", ".join(f"{x:+.4f}" for x in r["bubble"] - r["tmm_d65"])
                     if "bubble" in r else "")
        if "cycles" in r:
            cells += [rel(r["cycles"], r["tmm_d65"]), rel(r["cycles"], r["tmm_e"]),
                      rel(r["cycles"], r["bb3"])]
        else:
            cells += ["", "", ""]
        lines.append("| " + " | ".join(cells) + " |")
    if rows and "cycles_t" in rows[0]:
        worst = max(float(np.max(np.abs(r["cycles"] + r["cycles_t"] - 1))) for r in rows)
        lines += ["", f"Cycles R + T − 1: at most {worst:.1e} over the table."]
    lines += products_table(a.ior, thicknesses, [x for x in angles if x >= 45])
    report = "\n".join(lines) + "\n"
    with open(os.path.join(out, "film_angle.md"), "w") as f:
        f.write(report)
    with open(os.path.join(out, "film_angle.csv"), "w", newline="") as f:
        wr = csv.writer(f)
        head = ["thickness_nm", "angle_deg"] + [f"{c}_{k}" for c in cols for k in "rgb"]
        wr.writerow(head)
        for r in rows:
            wr.writerow([r["d"], r["angle"]] + [f"{x:.6f}" for c in cols for x in r[c]])
    if a.reference_csv:
        with open(a.reference_csv, "w", newline="") as f:
            wr = csv.writer(f)
            wr.writerow(["film_ior", "thickness_nm", "angle_deg", "r_linear", "g_linear",
                         "b_linear"])
            for r in rows:
                wr.writerow([f"{a.ior:.6f}", f"{r['d']:.6f}", f"{r['angle']:.6f}"]
                            + [f"{x:.7f}" for x in r["tmm_d65"]])
    print(report)
    print(f"wrote {out}/film_angle.md and {out}/film_angle.csv")


if __name__ == "__main__":
    main()
