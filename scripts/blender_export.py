#!/usr/bin/env python3
"""Export a Blender scene to glTF with AREA lamps turned into one-sided mesh emitters.

    python3 scripts/blender_export.py IN.blend OUT.gltf        (bpy as a Python module)
    blender -b IN.blend --python scripts/blender_export.py -- OUT.gltf
    Blender text editor: run on the open file (writes <file>.gltf next to the .blend,
    or set OUT below); the open file is restored afterwards and never saved.

    import blender_export; blender_export.export("/path/out.gltf")   # current scene

Blender's glTF exporter (KHR_lights_punctual) drops AREA lamps.  export() replaces each
area lamp, in memory only, by a mesh emitter of the same shape and size:

  * SQUARE / RECTANGLE -> one quad size x size_y (SQUARE: size x size);
    DISK / ELLIPSE -> a 64-segment polygon fan with diameters size (x size_y);
    object scale included (the mesh object gets the lamp's world matrix).
  * the face normal is the lamp's emitting direction (local -Z), so the FRONT face emits;
  * material: Principled BSDF, Base Color black, Specular IOR Level 0, roughness 1
    (a black Lambertian: an area lamp reflects nothing), Emission Color = lamp colour
    (x blackbody colour if use_temperature), Emission Strength = radiance
        L = P / (pi * A)   W/(m^2 sr),   P = energy * 2^exposure (* A if not normalize)
    where A is the world-space area (scale included).  This is what Cycles does for an
    area lamp with spread 180 deg (verified by rendering lamp vs. quad, see blender_refs.py
    --verify); use_backface_culling = True so the exporter writes doubleSided false.
  * the lamp object is removed from the export (the mesh takes its name + "_emitter").

Not representable (warned): spread < 180 deg (collimated area light), light node trees,
portals, light linking, per-object visibility.
Exporter options: GLTF_SEPARATE, export_lights, export_cameras, export_extras, rest default.

The state is restored after export (the emitters are deleted and the lamps put back), so the
open file is not damaged; nothing is saved.
"""
import math
import os
import sys

import bpy
from mathutils import Vector

SEGMENTS = 64
EXPORT_OPTIONS = dict(export_format="GLTF_SEPARATE", export_lights=True, export_cameras=True,
                      export_extras=True)


def lamp_power(light, area_world):
    """Total emitted power P in W of an area lamp (Blender 4.x semantics)."""
    p = light.energy * 2.0 ** getattr(light, "exposure", 0.0)
    if not getattr(light, "normalize", True):   # 4.4+: power per unit area if not normalized
        p *= area_world
    return p


def lamp_color(light):
    c = list(light.color)
    if getattr(light, "use_temperature", False):
        t = light.temperature_color
        c = [c[0] * t[0], c[1] * t[1], c[2] * t[2]]
    return c


def outline(light, segments=SEGMENTS):
    """Local-space outline (z = 0) of the lamp shape, counter-clockwise seen from +Z."""
    sx = light.size
    sy = light.size if light.shape in ("SQUARE", "DISK") else light.size_y
    if light.shape in ("SQUARE", "RECTANGLE"):
        hx, hy = sx / 2, sy / 2
        return [(-hx, -hy, 0.0), (hx, -hy, 0.0), (hx, hy, 0.0), (-hx, hy, 0.0)]
    return [(0.5 * sx * math.cos(2 * math.pi * k / segments),
             0.5 * sy * math.sin(2 * math.pi * k / segments), 0.0) for k in range(segments)]


