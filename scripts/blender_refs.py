#!/usr/bin/env python3
"""Build test scenes in Blender, export them with Blender's glTF exporter and render Cycles
references of the scenes as built (not re-imported).

    python3 scripts/blender_refs.py OUT_DIR [--spp N] [--seeds K] [--threads T] [--only NAME]
                                    [--time-limit S] [--verify] [--verify-env [--photonmap BIN]]
    blender -b --python scripts/blender_refs.py -- OUT_DIR [...]

Per scene NAME (blender-lamps, blender-area, blender-sky):
    OUT_DIR/NAME.gltf + NAME.bin   Blender glTF exporter (GLTF_SEPARATE, export_lights,
                                   export_cameras, export_extras, rest default);
                                   blender-area and blender-sky go through
                                   scripts/blender_export.py (AREA lamp -> one-sided mesh
                                   emitter; world -> scenes[0].extras.render.environment)
    OUT_DIR/blender-sky-env.exr    blender-sky's environment map (128 x 64 float32 RGB, ZIP):
                                   made by this script, the world's Environment Texture,
                                   referenced by the .gltf where it is
    OUT_DIR/NAME.cycles.exr        linear float32 RGB, ZIP, mean of K seeds of N spp each
    OUT_DIR/NAME.cycles.json       spp, seeds, Blender version, times, threads,
                                   relmse_ref_estimate (= relMSE(half1, half2) / 4), mean lum.
--time-limit S: one seed (1000 + S, independent of the references' seeds) rendered for S seconds of Cycles time limit instead,
    written as OUT_DIR/NAME.cycles-<S>s.exr (+ .json); meant for equal-time comparisons
    (use an OUT_DIR outside the repo).
--verify: small direct-lighting Cycles renders checking the lamp units: point / spot / sun
    against the closed form, and each AREA lamp shape against its blender_export.py mesh
    emitter (prints a JSON line per test; writes nothing but temp files).
--verify-env [--photonmap BIN]: the environment orientation.  (1) Cycles renders of single
    directions (5 x 5 px, 500 mm lens, centre pixel) of a world whose map's texels hold their
    own (u, v) (360 x 180, Linear interpolation), without and with Mapping nodes of every type,
    against photonmap's convention (direction (x, y, z) in glTF's frame = Blender (X, Z, -Y):
    u = 0.5 + atan2(z, x)/2pi, v = 0.5 - asin(y)/pi from the top row, after turning the
    direction by -rotation about +Y); reports which rotation sign matches each Mapping type.
    (2) end to end: a world-only scene (Mapping POINT, Z 30 deg) rendered by Cycles and, after
    blender_export.py, by photonmap (BIN, default target/release/photonmap; skipped if
    absent); relMSE of the two, and of photonmap with the rotation's sign flipped.

Cycles settings mirror /work/shared/tools/cycles_render.py: no denoising, no clamping, box
filter 0.01 px (~one pixel box), all bounce limits 64, blur_glossy 0, caustics on, light tree
off, adaptive sampling off, Standard view transform, black world (blender-sky: its
environment map, world importance sampling Automatic, MIS on), lamp radius 0, sun angle 0,
emitting materials front-facing only (Geometry.Backfacing mixes in a non-emitting diffuse
back face of the base colour; applied after export, so the glTF keeps a plain Principled).

blender-sky: open scene lit by the world alone: ground 8 x 8 m (albedo 0.5), three diffuse
boxes, camera 30 deg down; world = Background (strength SKY_STRENGTH) <- Environment Texture
(blender-sky-env.exr: blue sky brighter at the zenith, dark ground, a 3 x 3 texel warm sun at
~35 deg elevation) <- Mapping (POINT, Z rotation SKY_MAPPING_Z_DEG) <- Texture Coordinate
Generated; exported as {"uri": "blender-sky-env.exr", "strength": 1, "rotation": -30}.
"""
import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import time

import bpy
from mathutils import Euler, Matrix, Vector

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import blender_export  # noqa: E402

for _p in (os.environ.get("PHOTONMAP_SHARED_TOOLS", ""), os.path.join(HERE, "..", "..", "shared", "tools"),
           "/work/shared/tools"):
    if _p and os.path.exists(os.path.join(_p, "compare.py")):
        sys.path.insert(0, os.path.abspath(_p))
        break
import compare  # noqa: E402  (read_image / write_exr / relmse / luminance)

import numpy as np  # noqa: E402

W, H = 384, 216
MAX_BOUNCES = 64


# --------------------------------------------------------------------------------------
# scene building
def diffuse(name, rgb):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    p = m.node_tree.nodes.get("Principled BSDF")
    p.distribution = "GGX"
    p.inputs["Base Color"].default_value = (*rgb, 1.0)
    p.inputs["Metallic"].default_value = 0.0
    p.inputs["Roughness"].default_value = 1.0
    p.inputs["Specular IOR Level"].default_value = 0.0   # Lambertian
    return m


