"""Make the README's screen captures: the viewer's own ``--screenshot`` under Xvfb, driven by a ``--script``.

::

    python docs/capture.py            # writes docs/capture/01-add.png ... 04-inspect.png

It writes a small scene to a temporary folder, runs ``softrender view SCENE
--frames 2 --script STEPS.json`` once (under ``xvfb-run`` when there is no
display), the script taking a window screenshot after each step: a shape
added from the "Add / remove objects" panel, the torus selected by a click in
the OpenGL image (its outline in both images), the torus moved by a Ctrl +
drag, and the pixel inspector at a pixel where the transparent sphere is in
front of the torus. The window screenshots are reduced to a 64-colour palette
(the interface is flat colours; the renders are dithered by it) so the four
stay small.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "capture"
COLOURS = 64

SCENE = """\
# The README's capture scene: a torus over a floor.
[render]
size = [240, 180]
clear_color = [0.95, 0.95, 0.95, 1.0]

[camera]
eye = [0.0, -3.6, 2.2]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, 1.0]

[[objects]]
name = "floor"
shape = "plane"
shape_params = { size = 4.0 }
color = [0.55, 0.6, 0.65]
translate = [0.0, 0.0, -0.5]

[[objects]]
name = "torus"
shape = "torus"
color = [0.85, 0.55, 0.3]
"""


def steps(tmp: Path) -> list:
    """The scripted session: each step then a screenshot of the window."""
    shot = lambda name: [["wait", 3], ["screenshot", str(tmp / f"{name}.png")]]
    # image pixels (240 x 180): the torus's ring, and the middle of the transparent sphere
    return [
        ["add_shape", "sphere", {"segments": 32, "rings": 16}], ["set", "objects[2].alpha", 0.45],
        ["set", "objects[2].color", [0.3, 0.5, 0.9]], ["set", "objects[2].scale", [0.5, 0.5, 0.5]],
        ["set", "objects[2].translate", [1.1, -1.0, 0.1]], *shot("01-add"),
        ["click_image", "gl", 60, 75], *shot("02-select"),
        ["drag", "left", 50, 12, 6, "ctrl"], *shot("03-move"),
        ["target", "object"], ["scroll_sidebar", -1], ["mouse_image", "soft", 178, 112], ["wait_fragments"],
        ["pin"], *shot("04-inspect"),
    ]


def main() -> int:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        scene = tmp / "capture.toml"
        scene.write_text(SCENE)
        script = tmp / "steps.json"
        script.write_text(json.dumps(steps(tmp)))
        cmd = [sys.executable, "-m", "softrender_tools.cli", "view", str(scene), "--frames", "2",
               "--script", str(script)]
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            xvfb = shutil.which("xvfb-run")
            if xvfb is None:
                print("docs/capture.py: no display and no xvfb-run (apt-get install xvfb xauth)", file=sys.stderr)
                return 2
            cmd = [xvfb, "-a", "-s", "-screen 0 1600x900x24", *cmd]
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
        proc = subprocess.run(cmd, cwd=ROOT, env=env)
        if proc.returncode != 0:
            return proc.returncode
        from PIL import Image

        OUT.mkdir(parents=True, exist_ok=True)
        total = 0
        for png in sorted(tmp.glob("0*.png")):
            if png.stem.endswith(("-soft", "-gl")):
                continue
            out = OUT / png.name
            Image.open(png).convert("RGB").quantize(COLOURS, dither=Image.Dither.NONE).save(out, optimize=True)
            total += out.stat().st_size
            print(f"wrote {out.relative_to(ROOT)} ({out.stat().st_size // 1024} kB)")
        print(f"{total // 1024} kB in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
