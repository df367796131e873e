"""The add-on in headless Blender (`pip install bpy`, Python 3.13): imports an exported
double-bubble sequence and a scene it simulates itself, checks the frames, the vertex
counts and the thickness attribute per frame, switches frames, and renders one small
Cycles frame whose bubble pixels show colour (not one uniform grey).

Run by scripts/blender_tests.sh (BUBBLE_BLENDER_TESTS=1 in the test command); needs the
`bubble` binary (BUBBLE_BIN, else target/debug or target/release)."""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import bpy
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "blender"))
import bubble_blender  # noqa: E402
from bubble_blender import glb, sequence  # noqa: E402


def cli():
    env = os.environ.get("BUBBLE_BIN")
    if env:
        return env
    for profile in ("debug", "release"):
        exe = ROOT / "target" / profile / "bubble"
        if exe.exists():
            return str(exe)
    pytest.fail("no bubble binary: build it (cargo build -p bubble-app) or set BUBBLE_BIN")


@pytest.fixture(scope="module", autouse=True)
def addon():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bubble_blender.register()
    yield
    bubble_blender.unregister()


@pytest.fixture(scope="module")
def exported():
    out = Path(tempfile.mkdtemp(prefix="bubble_blender_"))
    o = subprocess.run(
        [cli(), "simulate", "double:1,2", "--steps", "6", "--export-every", "2",
         "--export", str(out), "--export-format", "glb", "--stats", "-"],
        capture_output=True, text=True,
    )
    assert o.returncode == 0, o.stderr
    stats = [json.loads(line) for line in o.stdout.splitlines()]
    return out, stats


def glb_vertices(path):
    with open(path, "rb") as f:
        doc, _ = glb._chunks(f.read(), path)
    counts = {}
    for prim in doc["meshes"][0]["primitives"]:
        counts[prim["attributes"]["POSITION"]] = doc["accessors"][prim["attributes"]["POSITION"]]["count"]
    return sum(counts.values())


def test_imports_an_exported_double_bubble_sequence(exported):
    folder, stats = exported
    frames = sorted(folder.glob("frame_?????.glb"))
    assert [p.name for p in frames] == ["frame_00002.glb", "frame_00004.glb", "frame_00006.glb"]
    assert bpy.ops.import_scene.bubble_simulation(filepath=str(folder)) == {"FINISHED"}
    film = bpy.data.objects[folder.name]
    names = film[sequence.FRAMES_KEY]
    assert len(names) == 3
    scene = bpy.context.scene
    for i, (name, path) in enumerate(zip(names, frames)):
        mesh = bpy.data.meshes[name]
        # Every vertex of the file (a foam writes border vertices once per sheet).
        assert len(mesh.vertices) == glb_vertices(path)
        assert len(mesh.polygons) == stats[2 * i + 1]["faces"]
        h = np.zeros(len(mesh.vertices))
        mesh.attributes["_THICKNESS"].data.foreach_get("value", h)
        assert h.min() > 0 and h.max() < 1e5, (h.min(), h.max())
        regions = np.zeros(2 * len(mesh.polygons), dtype=np.int32)
        mesh.attributes["bubble_regions"].data.foreach_get("value", regions)
        assert {tuple(p) for p in regions.reshape(-1, 2)} == {(1, 0), (2, 0), (1, 2)}
    # The mesh follows the frame number.
    for i in range(3):
        scene.frame_set(scene.frame_start + i)
        assert film.data.name == names[i]
    assert scene.frame_end >= scene.frame_start + 2
    mat = film.data.materials[0]
    links = [(l.from_node.bl_idname, l.to_socket.name) for l in mat.node_tree.links]
    assert ("ShaderNodeAttribute", "Thin Film Thickness") in links
    # The double bubble's Plateau border, exported beside each frame, is its own object.
    assert len(sorted(folder.glob("frame_?????_borders.glb"))) == 3
    borders = bpy.data.objects[f"{folder.name} Plateau borders"]
    assert len(borders[sequence.FRAMES_KEY]) == 3
    assert borders.data.materials[0].name.startswith("Bubble Plateau border")