def mesh_object(name, verts, faces, mat, location=(0, 0, 0), rot_z_deg=0.0):
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.update()
    me.materials.append(mat)
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)
    ob.location = location
    ob.rotation_euler = (0.0, 0.0, math.radians(rot_z_deg))
    return ob


def box(name, size, mat, location, rot_z_deg=0.0):
    """Closed box, outward normals, bottom at location.z."""
    sx, sy, sz = size[0] / 2, size[1] / 2, size[2]
    v = [(-sx, -sy, 0), (sx, -sy, 0), (sx, sy, 0), (-sx, sy, 0),
         (-sx, -sy, sz), (sx, -sy, sz), (sx, sy, sz), (-sx, sy, sz)]
    f = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    return mesh_object(name, v, f, mat, location, rot_z_deg)


def aim(ob, direction):
    """Point the object's local -Z along `direction` (its local +Y up-ish)."""
    ob.rotation_mode = "QUATERNION"
    ob.rotation_quaternion = Vector(direction).normalized().to_track_quat("-Z", "Y")


def lamp(name, kind, energy, location, direction=None, color=(1, 1, 1), **kw):
    li = bpy.data.lights.new(name, kind)
    li.energy = energy
    li.color = color
    if kind != "AREA":
        li.shadow_soft_size = 0.0
    if kind == "SUN":
        li.angle = 0.0
    for k, v in kw.items():
        setattr(li, k, v)
    ob = bpy.data.objects.new(name, li)
    bpy.context.scene.collection.objects.link(ob)
    ob.location = location
    if direction is not None:
        aim(ob, direction)
    return ob


def camera(location, target, lens=35.0):
    cd = bpy.data.cameras.new("Camera")
    cd.lens = lens
    cd.sensor_width = 36.0
    cd.sensor_fit = "AUTO"
    cam = bpy.data.objects.new("Camera", cd)
    bpy.context.scene.collection.objects.link(cam)
    cam.location = location
    aim(cam, Vector(target) - Vector(location))
    bpy.context.scene.camera = cam
    return cam


def room():
    """Blender Z-up, metres.  Floor 8 x 8 m, back wall (y = 4) and left wall (x = -4), 3 m
    high; open ceiling, right side and front."""
    floor = diffuse("floor", (0.6, 0.6, 0.6))
    back = diffuse("back_wall", (0.75, 0.75, 0.72))
    side = diffuse("side_wall", (0.55, 0.65, 0.5))
    mesh_object("Floor", [(-4, -4, 0), (4, -4, 0), (4, 4, 0), (-4, 4, 0)], [(0, 1, 2, 3)], floor)
    mesh_object("BackWall", [(-4, 4, 0), (4, 4, 0), (4, 4, 3), (-4, 4, 3)], [(0, 1, 2, 3)], back)
    mesh_object("SideWall", [(-4, -4, 0), (-4, 4, 0), (-4, 4, 3), (-4, -4, 3)], [(0, 1, 2, 3)], side)
    box("BoxRed", (1.0, 1.0, 1.0), diffuse("box_red", (0.7, 0.3, 0.2)), (-1.5, 1.5, 0.0), 0.0)
    box("BoxBlue", (0.8, 0.8, 1.6), diffuse("box_blue", (0.2, 0.45, 0.7)), (1.3, 2.0, 0.0), 20.0)
    camera((1.2, -5.5, 1.7), (-0.3, 1.0, 0.7))


def scene_common():
    sc = bpy.context.scene
    sc["render"] = {"width": W, "height": H}     # -> glTF scenes[0].extras.render
    sc.render.resolution_x = W
    sc.render.resolution_y = H
    sc.render.resolution_percentage = 100
    sc.unit_settings.system = "METRIC"
    sc.unit_settings.scale_length = 1.0
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0, 0, 0, 1)
    bg.inputs["Strength"].default_value = 0.0
    sc.world = world


# point / spot / sun used by blender-lamps (also used by the unit check and the report)
LAMPS = {
    "Point": dict(kind="POINT", energy=60.0, location=(1.6, -0.6, 2.2), color=(1.0, 0.85, 0.7)),
    "Spot": dict(kind="SPOT", energy=200.0, location=(-1.4, 0.4, 3.2), direction=(-0.05, 0.25, -1.0),
                 spot_size=math.radians(50.0), spot_blend=0.0),
    "Sun": dict(kind="SUN", energy=2.0, location=(3.0, -3.0, 5.0), direction=(-0.5, 0.6, -1.0)),
}


def build_blender_lamps(out_dir=None):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene_common()
    room()
    for name, kw in LAMPS.items():
        lamp(name, **kw)


AREA = dict(kind="AREA", energy=40.0, location=(0.0, 0.5, 2.6), direction=(0.0, 0.0, -1.0),
            shape="RECTANGLE", size=0.4, size_y=0.2)


def build_blender_area(out_dir=None):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene_common()
    room()
    lamp("AreaLamp", **AREA)


