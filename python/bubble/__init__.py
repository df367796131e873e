"""Bubble from Python: soap-film simulation and thin-film path tracing, numpy in and out.

    import bubble
    scene = bubble.Scene.load("assets/scenes/double_bubble.toml")   # or "icosphere:5"
    run = bubble.Run(scene)
    run.step(10)
    run.vertices, run.faces, run.thickness_nm, run.stats
    run.export("state.glb")
    image = bubble.render(run, spp=16, width=320, height=240)       # float32 (H, W, 3)
    r = bubble.film.reflectance(500.0, 0.0, [450, 550, 650])

Everything runs the same library code as the `bubble` CLI, so the numbers (`run.stats`
are the `--stats` lines) and the pixels (`bubble.render` is `bubble render`'s frame)
agree with it. Errors raise `bubble.BubbleError` with the CLI's one-line message.
"""

import json as _json

from . import _native
from . import film
from ._native import BubbleError, Scene, load_image

__all__ = ["BubbleError", "Scene", "Run", "render", "film", "load_image"]


class Run:
    """A simulation run of a `Scene` (remeshing, film flow and bursting as it says)."""

    def __init__(self, scene):
        if not isinstance(scene, Scene):
            raise TypeError(f"bubble.Run needs a bubble.Scene, got {type(scene).__name__}")
        self._run = _native.Run(scene)

    def step(self, n=1):
        """Advances `n` steps; returns their stats (dicts with the `--stats` fields)."""
        n = int(n)
        if n < 0:
            raise ValueError("step: n must be >= 0")
        return [_json.loads(line) for line in self._run.step_json(n)]

    @property
    def stats(self):
        """The last step's stats (the `--stats` fields), None before the first step."""
        line = self._run.stats_json
        return None if line is None else _json.loads(line)

    @property
    def vertices(self):
        """(N, 3) float64 vertex positions."""
        return self._run.vertices

    @property
    def faces(self):
        """(F, 3) uint32 triangles (they change when the run remeshes)."""
        return self._run.faces

    @property
    def thickness_nm(self):
        """(N,) float64 film thickness per vertex, in nanometres."""
        return self._run.thickness_nm

    @property
    def labels(self):
        """(F, 2) uint32 region pairs of a foam, or None."""
        return self._run.labels

    @property
    def time(self):
        """Simulated seconds."""
        return self._run.time

    @property
    def steps_done(self):
        return self._run.steps_done

    def export(self, path):
        """Writes the current state to `path` (.obj, .glb or .usda) as `bubble simulate
        --export` writes a frame; False (nothing written) once every bubble has popped."""
        return self._run.export(str(path))

    def __repr__(self):
        return repr(self._run)


def render(scene_or_run, spp=None, width=None, height=None, backend="cpu", frame=0):
    """Path-traces a `Run`'s current state (or a `Scene`'s initial one) as the scene's
    camera sees it: linear Rec.709 (sRGB primaries, out-of-gamut colours desaturated into
    gamut) float32 (H, W, 3), the pixels `bubble render` writes to EXR.
    `spp`, `width`, `height` default to the scene's `[render]` values; `frame` picks
    the random stream as frame numbers do in `bubble render`; `backend` is "cpu",
    "gpu" or "auto"."""
    if isinstance(scene_or_run, Run):
        return scene_or_run._run.render(spp, width, height, frame, backend)
    if isinstance(scene_or_run, Scene):
        if frame != 0:
            raise ValueError("render: a Scene renders its initial state (frame 0); step a Run for later frames")
        return _native.render_scene(scene_or_run, spp, width, height, backend)
    raise TypeError(f"render needs a bubble.Scene or bubble.Run, got {type(scene_or_run).__name__}")