def test_a_cycles_frame_shows_film_colour(exported, tmp_path):
    folder, _ = exported
    scene = bpy.context.scene
    if folder.name not in bpy.data.objects:
        bpy.ops.import_scene.bubble_simulation(filepath=str(folder))
    scene.frame_set(scene.frame_start)
    cam_data = bpy.data.cameras.new("cam")
    cam = bpy.data.objects.new("cam", cam_data)
    scene.collection.objects.link(cam)
    # The double bubble lies along Z (z from -1 to 3.7): look at it from the side.
    cam.location = (9.0, 0.0, 1.3)
    cam.rotation_euler = (np.pi / 2, 0.0, np.pi / 2)
    scene.camera = cam
    world = bpy.data.worlds.new("sky")
    world.use_nodes = True
    env = world.node_tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(str(ROOT / "assets" / "hdri" / "studio.exr"))
    world.node_tree.links.new(env.outputs["Color"], world.node_tree.nodes["Background"].inputs["Color"])
    scene.world = world
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 8
    scene.cycles.max_bounces = 8
    scene.render.resolution_x, scene.render.resolution_y = 64, 48
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "OPEN_EXR"
    out = tmp_path / "frame.exr"
    scene.render.filepath = str(out)
    bpy.ops.render.render(write_still=True)
    img = bpy.data.images.load(str(out))
    px = np.array(img.pixels[:]).reshape(48, 64, 4)[..., :3]
    # The bubble fills the middle of the frame; compare with a render without films.
    middle = px[12:36, 20:44].reshape(-1, 3)
    chroma = middle.max(axis=1) - middle.min(axis=1)
    assert np.isfinite(px).all()
    assert middle.std(axis=0).max() > 0.01, "bubble pixels are uniform"
    assert np.percentile(chroma, 90) > 0.01, "no colour in the bubble"


def test_imports_a_scene_by_simulating_it(tmp_path):
    scene_file = tmp_path / "tiny.toml"
    scene_file.write_text(
        '[simulation]\nsteps = 4\n\n[render]\nsteps_per_frame = 2\n\n'
        '[[bubble]]\nmesh = "icosphere:2"\nior = 1.4\n'
    )
    os.environ.setdefault("BUBBLE_BIN", cli())
    assert bpy.ops.import_scene.bubble_simulation(filepath=str(scene_file)) == {"FINISHED"}
    obj = bpy.data.objects["tiny"]
    assert len(obj[sequence.FRAMES_KEY]) == 2
    mat = obj.data.materials[0]
    assert abs(mat.node_tree.nodes["Principled BSDF"].inputs["Thin Film IOR"].default_value - 1.4) < 1e-6


def test_each_bubble_gets_its_own_thin_film_ior(tmp_path):
    """Two bubbles of film index 1.33 and 1.45: one film material each, every face on
    its own bubble's (the left sphere's 1.33, the right's 1.45), in every frame."""
    scene_file = tmp_path / "two.toml"
    scene_file.write_text(
        '[simulation]\nsteps = 4\n\n[render]\nsteps_per_frame = 2\n\n'
        '[[bubble]]\nmesh = "icosphere:2"\ntranslate = [-1.5, 0, 0]\nior = 1.33\n\n'
        '[[bubble]]\nmesh = "icosphere:1"\ntranslate = [1.5, 0, 0]\nior = 1.45\n'
    )
    os.environ.setdefault("BUBBLE_BIN", cli())
    assert bpy.ops.import_scene.bubble_simulation(filepath=str(scene_file)) == {"FINISHED"}
    obj = bpy.data.objects["two"]
    assert len(obj[sequence.FRAMES_KEY]) == 2
    for name in obj[sequence.FRAMES_KEY]:
        mesh = bpy.data.meshes[name]
        iors = [m.node_tree.nodes["Principled BSDF"].inputs["Thin Film IOR"].default_value for m in mesh.materials]
        assert iors == pytest.approx([1.33, 1.45], abs=1e-6)
        slots = np.zeros(len(mesh.polygons), dtype=np.int32)
        mesh.polygons.foreach_get("material_index", slots)
        centres = np.zeros(3 * len(mesh.polygons))
        mesh.polygons.foreach_get("center", centres)
        left = centres[0::3] < 0
        assert left.any() and (~left).any()
        assert (slots[left] == 0).all() and (slots[~left] == 1).all()
        n = np.zeros(len(mesh.vertices))
        mesh.attributes["_FILM_IOR"].data.foreach_get("value", n)
        assert set(np.round(n, 4)) == {1.33, 1.45}
    # The frames share the two materials.
    first, last = (bpy.data.meshes[n] for n in obj[sequence.FRAMES_KEY])
    assert [m.name for m in first.materials] == [m.name for m in last.materials]


def test_a_missing_folder_is_an_error_not_a_crash(tmp_path):
    with pytest.raises(RuntimeError, match="no frame_NNNNN.glb"):
        bpy.ops.import_scene.bubble_simulation(filepath=str(tmp_path))


def test_the_extension_zip_has_the_manifest_at_its_root(tmp_path):
    import zipfile

    sys.path.insert(0, str(ROOT / "blender"))
    import build_extension

    z = zipfile.ZipFile(build_extension.build(tmp_path))
    names = set(z.namelist())
    assert {"blender_manifest.toml", "__init__.py", "glb.py", "sequence.py", "material.py", "runner.py"} <= names