# --- blender-sky: lit by an environment map only
SKY_MAP = "blender-sky-env.exr"
SKY_W, SKY_H = 128, 64
SKY_STRENGTH = 1.0
SKY_MAPPING_Z_DEG = 30.0          # Mapping node (POINT) Z rotation
SUN_TEXEL = (10, 19)              # (column, row from the top) of the 3 x 3 sun's centre texel
SUN_RGB = (900.0, 760.0, 520.0)   # sun texels' radiance, W/(m^2 sr)


def sky_map():
    """The blender-sky environment map: H x W x 3 float32, top row first (the zenith).
    Sky (elevation > 0): (0.30, 0.42, 0.70) + (0.15, 0.25, 0.55) sin(el), a little brighter
    towards the sun's azimuth; ground (el < 0): (0.12, 0.10, 0.08) fading to half at the nadir;
    a 3 x 3 texel sun of SUN_RGB centred on SUN_TEXEL."""
    v = (np.arange(SKY_H) + 0.5) / SKY_H
    u = (np.arange(SKY_W) + 0.5) / SKY_W
    el = (0.5 - v) * np.pi                        # elevation of each row
    phi = (0.5 - u) * 2 * np.pi                   # Blender azimuth of each column (map frame)
    sun_phi = (0.5 - (SUN_TEXEL[0] + 0.5) / SKY_W) * 2 * np.pi
    img = np.zeros((SKY_H, SKY_W, 3), np.float64)
    s = np.sin(el)[:, None, None]
    toward = (0.5 + 0.5 * np.cos(phi - sun_phi))[None, :, None]
    sky = (np.array([0.30, 0.42, 0.70]) + np.array([0.15, 0.25, 0.55]) * s) * (0.85 + 0.3 * toward)
    ground = np.array([0.12, 0.10, 0.08]) * (1.0 + 0.5 * s) * np.ones_like(toward)
    img[:] = np.where(s > 0, sky, ground)
    c, r = SUN_TEXEL
    img[r - 1:r + 2, c - 1:c + 2] = SUN_RGB
    return img.astype(np.float32)


def sun_direction_blender():
    """Blender world direction of the sun texel's centre, through the POINT Mapping."""
    c, r = SUN_TEXEL
    u, v = (c + 0.5) / SKY_W, (r + 0.5) / SKY_H
    el = (0.5 - v) * math.pi
    phi = (0.5 - u) * 2 * math.pi - math.radians(SKY_MAPPING_Z_DEG)   # POINT turns the lookup by +Z
    return (math.cos(el) * math.cos(phi), math.cos(el) * math.sin(phi), math.sin(el))


def env_world(image_path, strength, mapping=None, rot_z_deg=0.0, name="env"):
    """World: Background <- Environment Texture (Linear) [<- Mapping <- Texture Coordinate
    Generated]; world importance sampling automatic."""
    sc = bpy.context.scene
    world = bpy.data.worlds.new(name)
    world.use_nodes = True
    nt = world.node_tree
    bg = nt.nodes.get("Background")
    bg.inputs["Strength"].default_value = strength
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(os.path.abspath(image_path), check_existing=False)
    env.image.colorspace_settings.name = "Linear Rec.709"
    env.interpolation = "Linear"
    env.projection = "EQUIRECTANGULAR"
    nt.links.new(env.outputs["Color"], bg.inputs["Color"])
    if mapping:
        tc = nt.nodes.new("ShaderNodeTexCoord")
        mp = nt.nodes.new("ShaderNodeMapping")
        mp.vector_type = mapping
        mp.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(rot_z_deg))
        nt.links.new(tc.outputs["Generated"], mp.inputs["Vector"])
        nt.links.new(mp.outputs["Vector"], env.inputs["Vector"])
    world.cycles.sampling_method = "AUTOMATIC"     # world importance sampling (MIS)
    sc.world = world
    return world


def build_blender_sky(out_dir):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene_common()
    path = os.path.join(out_dir, SKY_MAP)
    compare.write_exr(path, sky_map())
    env_world(path, SKY_STRENGTH, "POINT", SKY_MAPPING_Z_DEG, name="sky")
    ground = diffuse("ground", (0.5, 0.5, 0.5))
    mesh_object("Ground", [(-4, -4, 0), (4, -4, 0), (4, 4, 0), (-4, 4, 0)], [(0, 1, 2, 3)], ground)
    box("BoxRed", (1.0, 1.0, 1.0), diffuse("box_red", (0.7, 0.25, 0.2)), (-1.5, 0.6, 0.0), 0.0)
    box("BoxGreen", (0.8, 0.8, 1.6), diffuse("box_green", (0.3, 0.6, 0.25)), (1.4, 1.3, 0.0), 20.0)
    box("BoxBlue", (1.2, 0.7, 0.6), diffuse("box_blue", (0.2, 0.35, 0.7)), (0.1, -1.5, 0.0), -15.0)
    # 30 deg down: from (0, -9, 5.2) towards the origin (atan(5.2 / 9) = 30.0 deg)
    camera((0.0, -9.0, 5.2), (0.0, 0.0, 0.0), lens=30.0)


