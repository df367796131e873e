"""Reads the binary glTF frames `bubble simulate --export-format glb` writes, without
Blender's glTF importer: the layout is Bubble's own (float32 POSITION, uint32 indices,
float32 `_THICKNESS` and `_FILM_IOR` per vertex, and for a foam one primitive per
region pair with the pair in `extras.bubble_regions`), and reading it directly keeps
the thickness, each bubble's film index and the region labels exactly, fast, in every
Blender version."""

import json
import struct

_COMPONENTS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
_FORMATS = {5126: "f", 5125: "I", 5123: "H", 5121: "B"}


class GlbError(Exception):
    pass


def _chunks(data, path):
    if len(data) < 20 or data[:4] != b"glTF":
        raise GlbError(f"{path}: not a binary glTF file")
    _, version, length = struct.unpack_from("<4sII", data, 0)
    if version != 2 or length > len(data):
        raise GlbError(f"{path}: unsupported or truncated glTF (version {version})")
    offset, doc, binary = 12, None, b""
    while offset + 8 <= length:
        size, kind = struct.unpack_from("<II", data, offset)
        body = data[offset + 8 : offset + 8 + size]
        if kind == 0x4E4F534A:
            doc = json.loads(body.decode("utf-8"))
        elif kind == 0x004E4942:
            binary = body
        offset += 8 + size
    if doc is None:
        raise GlbError(f"{path}: no JSON chunk")
    return doc, binary


def _accessor(doc, binary, index):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    n = _COMPONENTS[acc["type"]]
    fmt = _FORMATS[acc["componentType"]]
    count = acc["count"]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    size = struct.calcsize(fmt)
    stride = view.get("byteStride", n * size)
    if stride == n * size:
        flat = struct.unpack_from(f"<{count * n}{fmt}", binary, start)
    else:
        flat = []
        for i in range(count):
            flat.extend(struct.unpack_from(f"<{n}{fmt}", binary, start + i * stride))
    if n == 1:
        return list(flat)
    return [tuple(flat[i * n : (i + 1) * n]) for i in range(count)]


def read(path):
    """The frame as a dict: `positions` [(x, y, z)], `faces` [(a, b, c)], `thickness`
    [nm per vertex] and `film_ior` [the refractive index of each vertex's bubble]
    (each empty when absent: files written before Bubble exported it) and `regions`
    [(a, b) per face] (None for a single film). Primitives are concatenated (a foam's
    border vertices appear once per sheet, each with its sheet's normal, as the file
    stores them)."""
    with open(path, "rb") as f:
        data = f.read()
    doc, binary = _chunks(data, path)
    positions, faces, thickness, film_ior, regions = [], [], [], [], []
    labelled = False
    for mesh in doc.get("meshes", []):
        for prim in mesh.get("primitives", []):
            if prim.get("mode", 4) != 4:
                continue
            attrs = prim["attributes"]
            base = len(positions)
            pts = _accessor(doc, binary, attrs["POSITION"])
            positions.extend(pts)
            if "_THICKNESS" in attrs:
                thickness.extend(_accessor(doc, binary, attrs["_THICKNESS"]))
            if "_FILM_IOR" in attrs:
                film_ior.extend(_accessor(doc, binary, attrs["_FILM_IOR"]))
            if "indices" in prim:
                idx = _accessor(doc, binary, prim["indices"])
            else:
                idx = list(range(len(pts)))
            tris = [(base + idx[i], base + idx[i + 1], base + idx[i + 2]) for i in range(0, len(idx) - 2, 3)]
            faces.extend(tris)
            pair = (prim.get("extras") or {}).get("bubble_regions")
            if pair is not None:
                labelled = True
            regions.extend([tuple(pair) if pair is not None else (1, 0)] * len(tris))
    if not faces:
        raise GlbError(f"{path}: no triangles")
    for name, values in (("_THICKNESS", thickness), ("_FILM_IOR", film_ior)):
        if values and len(values) != len(positions):
            raise GlbError(f"{path}: {name} has {len(values)} values for {len(positions)} vertices")
    return {
        "positions": positions,
        "faces": faces,
        "thickness": thickness,
        "film_ior": film_ior,
        "regions": regions if labelled else None,
    }
