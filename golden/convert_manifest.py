"""Rewrite golden/manifest.toml from its [[golden]] entries into a `render batch` manifest, line
by line, keeping its comments and the order of its entries:

    [defaults] size, hsr         -> top-level options; its tolerances -> [check]
    [[golden]]                   -> [[jobs]]
    file = "house/x.png"         -> output = "../build/golden-out/house/x.png"
    scene = "models:a/b.obj"     -> scenes = ["a/b.obj"]   (found through scene_dirs)
    scene = "tests:a/b.glb"      -> scenes = ["a/b.glb"]
    scene = "house"              -> scenes = ["house"]
    an entry's own tolerances    -> its [jobs.check] table

    python golden/convert_manifest.py golden/manifest.toml   # rewrites it in place
"""
from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

OUT = "../build/golden-out/"
TOLERANCES = ("channel_tol", "max_bad_fraction", "max_rms")
HEADER = """\
# Golden images: a `render batch` manifest, so that the project's regression check is the
# users' tool (README "Golden images"):
#
#   render batch golden/manifest.toml --check golden            # compare; exit 1 on a change
#   render batch golden/manifest.toml --check golden --update   # or `make golden`
#
# tests/test_golden.py runs the same jobs and the same comparison (renderer/compare.py), one
# test per picture. Look at every changed picture before committing it. The outputs go to
# build/golden-out/, compared with the file of the same path here. Scene files are looked
# for in ../shared/models and tests/models (third-party, their licences beside them).

scene_dirs = ["../../shared/models", "../tests/models"]
"""
KEY = re.compile(r"^(\w+)\s*=\s*(.*?)(\s*#.*)?$")


def convert(text: str) -> str:
    tomllib.loads(text)  # a manifest that TOML cannot read is not rewritten
    out, check, section = [HEADER], [], None
    lines = text.splitlines()
    # the old header: the comment lines before the first table
    start = next(i for i, ln in enumerate(lines) if ln.startswith("["))
    for line in lines[start:] + ["[[end]]"]:
        if line.startswith("["):
            if check:
                out += ["[check]" if section == "defaults" else "[jobs.check]"] + check + [""]
                check = []
            section = "defaults" if line.strip() == "[defaults]" else "golden"
            if line.strip() == "[[golden]]":
                out.append("[[jobs]]")
            elif line.strip() not in ("[defaults]", "[[end]]"):
                raise ValueError(f"unexpected table {line!r}")
            continue
        m = KEY.match(line)
        if m is None:
            out.append(line)
            continue
        key, value, comment = m.group(1), m.group(2), m.group(3) or ""
        if key in TOLERANCES:
            check.append(line)
        elif key == "file":
            out.append(f'output = "{OUT}{tomllib.loads("v = " + value)["v"]}"{comment}')
        elif key == "scene":
            scene = tomllib.loads("v = " + value)["v"]
            scene = scene.split(":", 1)[1] if scene.startswith(("models:", "tests:")) else scene
            out.append(f'scenes = ["{scene}"]{comment}')
        else:
            out.append(line)
    text = "\n".join(out).rstrip() + "\n"
    return re.sub(r"\n{3,}", "\n\n", text)


if __name__ == "__main__":
    path = Path(sys.argv[1] if len(sys.argv) > 1 else "golden/manifest.toml")
    path.write_text(convert(path.read_text()))