# name -> (builder(out_dir), through blender_export.py, keeps its world for Cycles)
SCENES = {"blender-lamps": (build_blender_lamps, False, False), "blender-area": (build_blender_area, True, False),
          "blender-sky": (build_blender_sky, True, True)}
# default spp per seed (2 seeds): noise floor ~3e-5 (lamps) / ~1e-5 (area) / ~1e-6 (sky),
# ~7 / ~4 / ~18 min on 2 cores
DEFAULT_SPP = {"blender-lamps": 4096, "blender-area": 2048, "blender-sky": 16384}


# --------------------------------------------------------------------------------------
# Cycles settings (mirror of /work/shared/tools/cycles_render.py)
def cycles_settings(spp, seed, threads, time_limit=0.0, max_bounces=MAX_BOUNCES, keep_world=False):
    sc = bpy.context.scene
    sc.render.engine = "CYCLES"
    cy = sc.cycles
    cy.device = "CPU"
    cy.samples = spp
    cy.time_limit = time_limit
    cy.use_adaptive_sampling = False
    cy.use_denoising = False
    cy.seed = seed
    cy.max_bounces = max_bounces
    cy.diffuse_bounces = max_bounces
    cy.glossy_bounces = max_bounces
    cy.transmission_bounces = max_bounces
    cy.transparent_max_bounces = max_bounces
    cy.volume_bounces = max_bounces
    cy.sample_clamp_direct = 0.0
    cy.sample_clamp_indirect = 0.0
    cy.blur_glossy = 0.0
    cy.caustics_reflective = True
    cy.caustics_refractive = True
    cy.filter_width = 0.01
    cy.pixel_filter_type = "BOX"
    if hasattr(cy, "use_light_tree"):
        cy.use_light_tree = False
    sc.render.threads_mode = "FIXED"
    sc.render.threads = threads
    sc.render.film_transparent = False
    sc.view_settings.view_transform = "Standard"
    sc.view_settings.look = "None"
    sc.view_settings.exposure = 0.0
    sc.view_settings.gamma = 1.0
    if sc.world is None:
        sc.world = bpy.data.worlds.new("black")
    if not keep_world:
        sc.world.use_nodes = True
        bg = sc.world.node_tree.nodes.get("Background")
        if bg is not None:
            bg.inputs["Color"].default_value = (0, 0, 0, 1)
            bg.inputs["Strength"].default_value = 0.0
    s = sc.render.image_settings
    s.file_format = "OPEN_EXR"
    s.color_mode = "RGB"
    s.color_depth = "32"
    s.exr_codec = "ZIP"
    for o in sc.objects:
        if o.type == "LIGHT" and o.data.type != "AREA":
            o.data.shadow_soft_size = 0.0
            if o.data.type == "SUN":
                o.data.angle = 0.0


def front_facing_emitters():
    """As cycles_render.py: emitting Principled materials get a non-emitting diffuse back
    face (base colour) through Geometry.Backfacing, since Cycles emits from both sides."""
    for m in bpy.data.materials:
        if not m.use_nodes:
            continue
        nt = m.node_tree
        p = nt.nodes.get("Principled BSDF")
        out = next((n for n in nt.nodes if n.type == "OUTPUT_MATERIAL"), None)
        if p is None or out is None or p.inputs["Emission Strength"].default_value <= 0.0:
            continue
        if any(n.type == "NEW_GEOMETRY" for n in nt.nodes):
            continue
        geo = nt.nodes.new("ShaderNodeNewGeometry")
        back = nt.nodes.new("ShaderNodeBsdfDiffuse")
        back.inputs["Color"].default_value = p.inputs["Base Color"].default_value
        mix = nt.nodes.new("ShaderNodeMixShader")
        nt.links.new(geo.outputs["Backfacing"], mix.inputs[0])
        nt.links.new(p.outputs[0], mix.inputs[1])
        nt.links.new(back.outputs[0], mix.inputs[2])
        nt.links.new(mix.outputs[0], out.inputs["Surface"])


def render_to(path):
    sc = bpy.context.scene
    sc.render.filepath = os.path.abspath(path)
    t = time.time()
    bpy.ops.render.render(write_still=True)
    return time.time() - t


def lum(img):
    return float(np.mean(compare.luminance(img)))


# --------------------------------------------------------------------------------------
def make_scene(name, out_dir):
    build, area, _ = SCENES[name]
    build(out_dir)
    gltf = os.path.join(out_dir, name + ".gltf")
    if area:
        blender_export.export(gltf, keep=True)      # scene keeps the emitter (as exported)
    else:
        blender_export.gltf_export(gltf)
    front_facing_emitters()
    return gltf


