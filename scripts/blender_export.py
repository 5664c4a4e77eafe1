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

World -> scenes[0].extras.render.environment (photonmap's environment; the .gltf's JSON, or
a .glb's JSON chunk, is rewritten after Blender's exporter, which writes no world):

  * the world's active output (target All or Cycles) fed by a Background node:
      - Color unlinked or from an RGB node  -> {"color": [r, g, b], "strength": S, "visible": b}
      - Color from an Environment Texture (equirectangular), its Vector unlinked or from
        Texture Coordinate > Generated, optionally through one Mapping node
                                            -> {"uri": NAME, "strength": S, "rotation": DEG,
                                                "visible": b}
    S = Background Strength; radiance = colour x S (W/(m^2 sr), as Cycles).
  * the image: an .exr / .hdr file already in the .gltf's folder (or below it) is
    referenced where it is; another on-disk .exr / .hdr is copied next to the .gltf as
    <stem>-env.exr / .hdr; a packed .exr / .hdr is written out byte for byte; anything else
    (PNG, JPEG, generated, packed 8-bit, ...) has its pixels written as <stem>-env.exr
    (float32 RGB, ZIP, by this script; 8-bit sRGB images linearised with the sRGB curve).
  * rotation: the Mapping node's Z rotation, sign by its type (checked by Cycles renders,
    blender_refs.py --verify-env): POINT / VECTOR / NORMAL: rotation = -Z;
    TEXTURE: rotation = +Z.  (photonmap turns the direction by -rotation about glTF +Y,
    i.e. the map by +rotation, counter-clockwise seen from above.)
  * visible = false if the world's Ray Visibility > Camera is off or Film > Transparent is on.
  * world.use_nodes off -> {"color": world.color, "strength": 1}.
  * nothing is written for no world, Strength 0, a black colour, or an unlinked output.