def emitter_material(name, color, radiance):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes.get("Principled BSDF")
    p.inputs["Base Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    p.inputs["Metallic"].default_value = 0.0
    p.inputs["Roughness"].default_value = 1.0
    p.inputs["Specular IOR Level"].default_value = 0.0
    p.inputs["Emission Color"].default_value = (color[0], color[1], color[2], 1.0)
    p.inputs["Emission Strength"].default_value = radiance
    m.use_backface_culling = True          # -> glTF doubleSided: false (one-sided emitter)
    m["area_lamp_radiance"] = radiance     # informational (not exported: materials' extras are)
    return m


def replace_area_lamps(scene=None, log=print):
    """Replace the scene's AREA lamps by emitter meshes.  Returns an undo record."""
    scene = scene or bpy.context.scene
    bpy.context.view_layer.update()        # matrix_world of freshly built objects
    made, hidden = [], []
    for ob in list(scene.objects):
        if ob.type != "LIGHT" or ob.data.type != "AREA":
            continue
        li = ob.data
        mw = ob.matrix_world.copy()
        local = outline(li)
        # area in world space: local polygon area scaled by the lamp's x/y axis lengths
        ax, ay = mw.to_3x3().col[0], mw.to_3x3().col[1]
        a_local = 0.5 * sum(local[i][0] * local[(i + 1) % len(local)][1]
                            - local[(i + 1) % len(local)][0] * local[i][1] for i in range(len(local)))
        area = a_local * ax.cross(ay).length
        power = lamp_power(li, area)
        radiance = power / (math.pi * area)
        if getattr(li, "spread", math.pi) < math.pi - 1e-6:
            log(f"warning: {ob.name}: spread {math.degrees(li.spread):.1f} deg < 180 is not representable; "
                "exported as a Lambertian emitter")
        if li.use_nodes:
            log(f"warning: {ob.name}: light node tree ignored")
        # face normal along local -Z: wind the polygon clockwise seen from +Z; a mirroring
        # object matrix flips the world winding, so flip back.
        verts = list(reversed(local))
        if mw.to_3x3().determinant() < 0:
            verts = local
        me = bpy.data.meshes.new(ob.name + "_emitter")
        me.from_pydata(verts, [], [list(range(len(verts)))])
        me.update()
        mat = emitter_material(ob.name + "_emission", lamp_color(li), radiance)
        me.materials.append(mat)
        em = bpy.data.objects.new(ob.name + "_emitter", me)
        for col in ob.users_collection:
            col.objects.link(em)
        em.parent = ob.parent
        em.matrix_world = mw
        em["area_lamp"] = {"shape": li.shape, "size": li.size, "size_y": li.size_y, "power_W": power,
                           "area_m2": area, "radiance": radiance}
        made.append((em, me, mat))
        hidden.append((ob, ob.hide_get(), ob.hide_viewport, ob.hide_render))
        ob.hide_set(True)
        ob.hide_viewport = True
        ob.hide_render = True
        log(f"{ob.name}: {li.shape} {li.size:g} x {li.size_y:g} m, P = {power:g} W, A = {area:.6g} m^2 "
            f"-> emitter L = {radiance:.6g} W/(m^2 sr), colour {tuple(round(c, 4) for c in lamp_color(li))}")
    return {"made": made, "hidden": hidden}


def restore(rec):
    for em, me, mat in rec["made"]:
        bpy.data.objects.remove(em)
        bpy.data.meshes.remove(me)
        bpy.data.materials.remove(mat)
    for ob, h, hv, hr in rec["hidden"]:
        ob.hide_viewport = hv
        ob.hide_render = hr
        ob.hide_set(h)


def gltf_export(path, **extra):
    """Blender's glTF exporter with the project's options (GLTF_SEPARATE, lights, cameras,
    extras; everything else default)."""
    opts = dict(EXPORT_OPTIONS)
    opts.update(extra)
    bpy.ops.export_scene.gltf(filepath=os.path.abspath(path), **opts)


def export(path, keep=False, log=print):
    """Export the current scene to `path` with area lamps replaced.  With keep=True the
    replacement stays in memory (blender_refs.py renders that scene) and the undo record
    is returned; otherwise the scene is restored."""
    rec = replace_area_lamps(log=log)
    area_lamps = [ob for ob, *_ in rec["hidden"]]
    # Blender's exporter would warn about and skip the (hidden) area lamps anyway; unlink
    # them from the scene's collections for the export so nothing of them is written.
    links = []
    for ob in area_lamps:
        for col in list(ob.users_collection):
            col.objects.unlink(ob)
            links.append((col, ob))
    try:
        gltf_export(path)
    finally:
        for col, ob in links:
            col.objects.link(ob)
    if keep:
        return rec
    restore(rec)
    return None


def main(argv):
    if len(argv) == 2:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(argv[0]))
        export(argv[1])
    elif len(argv) == 1:
        export(argv[0])
    else:
        raise SystemExit("usage: python3 blender_export.py IN.blend OUT.gltf")


if __name__ == "__main__":
    if bpy.app.background or "--" in sys.argv or not bpy.app.binary_path.endswith(("blender", "blender.exe")):
        argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
        main(argv)
    else:  # Blender text editor on the open file
        fp = bpy.data.filepath
        export(os.path.splitext(fp)[0] + ".gltf" if fp else os.path.join(bpy.app.tempdir, "scene.gltf"))