def run_scene(name, a):
    t0 = time.time()
    a = argparse.Namespace(**vars(a))
    a.spp = a.spp or DEFAULT_SPP[name]
    gltf = make_scene(name, a.out_dir)
    print(f"[{name}] exported {gltf} ({time.time() - t0:.1f} s)", flush=True)
    tmp = tempfile.mkdtemp(prefix="blender_refs_")
    try:
        if a.time_limit > 0:
            # a seed not used by the references (seeds 1..K), so the errors are independent
            seed = 1000 + int(a.time_limit)
            cycles_settings(1 << 16, seed, a.threads, time_limit=a.time_limit, keep_world=SCENES[name][2])
            p = os.path.join(tmp, "tl.exr")
            dt = render_to(p)
            img = compare.read_image(p)
            tag = f"{a.time_limit:g}s"
            out = os.path.join(a.out_dir, f"{name}.cycles-{tag}.exr")
            compare.write_exr(out, img)
            info = {"scene": name + ".gltf", "time_limit_s": a.time_limit, "seed": seed, "render_seconds": dt,
                    "threads": a.threads, "blender": bpy.app.version_string, "mean_lum": lum(img)}
            json.dump(info, open(out[:-4] + ".json", "w"), indent=1)
            print(f"[{name}] time limit {a.time_limit:g} s: wall {dt:.1f} s -> {out}", flush=True)
            return info
        imgs, secs = [], []
        for k in range(1, a.seeds + 1):
            cycles_settings(a.spp, k, a.threads, keep_world=SCENES[name][2])
            p = os.path.join(tmp, f"seed{k}.exr")
            dt = render_to(p)
            imgs.append(compare.read_image(p).astype(np.float64))
            secs.append(round(dt, 2))
            print(f"[{name}] seed {k}/{a.seeds}: {a.spp} spp in {dt:.1f} s ({a.threads} threads)", flush=True)
        mean = np.mean(imgs, axis=0)
        info = {"scene": name + ".gltf", "renderer": "Blender Cycles (CPU), scene as built in Blender",
                "blender": bpy.app.version_string, "spp_per_seed": a.spp, "seeds": list(range(1, a.seeds + 1)),
                "spp_total": a.spp * a.seeds, "render_seconds_per_seed": secs,
                "render_seconds_total": round(sum(secs), 2), "threads": a.threads,
                "resolution": [W, H], "max_bounces": MAX_BOUNCES, "filter": "BOX 0.01 px",
                "settings": "as /work/shared/tools/cycles_render.py (no denoise/clamp, light tree off, "
                            "Standard view, black world, lamp radius 0, sun angle 0, front-facing emitters)"}
        if SCENES[name][2]:
            info["settings"] = info["settings"].replace("black world", "world = the scene's environment map "
                                                        "(importance sampling Automatic, MIS)")
            w = bpy.context.scene.world
            info["world"] = {"map": SKY_MAP, "map_size": [SKY_W, SKY_H], "strength": SKY_STRENGTH,
                             "mapping": "POINT", "mapping_z_deg": SKY_MAPPING_Z_DEG,
                             "interpolation": "Linear", "sampling_method": w.cycles.sampling_method,
                             "sun_texel_col_row_top": list(SUN_TEXEL), "sun_texels": "3 x 3",
                             "sun_rgb": list(SUN_RGB),
                             "sun_direction_blender": [round(c, 5) for c in sun_direction_blender()],
                             "exported_environment": json.load(open(os.path.join(a.out_dir, name + ".gltf")))
                             ["scenes"][0]["extras"]["render"].get("environment")}
        if a.seeds >= 2:
            h = a.seeds // 2
            h1, h2 = np.mean(imgs[:h], axis=0), np.mean(imgs[h:2 * h], axis=0)
            r = compare.relmse(h1, h2)
            info["relmse_half1_vs_half2"] = r
            info["relmse_ref_estimate"] = r / 4.0
        info["mean_rgb"] = [float(x) for x in mean.reshape(-1, 3).mean(axis=0)]
        info["mean_lum"] = lum(mean)
        out = os.path.join(a.out_dir, name + ".cycles.exr")
        compare.write_exr(out, mean.astype(np.float32))
        json.dump(info, open(os.path.join(a.out_dir, name + ".cycles.json"), "w"), indent=1)
        print(f"[{name}] -> {out}  mean lum {info['mean_lum']:.4f}  noise floor "
              f"{info.get('relmse_ref_estimate', float('nan')):.3g}  total {time.time() - t0:.1f} s", flush=True)
        return info
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# --------------------------------------------------------------------------------------
# unit checks (--verify)
def _check_scene(res=64, ortho=4.0, albedo=0.5):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.resolution_x = sc.render.resolution_y = res
    sc.render.resolution_percentage = 100
    mesh_object("Floor", [(-20, -20, 0), (20, -20, 0), (20, 20, 0), (-20, 20, 0)], [(0, 1, 2, 3)],
                diffuse("floor", (albedo,) * 3))
    cd = bpy.data.cameras.new("Cam")
    cd.type = "ORTHO"
    cd.ortho_scale = ortho
    cam = bpy.data.objects.new("Cam", cd)
    sc.collection.objects.link(cam)
    cam.location = (0, 0, 0.5)      # below every lamp, looking straight down
    sc.camera = cam
    return sc