Not representable (warned, with what was written instead): Sky Texture, Mix/Add shaders,
node math or any other node feeding Color (nothing written: black world); mirror-ball
projection (nothing); Vector from anything but Texture Coordinate > Generated, or a Mapping
with an unlinked Vector (nothing); Mapping X / Y rotation, location, non-uniform or negative
scale, and the Environment Texture's Texture Mapping / Color Mapping panels (ignored: the map
is written with the Z rotation only); a linked Strength (its unlinked value is used); Closest /
Cubic / Smart interpolation (photonmap interpolates bilinearly, as Cycles' Linear); the world
volume; world ray visibility off for diffuse / glossy / transmission rays; image colour spaces
other than Linear Rec.709 / Non-Color (and sRGB for 8-bit images) (values written as stored).
A render.environment already in the scene's custom property "render" is kept (noted).
"""
import json
import math
import os
import shutil
import struct
import sys
import zlib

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


# --------------------------------------------------------------------------------------
# world -> scenes[0].extras.render.environment
LINEAR_COLORSPACES = ("Linear Rec.709", "Non-Color", "Linear", "Raw", "scene_linear")


def _f(x):
    """A float32 value as its shortest decimal (0.2, not 0.20000000298023224)."""
    return float(f"{float(x):.7g}")


def _from(socket):
    """The node and output socket feeding `socket` (through reroutes), or (None, None)."""
    while socket is not None and socket.is_linked:
        link = socket.links[0]
        if not link.is_valid or link.is_muted:
            return None, None
        node = link.from_node
        if node.type == "REROUTE":
            socket = node.inputs[0]
            continue
        return node, link.from_socket
    return None, None


def _world_output(nt):
    outs = [n for n in nt.nodes if n.type == "OUTPUT_WORLD" and getattr(n, "target", "ALL") in ("ALL", "CYCLES")]
    active = [n for n in outs if getattr(n, "is_active_output", False)]
    return (active or outs or [None])[0]


def _srgb_to_linear(c):
    import numpy as np
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def write_exr_rgb(path, rgb):
    """Write an H x W x 3 float array (top row first) as a scanline float32 RGB OpenEXR, ZIP
    compressed (16 lines a block).  Plain Python + numpy + zlib, no colour management."""
    import numpy as np
    img = np.ascontiguousarray(np.asarray(rgb, dtype="<f4")[..., :3])
    h, w, _ = img.shape

    def attr(name, typ, data):
        return name.encode() + b"\0" + typ.encode() + b"\0" + struct.pack("<i", len(data)) + data
    chl = b"".join(c.encode() + b"\0" + struct.pack("<iBBBBii", 2, 0, 0, 0, 0, 1, 1) for c in "BGR") + b"\0"
    hdr = (struct.pack("<II", 20000630, 2)
           + attr("channels", "chlist", chl)
           + attr("compression", "compression", bytes([3]))
           + attr("dataWindow", "box2i", struct.pack("<iiii", 0, 0, w - 1, h - 1))
           + attr("displayWindow", "box2i", struct.pack("<iiii", 0, 0, w - 1, h - 1))
           + attr("lineOrder", "lineOrder", bytes([0]))
           + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
           + attr("screenWindowCenter", "v2f", struct.pack("<ff", 0.0, 0.0))
           + attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
           + b"\0")
    blocks = []
    for y0 in range(0, h, 16):
        rows = img[y0:y0 + 16]
        raw = b"".join(rows[i, :, c].tobytes() for i in range(rows.shape[0]) for c in (2, 1, 0))
        a = np.frombuffer(raw, dtype=np.uint8)
        t = np.concatenate([a[0::2], a[1::2]]).astype(np.int16)
        d = t.copy()
        d[1:] = (t[1:] - t[:-1] + 128) & 0xFF
        comp = zlib.compress(d.astype(np.uint8).tobytes(), 9)
        data = comp if len(comp) < len(raw) else raw
        blocks.append(struct.pack("<ii", y0, len(data)) + data)
    off, table = len(hdr) + 8 * len(blocks), []
    for blk in blocks:
        table.append(off)
        off += len(blk)
    with open(path, "wb") as f:
        f.write(hdr + struct.pack(f"<{len(blocks)}Q", *table) + b"".join(blocks))


def _write_pixels_exr(img, dst, log):
    """Write a bpy image's pixels (RGB; linear, 8-bit sRGB linearised) as an OpenEXR at dst."""
    import numpy as np
    w, h = img.size
    if w == 0 or h == 0:
        raise RuntimeError(f"image {img.name!r} has no pixels (missing file?)")
    px = np.empty(w * h * img.channels, dtype=np.float32)
    img.pixels.foreach_get(px)
    px = px.reshape(h, w, img.channels)
    rgb = px[..., :3] if img.channels >= 3 else np.repeat(px[..., :1], 3, axis=2)
    cs = img.colorspace_settings.name
    if not img.is_float:
        if cs == "sRGB":
            rgb = _srgb_to_linear(rgb)
        elif cs not in LINEAR_COLORSPACES:
            log(f"warning: world image {img.name!r}: colour space {cs!r} not converted; values written as stored")
    write_exr_rgb(dst, rgb[::-1])          # bpy's pixels start at the bottom row


def _env_image(img, gltf_path, log):
    """Put the world image next to the .gltf; returns its uri (relative to the .gltf)."""
    base = os.path.dirname(os.path.abspath(gltf_path))
    stem = os.path.splitext(os.path.basename(gltf_path))[0]
    src = bpy.path.abspath(img.filepath, library=img.library) if img.filepath else ""
    src = os.path.abspath(src) if src else ""
    ext = os.path.splitext(src)[1].lower()
    cs = img.colorspace_settings.name
    if img.is_float and cs not in LINEAR_COLORSPACES:
        log(f"warning: world image {img.name!r}: colour space {cs!r} is not Linear Rec.709; "
            "photonmap reads the values as linear Rec.709")
    if img.source == "FILE" and ext in (".exr", ".hdr"):
        if img.packed_file is not None:
            dst = os.path.join(base, stem + "-env" + ext)
            with open(dst, "wb") as f:
                f.write(img.packed_file.data)
            log(f"world image {img.name!r} (packed) -> {dst}")
            return os.path.basename(dst)
        if os.path.isfile(src):
            rel = os.path.relpath(src, base)
            if not rel.startswith(os.pardir + os.sep) and rel != os.pardir and not os.path.isabs(rel):
                return rel.replace(os.sep, "/")
            dst = os.path.join(base, stem + "-env" + ext)
            shutil.copyfile(src, dst)
            log(f"world image {src} -> {dst}")
            return os.path.basename(dst)
    if img.source not in ("FILE", "GENERATED"):
        log(f"warning: world image {img.name!r}: source {img.source} - only its current pixels are written")
    dst = os.path.join(base, stem + "-env.exr")
    _write_pixels_exr(img, dst, log)
    log(f"world image {img.name!r} ({img.source.lower()}{', packed' if img.packed_file else ''}, "
        f"{img.size[0]} x {img.size[1]}) written -> {dst}")
    return os.path.basename(dst)


def world_environment(gltf_path, scene=None, log=print):
    """The scene's world as photonmap's extras.render.environment (a dict), or None; writes
    the environment image next to `gltf_path` when there is one.  Warns about what is not
    representable (see the module docstring)."""
    scene = scene or bpy.context.scene
    w = scene.world
    if w is None:
        return None
    wname = f"world {w.name!r}"
    visible = True
    vis = getattr(w, "cycles_visibility", None)
    if vis is not None:
        visible = bool(vis.camera)
        off = [k for k in ("diffuse", "glossy", "transmission") if not getattr(vis, k, True)]
        if off:
            log(f"warning: {wname}: ray visibility off for {', '.join(off)} rays not representable (ignored)")
    if scene.render.film_transparent:
        visible = False
    if not w.use_nodes:
        c = [_f(x) for x in w.color]
        if max(c) <= 0.0:
            return None
        return {"color": c, "strength": 1.0, "visible": visible}
    nt = w.node_tree
    out = _world_output(nt) if nt is not None else None
    if out is None:
        return None
    if out.inputs.get("Volume") is not None and out.inputs["Volume"].is_linked:
        log(f"warning: {wname}: the world volume is not exported")
    bg, _ = _from(out.inputs["Surface"])
    if bg is None:
        return None
    if bg.type != "BACKGROUND":
        log(f"warning: {wname}: Surface is fed by a {bg.bl_idname} node ({bg.name!r}), not a Background; "
            "no environment exported (photonmap renders a black world)")
        return None
    strength_in = bg.inputs["Strength"]
    strength = _f(strength_in.default_value)
    if strength_in.is_linked:
        src, _ = _from(strength_in)
        log(f"warning: {wname}: Background Strength is fed by {src.bl_idname if src else 'a link'}; "
            f"exported with its unlinked value {strength:g}")
    if strength <= 0.0:
        return None
    col_in = bg.inputs["Color"]
    node, sock = _from(col_in)
    if node is None:
        c = [_f(x) for x in col_in.default_value[:3]]
        if max(c) <= 0.0:
            return None
        return {"color": c, "strength": strength, "visible": visible}
    if node.type == "RGB":
        c = [_f(x) for x in node.outputs[0].default_value[:3]]
        if max(c) <= 0.0:
            return None
        return {"color": c, "strength": strength, "visible": visible}
    if node.type != "TEX_ENVIRONMENT":
        what = "a Sky Texture" if node.type == "TEX_SKY" else f"a {node.bl_idname} node ({node.name!r})"
        log(f"warning: {wname}: Background Color is fed by {what}; not representable, "
            "no environment exported (photonmap renders a black world)")
        return None
    env = node
    if sock is not None and sock.name != "Color":
        log(f"warning: {wname}: Background Color is fed by the Environment Texture's {sock.name} output; "
            "no environment exported")
        return None
    if env.image is None:
        log(f"warning: {wname}: Environment Texture {env.name!r} has no image; no environment exported")
        return None
    if env.projection != "EQUIRECTANGULAR":
        log(f"warning: {wname}: Environment Texture projection {env.projection} is not equirectangular; "
            "no environment exported")
        return None
    if env.interpolation != "Linear":
        log(f"warning: {wname}: Environment Texture interpolation {env.interpolation}: photonmap "
            "interpolates bilinearly (as Linear)")
    tm, cm = env.texture_mapping, env.color_mapping
    if (tuple(tm.translation) != (0, 0, 0) or tuple(tm.rotation) != (0, 0, 0) or tuple(tm.scale) != (1, 1, 1)
            or tm.use_min or tm.use_max or (tm.mapping_x, tm.mapping_y, tm.mapping_z) != ("X", "Y", "Z")):
        log(f"warning: {wname}: Environment Texture's Texture Mapping panel is not the identity; ignored")
    if (cm.use_color_ramp or cm.brightness != 1.0 or cm.contrast != 1.0 or cm.saturation != 1.0
            or cm.blend_factor != 0.0):
        log(f"warning: {wname}: Environment Texture's Color Mapping panel is not the identity; ignored")
    rotation = 0.0
    vnode, vsock = _from(env.inputs["Vector"])
    if vnode is not None and vnode.type == "MAPPING":
        m = vnode
        rot_in = m.inputs["Rotation"]
        if rot_in.is_linked or m.inputs["Location"].is_linked or m.inputs["Scale"].is_linked:
            log(f"warning: {wname}: Mapping {m.name!r} has linked Location/Rotation/Scale; their unlinked values are used")
        rx, ry, rz = (float(a) for a in rot_in.default_value)
        if abs(rx) > 1e-6 or abs(ry) > 1e-6:
            log(f"warning: {wname}: Mapping {m.name!r} X/Y rotation ({math.degrees(rx):g}, {math.degrees(ry):g} deg) "
                "not representable; only the Z rotation is exported")
        if m.vector_type in ("POINT", "TEXTURE") and any(abs(x) > 1e-9 for x in m.inputs["Location"].default_value):
            log(f"warning: {wname}: Mapping {m.name!r} location ignored")
        sc_ = [float(x) for x in m.inputs["Scale"].default_value]
        if min(sc_) <= 0.0 or max(sc_) - min(sc_) > 1e-6 * max(abs(x) for x in sc_):
            log(f"warning: {wname}: Mapping {m.name!r} scale {tuple(sc_)} (not uniform and positive) ignored")
        # Cycles (probed): POINT / VECTOR / NORMAL turn the direction by +Z before the lookup
        # (the map by -Z); TEXTURE by -Z (the map by +Z).  photonmap's rotation turns the map.
        rotation = math.degrees(rz) if m.vector_type == "TEXTURE" else -math.degrees(rz)
        vnode, vsock = _from(m.inputs["Vector"])
        if vnode is None:
            log(f"warning: {wname}: Mapping {m.name!r} has an unlinked Vector (a constant, not the ray "
                "direction); no environment exported")
            return None
    if vnode is not None and not (vnode.type == "TEX_COORD" and vsock.name == "Generated"):
        log(f"warning: {wname}: Environment Texture vector from {vnode.bl_idname} "
            f"{'output ' + vsock.name if vsock else ''} (only Texture Coordinate > Generated, optionally "
            "through a Mapping, is representable); no environment exported")
        return None
    try:
        uri = _env_image(env.image, gltf_path, log)
    except (OSError, RuntimeError) as e:
        log(f"warning: {wname}: image {env.image.name!r} could not be written ({e}); no environment exported")
        return None
    rotation = (rotation + 180.0) % 360.0 - 180.0
    return {"uri": uri, "strength": strength, "rotation": float(f"{rotation:.7g}"), "visible": visible}


def _rewrite_gltf_json(path, edit):
    """Apply edit(doc) to a .gltf's JSON, or to a .glb's JSON chunk."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:4] == b"glTF":
        n0, t0 = struct.unpack_from("<II", data, 12)
        doc = json.loads(data[20:20 + n0].decode("utf-8"))
        edit(doc)
        js = json.dumps(doc, separators=(",", ":")).encode("utf-8")
        js += b" " * (-len(js) % 4)
        rest = data[20 + n0:]
        total = 12 + 8 + len(js) + len(rest)
        with open(path, "wb") as f:
            f.write(struct.pack("<III", 0x46546C67, 2, total) + struct.pack("<II", len(js), t0) + js + rest)
        return
    doc = json.loads(data.decode("utf-8"))
    edit(doc)
    with open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent="\t", separators=(",", ":"), ensure_ascii=False)


def write_environment(path, scene=None, log=print):
    """Write the scene's world (world_environment) into the exported file's
    scenes[0].extras.render.environment.  Returns what was written (None: nothing)."""
    env = world_environment(path, scene, log)
    if env is None:
        return None                        # the file stays as Blender's exporter wrote it
    written = []

    def edit(doc):
        sc = doc.setdefault("scenes", [{}])[doc.get("scene", 0)]
        render = sc.setdefault("extras", {}).setdefault("render", {})
        if "environment" in render:
            log("note: the scene's custom property render.environment is kept (world not exported)")
            return
        render["environment"] = env
        written.append(env)

    _rewrite_gltf_json(path, edit)
    if written:
        log(f"world -> extras.render.environment {json.dumps(written[0])}")
    return written[0] if written else None


def export(path, keep=False, log=print, environment=True):
    """Export the current scene to `path` with area lamps replaced and (environment=True)
    the world written as scenes[0].extras.render.environment.  With keep=True the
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
    if environment:
        write_environment(path, log=log)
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
