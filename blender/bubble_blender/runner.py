"""Runs `bubble simulate` on a scene to get a frame sequence, reporting progress."""

import os
import shutil
import subprocess
import tempfile
import tomllib
from pathlib import Path


class RunnerError(Exception):
    pass


def find_binary(preferred=""):
    """The `bubble` binary: the add-on preference, `BUBBLE_BIN`, or `bubble` on PATH."""
    for candidate in (preferred, os.environ.get("BUBBLE_BIN", "")):
        if candidate and Path(candidate).is_file():
            return candidate
    found = shutil.which("bubble")
    if found:
        return found
    raise RunnerError(
        "the bubble binary was not found: set it in the add-on's preferences or BUBBLE_BIN, or put it on PATH"
    )


def scene_settings(scene):
    """(steps, steps between exported frames, first bubble's film IOR) of a scene file,
    as the CLI's defaults fill them: frames every `[render] steps_per_frame` steps, so
    the imported sequence shows what `bubble render` would. The frames carry each
    bubble's own IOR (`_FILM_IOR`); this one is only for frames that lack it."""
    try:
        doc = tomllib.loads(Path(scene).read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise RunnerError(f"{scene}: {e}") from e
    steps = int(doc.get("simulation", {}).get("steps", 200))
    every = int(doc.get("render", {}).get("steps_per_frame", 10)) or 10
    bubbles = doc.get("bubble", [])
    ior = float(bubbles[0].get("ior", 1.33)) if bubbles else 1.33
    return steps, every, ior


def simulate(scene, binary="", out=None, progress=None):
    """Runs the scene and returns the folder of its glb frames. `progress(done, total)`
    is called per simulated step; errors carry the CLI's message."""
    exe = find_binary(binary)
    steps, every, _ = scene_settings(scene)
    out = Path(out or tempfile.mkdtemp(prefix="bubble_"))
    args = [exe, "simulate", str(scene), "--export", str(out), "--export-format", "glb",
            "--export-every", str(every), "--stats", "-"]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    done = 0
    for _ in proc.stdout:
        done += 1
        if progress:
            progress(done, steps)
    err = proc.stderr.read()
    if proc.wait() != 0:
        raise RunnerError(err.strip().splitlines()[-1] if err.strip() else f"bubble simulate failed ({proc.returncode})")
    return out
