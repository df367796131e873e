"""Bubble simulation importer for Blender: File → Import → Bubble simulation.

Picks a Bubble scene (.toml), which it simulates with the `bubble` binary, or a folder
of frames that `bubble simulate --export DIR --export-format glb` wrote, and imports the
sequence as one animated object whose mesh follows the frame number, with the film
thickness as the `_THICKNESS` attribute driving a Principled BSDF's thin film and each
bubble's faces on a film material of its own refractive index (`_FILM_IOR`), so Cycles
renders the simulated colours. A foam's Plateau borders and a film's wires come in as
their own animated objects."""

from pathlib import Path

import bpy
from bpy.props import StringProperty
from bpy_extras.io_utils import ImportHelper

from . import runner, sequence


class BubblePreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    bubble_binary: StringProperty(
        name="bubble binary",
        description="Path of the bubble executable (empty: BUBBLE_BIN or PATH)",
        subtype="FILE_PATH",
        default="",
    )

    def draw(self, context):
        self.layout.prop(self, "bubble_binary")


def _preferred_binary(context):
    addon = context.preferences.addons.get(__package__)
    return addon.preferences.bubble_binary if addon else ""


class IMPORT_SCENE_OT_bubble_simulation(bpy.types.Operator, ImportHelper):
    """Import a Bubble simulation: a scene (.toml, simulated now) or an exported folder"""

    bl_idname = "import_scene.bubble_simulation"
    bl_label = "Import Bubble simulation"
    bl_options = {"REGISTER", "UNDO"}

    filename_ext = ".toml"
    filter_glob: StringProperty(default="*.toml;*.glb", options={"HIDDEN"})

    def execute(self, context):
        path = Path(bpy.path.abspath(self.filepath))
        wm = context.window_manager
        try:
            if path.suffix.lower() == ".toml":
                _, _, ior = runner.scene_settings(path)
                wm.progress_begin(0, 100)
                folder = runner.simulate(
                    path,
                    _preferred_binary(context),
                    progress=lambda d, n: wm.progress_update(min(99, 100 * d // max(n, 1))),
                )
                wm.progress_end()
                name = path.stem
            else:
                folder = path if path.is_dir() else path.parent
                ior, name = 1.33, folder.name or "Bubble"
            objects = sequence.import_sequence(context, folder, film_ior=ior, name=name)
        except (runner.RunnerError, sequence.SequenceError, OSError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        for obj in context.selected_objects:
            obj.select_set(False)
        for obj in objects:
            obj.select_set(True)
        context.view_layer.objects.active = objects[0]
        self.report({"INFO"}, f"imported {len(objects[0][sequence.FRAMES_KEY])} frames from {folder}")
        return {"FINISHED"}


def _menu(self, context):
    self.layout.operator(IMPORT_SCENE_OT_bubble_simulation.bl_idname, text="Bubble simulation (.toml, frames)")


_CLASSES = (BubblePreferences, IMPORT_SCENE_OT_bubble_simulation)


def register():
    for cls in _CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.TOPBAR_MT_file_import.append(_menu)
    sequence.register()


def unregister():
    sequence.unregister()
    bpy.types.TOPBAR_MT_file_import.remove(_menu)
    for cls in reversed(_CLASSES):
        bpy.utils.unregister_class(cls)