def _rect_irradiance(L, sx, sy, h, px=0.0, py=0.0, n=300):
    """Irradiance at floor point (px, py) from a sx x sy emitter of radiance L centred above
    the origin at height h, facing down."""
    xs = (np.arange(n) + 0.5) / n * sx - sx / 2 - px
    ys = (np.arange(n) + 0.5) / n * sy - sy / 2 - py
    X, Y = np.meshgrid(xs, ys)
    r2 = X * X + Y * Y + h * h
    return float(L * np.sum(h * h / r2 ** 2) * (sx / n) * (sy / n))


def _block_mean(f, half, m=8):
    """Mean of f(x, y) over the square [-half, half]^2 (the centre pixels' footprint)."""
    u = (np.arange(m) + 0.5) / m * 2 * half - half
    return float(np.mean([f(x, y) for x in u for y in u]))


def verify(a):
    res, ortho, albedo, spp = 64, 4.0, 0.5, a.verify_spp
    results = []
    tmp = tempfile.mkdtemp(prefix="blender_verify_")

    def centre(img, k=2):
        c = res // 2
        return img[c - k:c + k, c - k:c + k].reshape(-1, 3).mean(axis=0)

    def rend(tag):
        cycles_settings(spp, 1, a.threads, max_bounces=0)
        p = os.path.join(tmp, tag + ".exr")
        dt = render_to(p)
        return compare.read_image(p).astype(np.float64), dt

    # punctual lamps: pixel radiance below the lamp = albedo/pi * E (E at a pixel of 1/16 m)
    h = 2.0
    for kind, energy, extra in (("POINT", 60.0, {}), ("SPOT", 200.0, {"spot_size": math.radians(50), "spot_blend": 0.0}),
                                ("SUN", 2.0, {})):
        _check_scene(res, ortho, albedo)
        d = (0.0, 0.0, -1.0) if kind != "SUN" else (0.0, math.sin(math.radians(30)), -math.cos(math.radians(30)))
        lamp("L", kind, energy, (0, 0, h), d, **extra)
        img, dt = rend(kind)
        # closed form averaged over the 2 x 2 centre pixels (1/16 m each): I cos / d^2, S cos
        if kind != "SUN":
            E = _block_mean(lambda x, y: energy / (4 * math.pi) * h / (x * x + y * y + h * h) ** 1.5, ortho / res)
        else:
            E = energy * math.cos(math.radians(30))
        got = float(centre(img, 1)[1])
        want = albedo / math.pi * E
        results.append({"test": kind, "P": energy, "cycles_centre": got, "closed_form": want, "ratio": got / want,
                        "render_s": round(dt, 1)})
        print(json.dumps(results[-1]), flush=True)
    # area lamps vs blender_export.py emitters
    cases = [("RECTANGLE", dict(size=0.4, size_y=0.2), (1, 1, 1), (0, 0, 0)),
             ("SQUARE", dict(size=0.3), (1, 1, 1), (0, 0, 0)),
             ("RECTANGLE-scaled-tilted", dict(shape="RECTANGLE", size=0.4, size_y=0.2), (1.5, 0.5, 1), (20, 0, 30)),
             ("DISK", dict(size=0.4), (1, 1, 1), (0, 0, 0)),
             ("ELLIPSE", dict(size=0.5, size_y=0.2), (1, 1, 1), (0, 0, 0))]
    for tag, shp, scale, rot in cases:
        out = {}
        for variant in ("lamp", "emitter"):
            _check_scene(res, ortho, albedo)
            kw = dict(shape=tag.split("-")[0])
            kw.update(shp)
            ob = lamp("Area", "AREA", 40.0, (0, 0, 1.0), None, color=(1.0, 0.8, 0.6), **kw)
            ob.scale = scale
            ob.rotation_euler = [math.radians(r) for r in rot]
            bpy.context.view_layer.update()
            if variant == "emitter":
                rec = blender_export.replace_area_lamps(log=lambda *x: None)
                rad = rec["made"][0][0]["area_lamp"].to_dict()
                front_facing_emitters()
            img, dt = rend(f"{tag}-{variant}")
            out[variant] = img
        r = compare.relmse(out["emitter"], out["lamp"])
        ratio = lum(out["emitter"]) / lum(out["lamp"])
        rec_ = {"test": "AREA " + tag, "scale": scale, "rot_deg": rot, "emitter_radiance": rad["radiance"],
                "area_m2": rad["area_m2"], "relmse_emitter_vs_lamp": r, "lum_ratio_emitter_over_lamp": ratio,
                "mean_lum_lamp": lum(out["lamp"])}
        if tag in ("RECTANGLE", "SQUARE") and scale == (1, 1, 1):
            sx = shp["size"]
            sy = shp.get("size_y", sx)
            E = _block_mean(lambda x, y: _rect_irradiance(rad["radiance"], sx, sy, 1.0, x, y), ortho / res)
            rec_["centre_lamp_G"] = float(centre(out["lamp"], 1)[1])
            rec_["centre_closed_form_G"] = albedo / math.pi * E * 0.8
        results.append(rec_)
        print(json.dumps(rec_), flush=True)
    shutil.rmtree(tmp, ignore_errors=True)
    return results


