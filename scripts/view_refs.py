#!/usr/bin/env python3
"""Blender 4.5's own view transforms applied to a chart of patches: the references of
tests/views.rs (committed in tests/data/views/; needs `pip install bpy==4.5.18`).

    python3 scripts/view_refs.py OUT_DIR

The chart (65 x 6 pixels, row 0 at the top): columns are 0.18 * 2^s for s from -4 to +4 in
steps of 1/8 stop (8 stops), rows multiply that by grey (1, 1, 1), red (1, 0, 0), green
(0, 1, 0), blue (0, 0, 1), cyan (0, 1, 1) and orange (1, 0.5, 0.1), in linear Rec.709 (f32).
tests/views.rs builds the same chart. Writes, through Blender's colour management (display
sRGB, look None, gamma 1, 8-bit PNG by Image.save_render):

    OUT_DIR/standard.png   view Standard, exposure 0
    OUT_DIR/agx.png        view AgX, exposure 0
    OUT_DIR/agx+2.png      view AgX, exposure +2
    OUT_DIR/neutral.png    view Khronos PBR Neutral, exposure 0
"""
import os
import sys

import bpy
import numpy as np

WIDTH = 65
ROWS = [(1, 1, 1), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 1, 1), (1, 0.5, 0.1)]


def chart():
    """RGBA f32, row 0 at the top."""
    px = np.zeros((len(ROWS), WIDTH, 4), np.float32)
    for r, colour in enumerate(ROWS):
        for i in range(WIDTH):
            v = 0.18 * 2.0 ** (-4.0 + i / 8.0)
            px[r, i, :3] = np.float32(np.array(colour, np.float64) * v)
            px[r, i, 3] = 1
    return px


def main(out):
    os.makedirs(out, exist_ok=True)
    px = chart()
    img = bpy.data.images.new("chart", WIDTH, len(ROWS), float_buffer=True, alpha=True)
    img.colorspace_settings.name = "Linear Rec.709"
    img.pixels.foreach_set(px[::-1].ravel())  # Blender's rows run bottom-up
    scene = bpy.context.scene
    scene.display_settings.display_device = "sRGB"
    s = scene.render.image_settings
    s.file_format, s.color_depth, s.color_mode = "PNG", "8", "RGB"
    for name, view, ev in [
        ("standard", "Standard", 0),
        ("agx", "AgX", 0),
        ("agx+2", "AgX", 2),
        ("neutral", "Khronos PBR Neutral", 0),
    ]:
        v = scene.view_settings
        v.view_transform, v.look, v.exposure, v.gamma = view, "None", ev, 1
        img.save_render(os.path.join(out, name + ".png"), scene=scene)
    print("Blender", bpy.app.version_string, "->", out)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/views")
