"""Opens a Bubble USD export with Pixar's usd-core and prints what a DCC tool sees, as
JSON, for tests/cli_usd.rs to compare against the run: time samples, per-sample point,
face and index counts, the thickness primvar, normals and (for foams) region pairs."""
import json
import sys

from pxr import Usd, UsdGeom

stage = Usd.Stage.Open(sys.argv[1])
mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/bubble/film"))
assert mesh, "no /bubble/film mesh"
primvars = UsdGeom.PrimvarsAPI(mesh)
thickness = primvars.GetPrimvar("thickness")
regions = primvars.GetPrimvar("bubble:regions")
samples = []
for t in mesh.GetPointsAttr().GetTimeSamples():
    points = mesh.GetPointsAttr().Get(t)
    counts = mesh.GetFaceVertexCountsAttr().Get(t)
    indices = mesh.GetFaceVertexIndicesAttr().Get(t)
    normals = mesh.GetNormalsAttr().Get(t)
    h = thickness.Get(t)
    samples.append({
        "time": t,
        "points": len(points),
        "faces": len(counts),
        "indices": len(indices),
        "max_index": max(indices),
        "normals": len(normals),
        "thickness": len(h),
        "thickness_min": float(min(h)),
        "regions": len(regions.Get(t)) if regions else None,
        "step": mesh.GetPrim().GetAttribute("bubble:step").Get(t),
    })
print(json.dumps({
    "up": UsdGeom.GetStageUpAxis(stage),
    "start": stage.GetStartTimeCode(),
    "end": stage.GetEndTimeCode(),
    "thickness_interpolation": thickness.GetInterpolation(),
    "normals_interpolation": mesh.GetNormalsInterpolation(),
    "regions_interpolation": regions.GetInterpolation() if regions else None,
    "samples": samples,
}))
