"""The Python package against independent references and against the CLI: film values
against the shared tmm table, a run's stats line for line against `bubble simulate
--stats`, a render against `bubble render`'s EXR, and errors with the CLI's messages.

Needs the `bubble` binary (BUBBLE_BIN, else target/debug or target/release of the
checkout) and ../shared beside the checkout, as the Rust tests do."""

import csv
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import bubble

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared"


def cli():
    env = os.environ.get("BUBBLE_BIN")
    if env:
        return env
    for profile in ("debug", "release"):
        exe = ROOT / "target" / profile / "bubble"
        if exe.exists():
            return str(exe)
    pytest.fail("no bubble binary: build it (cargo build -p bubble-app) or set BUBBLE_BIN")


def run_cli(*args):
    return subprocess.run([cli(), *args], capture_output=True, text=True)


def test_film_reflectance_matches_tmm():
    rows = list(csv.DictReader(open(SHARED / "reference" / "thin_film_shared.csv")))
    assert len(rows) > 100
    for ior in sorted({r["film_ior"] for r in rows}):
        sel = [r for r in rows if r["film_ior"] == ior]
        col = lambda k: np.array([float(r[k]) for r in sel])
        got = bubble.film.reflectance(
            col("thickness_nm"), col("angle_deg"), col("wavelength_nm"), ior=float(ior)
        )
        err = np.abs(got - col("R")).max()
        assert err < 1e-6, f"ior {ior}: worst error {err:.2e}"


def test_film_reflectance_broadcasts():
    r = bubble.film.reflectance(500.0, [0.0, 30.0], [[450.0], [550.0], [650.0]])
    assert r.shape == (3, 2)
    assert r[1, 0] == bubble.film.reflectance(500.0, 0.0, 550.0)
    assert np.ndim(bubble.film.reflectance(500, 0, 550)) == 0
    # No film: the bare air|air "interface" reflects nothing.
    assert bubble.film.reflectance(0.0, 0.0, 550.0) == 0.0
    with pytest.raises(bubble.BubbleError, match="angle"):
        bubble.film.reflectance(500.0, 95.0, 550.0)


def without_timings(line):
    return {k: v for k, v in line.items() if not k.endswith("_ms")}


def test_steps_match_the_cli_stats_line_for_line():
    o = run_cli("simulate", "icosphere:3", "--steps", "12", "--stats", "-")
    assert o.returncode == 0, o.stderr
    want = [json.loads(l) for l in o.stdout.splitlines()]
    run = bubble.Run(bubble.Scene.load("icosphere:3"))
    assert run.stats is None
    got = run.step(7) + run.step(5)
    assert len(got) == len(want) == 12
    for g, w in zip(got, want):
        assert without_timings(g) == without_timings(w)
    assert run.stats == got[-1]
    assert run.steps_done == 12
    v, f, h = run.vertices, run.faces, run.thickness_nm
    assert v.shape == (want[-1]["vertices"], 3) and v.dtype == np.float64
    assert f.shape == (want[-1]["faces"], 3) and f.dtype == np.uint32
    assert h.shape == (v.shape[0],) and (h > 0).all()
    assert run.labels is None


def test_render_matches_the_cli_frame(tmp_path):
    out = tmp_path / "cli"
    o = run_cli(
        "render", "icosphere:2", "--backend", "cpu", "--frames", "1", "--spp", "4",
        "--width", "32", "--height", "24", "--format", "exr", "--out", str(out),
    )
    assert o.returncode == 0, o.stderr
    want = bubble.load_image(str(out / "frame_00000.exr"))
    got = bubble.render(bubble.Scene.load("icosphere:2"), spp=4, width=32, height=24)
    assert got.shape == (24, 32, 3) and got.dtype == np.float32
    assert np.isfinite(got).all()
    # The EXR holds half floats: equal to their precision, pixel by pixel.
    assert np.abs(got - want).max() <= 2e-3 * max(1.0, float(np.abs(want).max()))
    assert abs(got.mean() - want.mean()) < 1e-4
    assert got.std() > 0.01, "a bubble in front of a sky, not a flat image"


def test_from_mesh_foam_round_trip_and_exports(tmp_path):
    double = bubble.Run(bubble.Scene.load("double:1,2"))
    v, f, l = double.vertices, double.faces, double.labels
    assert l.shape == (f.shape[0], 2) and {tuple(p) for p in l} == {(1, 0), (2, 0), (1, 2)}
    run = bubble.Run(bubble.Scene.from_mesh(v, f.astype(np.int64), l.astype(np.int64)))
    line = run.step(3)[-1]
    regions = {r["region"]: r for r in line["regions"]}
    for r in regions.values():
        assert abs(r["volume"] / r["target"] - 1) < 1e-9
    # Bubble 1 (radius 1) has twice the pressure of bubble 2 (radius 2).
    assert abs(regions[1]["pressure"] / regions[2]["pressure"] - 2) < 0.05
    for name in ("state.obj", "state.glb", "state.usda"):
        assert run.export(tmp_path / name)
        assert (tmp_path / name).stat().st_size > 1000
    assert (tmp_path / "state_flabel.txt").exists()
    # The labelled OBJ reads back through the CLI.
    o = run_cli("check", str(tmp_path / "state.obj"), "--json")
    assert o.returncode == 0, o.stderr
    report = json.loads(o.stdout)
    assert report["labelled"] and report["valid"] and report["regions"] == 3
    assert report["faces"] == run.faces.shape[0] and report["intersections"] == 0


def test_errors_are_the_cli_messages(tmp_path):
    o = run_cli("simulate", "/nope/bubble.obj", "--steps", "1")
    assert o.returncode != 0
    cli_line = o.stderr.strip().removeprefix("error: ")
    # A scene names its meshes; they are read when a run starts.
    with pytest.raises(bubble.BubbleError) as e:
        bubble.Run(bubble.Scene.load("/nope/bubble.obj"))
    assert str(e.value) == cli_line
    assert "\n" not in str(e.value)
    with pytest.raises(bubble.BubbleError, match="outside"):
        bubble.Scene.from_mesh(np.zeros((3, 3)), np.array([[0, 1, 3]]))
    # An open triangle is not a closed bubble.
    with pytest.raises(bubble.BubbleError):
        bubble.Run(bubble.Scene.from_mesh(np.eye(3), np.array([[0, 1, 2]])))
    with pytest.raises(bubble.BubbleError, match="unknown|extension|exports"):
        bubble.Run(bubble.Scene.load("icosphere:1")).export(tmp_path / "x.stl")
