"""A folder of exported frames as animated objects: one mesh per frame, switched by the
frame number (a `frame_change_pre` handler sets the object's mesh), so a film whose
topology changes with every remesh plays back as one object, and renders with Cycles
frame by frame."""

import re
from pathlib import Path

import bpy
from bpy.app.handlers import persistent

from . import glb, material

FRAME = re.compile(r"^frame_(\d+)(?:_(borders|wires))?\.glb$")
#: The object custom properties the frame handler reads.
FRAMES_KEY = "bubble_frames"
START_KEY = "bubble_frame_start"


class SequenceError(Exception):
    pass


def find_frames(folder):
    """`{part: [(step, path)]}` for the frames in `folder`, by step: part "" is the film,
    "borders" the Plateau borders, "wires" the wires."""
    parts = {}
    for p in Path(folder).iterdir():
        m = FRAME.match(p.name)
        if m:
            parts.setdefault(m.group(2) or "", []).append((int(m.group(1)), p))
    if "" not in parts:
        raise SequenceError(f"{folder}: no frame_NNNNN.glb files (export with `bubble simulate --export DIR --export-format glb`)")
    for frames in parts.values():
        frames.sort()
    return parts


def face_film_ior(frame, fallback):
    """The film refractive index of each face: its first vertex's bubble's (all three
    vertices of a face are on one film), to four decimals so that the float32 the
    file stores maps to the index the scene gave; `fallback` for every face of a file
    without `_FILM_IOR`."""
    iors = frame["film_ior"]
    if not iors:
        return [float(fallback)] * len(frame["faces"])
    return [round(float(iors[f[0]]), 4) for f in frame["faces"]]


def _film_slots(mesh, frame, fallback, film_material):
    """One material slot per film index of the frame, each face on its film's:
    `film_material(ior)` gives the (shared) material of an index."""
    face_ior = face_film_ior(frame, fallback)
    distinct = sorted(set(face_ior))
    for n in distinct:
        mesh.materials.append(film_material(n))
    slot = {n: i for i, n in enumerate(distinct)}
    mesh.polygons.foreach_set("material_index", [slot[n] for n in face_ior])


def _mesh(name, frame, film=None):
    """A frame's mesh; `film` = (fallback index, film_material) gives a film's faces
    their film materials."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(frame["positions"], [], frame["faces"])
    if film is not None:
        _film_slots(mesh, frame, *film)
    for attr_name, key in (("_THICKNESS", "thickness"), ("_FILM_IOR", "film_ior")):
        if frame[key]:
            attr = mesh.attributes.new(attr_name, "FLOAT", "POINT")
            attr.data.foreach_set("value", frame[key])
    if frame["regions"] is not None:
        attr = mesh.attributes.new("bubble_regions", "INT32_2D", "FACE")
        attr.data.foreach_set("value", [x for pair in frame["regions"] for x in pair])
    mesh.validate(clean_customdata=False)
    mesh.update()
    mesh.shade_smooth()
    # The frames are only reachable through the object's list: keep them in the file.
    mesh.use_fake_user = True
    return mesh


def _object(context, name, meshes, mat, start):
    """The object showing `meshes` by frame; `mat` (None: the meshes have theirs) is
    every mesh's material."""
    obj = bpy.data.objects.new(name, meshes[0])
    for mesh in meshes:
        if mat is not None:
            mesh.materials.append(mat)
    obj[FRAMES_KEY] = [m.name for m in meshes]
    obj[START_KEY] = start
    context.collection.objects.link(obj)
    return obj


def import_sequence(context, folder, film_ior=1.33, name="Bubble", progress=None):
    """Imports every frame of `folder`; returns the created objects (the film first,
    then borders and wires when the export has them). Blender frame `start + i` shows
    the i-th exported frame; the scene's frame range is set to cover them. Each
    bubble's faces get the film material of its own refractive index (`_FILM_IOR`,
    one material per index shared by all frames; `film_ior` for files without it)."""
    parts = find_frames(folder)
    start = context.scene.frame_start
    total = sum(len(v) for v in parts.values())
    done = 0
    objects = []
    films = {}

    def film_material(n):
        if n not in films:
            films[n] = material.film(n)
        return films[n]

    materials = {
        "": lambda: None,
        "borders": material.water,
        "wires": material.wire,
    }
    labels = {"": name, "borders": f"{name} Plateau borders", "wires": f"{name} wires"}
    for part in ("", "borders", "wires"):
        if part not in parts:
            continue
        meshes = []
        for step, path in parts[part]:
            try:
                frame = glb.read(path)
            except (OSError, glb.GlbError) as e:
                raise SequenceError(str(e)) from e
            film = (film_ior, film_material) if part == "" else None
            meshes.append(_mesh(f"{labels[part]} step {step:05}", frame, film))
            done += 1
            if progress:
                progress(done, total)
        objects.append(_object(context, labels[part], meshes, materials[part](), start))
    frames = len(parts[""])
    context.scene.frame_end = max(context.scene.frame_end if context.scene.frame_end > start else start, start + frames - 1)
    switch_meshes(context.scene)
    return objects


@persistent
def switch_meshes(scene, depsgraph=None):
    """Shows each imported object's mesh for the current frame (the last one past the
    end, the first before the start)."""
    for obj in scene.objects:
        names = obj.get(FRAMES_KEY)
        if not names:
            continue
        i = scene.frame_current - int(obj.get(START_KEY, 1))
        i = min(max(i, 0), len(names) - 1)
        mesh = bpy.data.meshes.get(names[i])
        if mesh is not None and obj.data != mesh:
            obj.data = mesh


def register():
    if switch_meshes not in bpy.app.handlers.frame_change_pre:
        bpy.app.handlers.frame_change_pre.append(switch_meshes)


def unregister():
    if switch_meshes in bpy.app.handlers.frame_change_pre:
        bpy.app.handlers.frame_change_pre.remove(switch_meshes)