# --------------------------------------------------------------------------------------
# environment orientation checks (--verify-env)
PROBE_DIRS = [(1, 0, 0), (0, 1, 0), (0, -1, 0), (1, 1, 0.5), (0.3, -0.8, 0.6), (-0.6, 0.2, -0.7),
              (0.001, 0.299, -0.274), (-0.891, -0.455, -0.992), (0.06, 1.34, -0.492), (-0.62, 0.49, 0.357),
              (0.105, -0.93, -0.029), (-0.2, -0.3, 0.9), (0.7, -0.1, -0.2),
              (0.0, 0.0, 1.0), (0.0, 0.0, -1.0)]   # the poles: reported, not scored


def env_uv(d_blender, rotation_deg):
    """photonmap's lookup for a Blender world direction: glTF (x, y, z) = (X, Z, -Y), turned by
    -rotation about +Y, u = 0.5 + atan2(z, x)/2pi, v = 0.5 - asin(y)/pi (from the top row)."""
    X, Y, Z = d_blender
    x, y, z = X, Z, -Y
    n = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / n, y / n, z / n
    a = math.radians(-rotation_deg)
    x, z = x * math.cos(a) + z * math.sin(a), -x * math.sin(a) + z * math.cos(a)
    return (0.5 + math.atan2(z, x) / (2 * math.pi)) % 1.0, 0.5 - math.asin(max(-1.0, min(1.0, y))) / math.pi


def _env_probe_world(path, mapping, rot_z_deg):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    env_world(path, 1.0, mapping, rot_z_deg, name="probe")
    sc.view_settings.view_transform = "Standard"
    return sc


