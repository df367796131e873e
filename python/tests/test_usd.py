"""`bubble simulate --export-format usd` read by Pixar's USD (usd-core): the layer opens,
has one time sample per exported frame with the run's vertex and face counts (changing
as it remeshes), and the thickness primvar; a foam's layer has its region pairs. The
same checks as tests/cli_usd.rs, here where scripts/python_tests.sh installs usd-core."""

import json
import subprocess

from pxr import Usd, UsdGeom

from test_bubble import cli


def simulate(tmp_path, shape, steps, every, *extra):
    out = tmp_path / "seq"
    o = subprocess.run(
        [cli(), "simulate", shape, "--steps", str(steps), "--export", str(out),
         "--export-every", str(every), "--export-format", "usd", "--stats", "-", *extra],
        capture_output=True, text=True,
    )
    assert o.returncode == 0, o.stderr
    stats = [json.loads(l) for l in o.stdout.splitlines()]
    stage = Usd.Stage.Open(str(out / "sequence.usda"))
    return stage, UsdGeom.Mesh(stage.GetPrimAtPath("/bubble/film")), stats


def test_a_remeshed_run_has_a_sample_per_frame(tmp_path):
    stage, mesh, stats = simulate(
        tmp_path, "icosphere:3", 12, 4, "--remesh-every", "5", "--target-edge", "0.12"
    )
    assert UsdGeom.GetStageUpAxis(stage) == "Y"
    codes = mesh.GetPointsAttr().GetTimeSamples()
    assert codes == [1.0, 2.0, 3.0]
    thickness = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("thickness")
    assert thickness.GetInterpolation() == "vertex"
    counts = []
    for code, step in zip(codes, (4, 8, 12)):
        line = stats[step - 1]
        points = mesh.GetPointsAttr().Get(code)
        faces = mesh.GetFaceVertexCountsAttr().Get(code)
        assert len(points) == line["vertices"] and len(faces) == line["faces"]
        assert len(mesh.GetFaceVertexIndicesAttr().Get(code)) == 3 * line["faces"]
        assert len(thickness.Get(code)) == line["vertices"] and min(thickness.Get(code)) > 0
        assert mesh.GetPrim().GetAttribute("bubble:step").Get(code) == step
        counts.append(len(points))
    assert counts[0] != counts[-1], "remeshing changed the topology between samples"


def test_a_foam_layer_has_region_pairs(tmp_path):
    _, mesh, stats = simulate(tmp_path, "double:1,2", 4, 2)
    regions = UsdGeom.PrimvarsAPI(mesh).GetPrimvar("bubble:regions")
    assert regions.GetInterpolation() == "uniform"
    assert mesh.GetNormalsInterpolation() == "faceVarying"
    pairs = {tuple(p) for p in regions.Get(2)}
    assert pairs == {(1, 0), (2, 0), (1, 2)}
    assert len(regions.Get(2)) == stats[3]["faces"]
