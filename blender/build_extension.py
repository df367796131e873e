"""Builds the add-on as a Blender extension zip: the package's files at the zip's root
with blender_manifest.toml, as `blender --command extension build` lays it out. Install
it with Edit → Preferences → Get Extensions → Install from Disk.

    python3 blender/build_extension.py [OUT_DIR]     # default: target/
"""

import sys
import tomllib
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
PACKAGE = HERE / "bubble_blender"


def build(out_dir):
    manifest = tomllib.loads((PACKAGE / "blender_manifest.toml").read_text())
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{manifest['id']}-{manifest['version']}.zip"
    tmp = target.with_suffix(".zip.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(PACKAGE.rglob("*")):
            if path.is_file() and "__pycache__" not in path.parts:
                z.write(path, path.relative_to(PACKAGE).as_posix())
    tmp.replace(target)
    return target


if __name__ == "__main__":
    print(build(sys.argv[1] if len(sys.argv) > 1 else HERE.parent / "target"))