def verify_env(a):
    tmp = tempfile.mkdtemp(prefix="blender_verify_env_")
    results = []
    MW, MH = 360, 180
    uvmap = np.zeros((MH, MW, 3), np.float32)        # texel (i, j from the top) holds its (u, v)
    uvmap[..., 0] = ((np.arange(MW) + 0.5) / MW)[None, :]
    uvmap[..., 1] = ((np.arange(MH) + 0.5) / MH)[:, None]
    uvmap[..., 2] = 1.0
    uv_path = os.path.join(tmp, "uv.exr")
    compare.write_exr(uv_path, uvmap)
    # (1) single directions, centre pixel of a 5 x 5 px, 500 mm render (Linear interpolation
    # reproduces the (u, v) ramp exactly between texel centres)
    for mapping, rz in ((None, 0.0), ("POINT", 30.0), ("TEXTURE", 30.0), ("VECTOR", 30.0), ("NORMAL", 30.0),
                        ("POINT", -75.0)):
        sc = _env_probe_world(uv_path, mapping, rz)
        cycles_settings(1, 1, a.threads, max_bounces=0, keep_world=True)
        sc.render.resolution_x = sc.render.resolution_y = 5
        cd = bpy.data.cameras.new("probe")
        cd.lens = 500.0
        cam = bpy.data.objects.new("probe", cd)
        sc.collection.objects.link(cam)
        sc.camera = cam
        cands = (0.0,) if mapping is None else (rz, -rz)
        err = {c: [] for c in cands}
        rows = []
        for d in PROBE_DIRS:
            aim(cam, d)
            p = os.path.join(tmp, "px.exr")
            render_to(p)
            got = compare.read_image(p)[2, 2]
            row = {"dir_blender": list(d), "cycles_uv": [round(float(got[0]), 5), round(float(got[1]), 5)]}
            for c in cands:
                u, v = env_uv(d, c)
                if min(u, 1 - u) * MW < 1.0 or min(v, 1 - v) * MH < 1.0:
                    continue      # the seam / poles: the ramp wraps, Linear interpolation blends it
                du = ((got[0] - u + 0.5) % 1.0 - 0.5) * MW
                dv = (got[1] - v) * MH
                err[c].append(max(abs(du), abs(dv)))
                row[f"ours_rotation_{c:+g}"] = [round(u, 5), round(v, 5)]
            rows.append(row)
        r = {"test": "env direction", "mapping": mapping or "none", "mapping_z_deg": rz,
             "max_err_texels_by_our_rotation": {f"{c:+g}": round(max(e), 4) for c, e in err.items()},
             "directions": len(rows), "rows": rows}
        best = min(err, key=lambda c: max(err[c]))
        r["matching_rotation"] = best
        results.append(r)
        r["poles_cycles_uv"] = {("zenith" if row["dir_blender"][2] > 0 else "nadir"): row["cycles_uv"]
                                for row in rows if row["dir_blender"][:2] == [0.0, 0.0]}
        print(json.dumps({k: v for k, v in r.items() if k != "rows"}), flush=True)
    # (2) end to end: Cycles vs photonmap on the exported file (world only, two cameras)
    pm = a.photonmap or os.path.join(HERE, "..", "target", "release", "photonmap")
    EW, EH = 64, 32
    u = (np.arange(EW) + 0.5) / EW
    v = (np.arange(EH) + 0.5) / EH
    phi, el = (u - 0.5) * 2 * np.pi, (0.5 - v) * np.pi
    smooth = np.zeros((EH, EW, 3), np.float32)
    smooth[..., 0] = (0.5 + 0.4 * np.cos(phi))[None, :]
    smooth[..., 1] = (0.5 + 0.4 * np.sin(phi))[None, :] * (0.6 + 0.4 * np.cos(el))[:, None]
    smooth[..., 2] = (0.5 + 0.4 * np.sin(el))[:, None]
    gltf = os.path.join(tmp, "e2e.gltf")
    compare.write_exr(os.path.join(tmp, "e2e-env.exr"), smooth)
    cams = {"CamH": ((1.0, 0.6, 0.25), 18.0), "CamUp": ((-0.5, -0.3, 1.2), 18.0)}
    sc = _env_probe_world(os.path.join(tmp, "e2e-env.exr"), "POINT", 30.0)
    cycles_settings(64, 1, a.threads, max_bounces=0, keep_world=True)
    sc.cycles.filter_width = 1.0           # a one-pixel box, as photonmap's pixel
    sc.render.resolution_x, sc.render.resolution_y = 96, 54
    sc["render"] = {"width": 96, "height": 54}
    mesh_object("Speck", [(0, 0, -100), (0.01, 0, -100), (0, 0.01, -100)], [(0, 1, 2)], diffuse("speck", (0.5,) * 3))
    for name, (d, lens) in cams.items():
        cd = bpy.data.cameras.new(name)
        cd.lens = lens
        cd.sensor_width = 36.0
        ob = bpy.data.objects.new(name, cd)
        sc.collection.objects.link(ob)
        aim(ob, d)
    blender_export.export(gltf, log=lambda *x: None)
    doc = json.load(open(gltf))
    exported = doc["scenes"][0]["extras"]["render"]["environment"]
    flipped = dict(exported, rotation=-exported["rotation"])
    doc["scenes"][0]["extras"]["render"]["environment"] = flipped
    json.dump(doc, open(os.path.join(tmp, "e2e-flipped.gltf"), "w"))
    for name in cams:
        sc.camera = bpy.data.objects[name]
        ref_p = os.path.join(tmp, f"cy_{name}.exr")
        render_to(ref_p)
        ref = compare.read_image(ref_p).astype(np.float64)
        r = {"test": "env end to end", "camera": name, "direction_blender": cams[name][0],
             "exported_environment": exported}
        if os.path.exists(pm):
            import subprocess
            for tag, g in (("as_exported", gltf), ("rotation_sign_flipped", os.path.join(tmp, "e2e-flipped.gltf"))):
                out = os.path.join(tmp, f"pm_{name}_{tag}.exr")
                subprocess.run([pm, "render", g, "-o", out, "--camera", name, "--spp", "64", "--threads",
                                str(a.threads), "-q", "--aov", "none"], check=True)
                img = compare.read_image(out).astype(np.float64)
                r[f"relmse_{tag}"] = compare.relmse(img, ref)
                r[f"lum_ratio_{tag}"] = lum(img) / lum(ref)
        else:
            r["photonmap"] = f"not found: {pm}"
        results.append(r)
        print(json.dumps(r), flush=True)
    shutil.rmtree(tmp, ignore_errors=True)
    return results


def main(argv):
    ap = argparse.ArgumentParser()
    ap.add_argument("out_dir")
    ap.add_argument("--spp", type=int, default=None, help="per seed (default: DEFAULT_SPP per scene)")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--only", default=None, choices=list(SCENES))
    ap.add_argument("--time-limit", type=float, default=0.0)
    ap.add_argument("--verify", action="store_true")
    ap.add_argument("--verify-spp", type=int, default=1024)
    ap.add_argument("--verify-env", action="store_true")
    ap.add_argument("--photonmap", default=None, help="photonmap binary for --verify-env")
    a = ap.parse_args(argv)
    os.makedirs(a.out_dir, exist_ok=True)
    if a.verify:
        verify(a)
        return
    if a.verify_env:
        verify_env(a)
        return
    t0 = time.time()
    for name in SCENES:
        if a.only and name != a.only:
            continue
        run_scene(name, a)
    print(f"total {time.time() - t0:.1f} s", flush=True)


if __name__ == "__main__":
    main(sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:])
