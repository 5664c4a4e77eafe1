#!/usr/bin/env python3
"""The robustness measurements of the README, on variants of the shared scenes:

* cornell-spheres moved 1.4 km and 15 km from the world origin (a parent node's
  translation, camera included): relMSE against the scene at the origin, default settings;
* cornell-spheres with a spot light in front of the box's open side pointing up, so its
  cone misses the scene: the emission stages' times and each light's coverage;
* cornell-fog at albedo 0.99 (same sigma_t): peak memory (max RSS) and volume photons kept.

Usage: scripts/robustness.py [--bin PATH] [--out DIR] (a release build; numpy and OpenEXR,
as ../shared/tools/compare.py needs; GNU time for the peak memory).
"""
import argparse, copy, json, os, subprocess, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REFS = os.path.join(ROOT, "..", "shared", "refs")
COMPARE = os.path.join(ROOT, "..", "shared", "tools", "compare.py")


def scene(name):
    with open(os.path.join(REFS, "scenes", name + ".gltf")) as f:
        return json.load(f)


def write(g, path):
    with open(path, "w") as f:
        json.dump(g, f)
    return path


def translated(offset, out):
    g = scene("cornell-spheres")
    roots = g["scenes"][0]["nodes"]
    g["nodes"].append({"name": "far", "translation": offset, "children": roots})
    g["scenes"][0]["nodes"] = [len(g["nodes"]) - 1]
    return write(g, os.path.join(out, "spheres-far-%d.gltf" % int(offset[0])))


def spot_up(out):
    g = scene("cornell-spheres")
    ext = g.setdefault("extensions", {}).setdefault("KHR_lights_punctual", {"lights": []})
    ext["lights"].append({"type": "spot", "color": [1, 1, 1], "intensity": 50.0,
                          "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.5}})
    if "KHR_lights_punctual" not in g.setdefault("extensionsUsed", []):
        g["extensionsUsed"].append("KHR_lights_punctual")
    # In front of the open side (z < 0), its -Z axis turned to +Y: pointing up.
    g["nodes"].append({"name": "spot-up", "translation": [0.278, 0.2, -0.3],
                       "rotation": [0.7071068, 0.0, 0.0, 0.7071068],
                       "extensions": {"KHR_lights_punctual": {"light": len(ext["lights"]) - 1}}})
    g["scenes"][0]["nodes"].append(len(g["nodes"]) - 1)
    return write(g, os.path.join(out, "spheres-spot-up.gltf"))


def fog_albedo(albedo, out):
    g = scene("cornell-fog")
    m = g["scenes"][0]["extras"]["medium"]
    t = [a + s for a, s in zip(m["sigma_a"], m["sigma_s"])]
    m["sigma_s"] = [albedo * x for x in t]
    m["sigma_a"] = [(1 - albedo) * x for x in t]
    return write(g, os.path.join(out, "fog-albedo-%g.gltf" % albedo))


def render(binary, path, out, extra=()):
    exr = os.path.join(out, os.path.basename(path) + ".exr")
    report = exr + ".json"
    cmd = ["/usr/bin/time", "-f", "%M", binary, "render", path, "-o", exr, "--report", report, "--quiet", *extra]
    p = subprocess.run(cmd, capture_output=True, text=True, check=True)
    rss_kb = int(p.stderr.strip().splitlines()[-1])
    with open(report) as f:
        return exr, json.load(f), rss_kb


def compare(a, b):
    p = subprocess.run([sys.executable, COMPARE, a, b, "--json"], capture_output=True, text=True, check=True)
    return json.loads(p.stdout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "photonmap"))
    ap.add_argument("--out", default="/tmp/photonmap-robustness")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    origin, _, _ = render(a.bin, os.path.join(REFS, "scenes", "cornell-spheres.gltf"), a.out)
    for offset in ([1000.0, 200.0, 980.0], [10600.0, 300.0, 10600.0]):
        exr, rep, _ = render(a.bin, translated(offset, a.out), a.out)
        km = sum(x * x for x in offset) ** 0.5 / 1000
        c = compare(exr, origin)
        print("%.1f km: relMSE %.3g against the scene at the origin, luminance ratio %.4f"
              % (km, c["relmse"], c["lum_ratio"]))
    _, rep, _ = render(a.bin, spot_up(a.out), a.out)
    stages = {k: v["seconds"] for k, v in rep["stages"].items()}
    print("spot up: emit global %.3f s, emit caustic %.3f s, coverage %s"
          % (stages.get("emit_photons<Global>", 0), stages.get("emit_photons<Caustic>", 0),
             rep["stats"].get("light_coverage")))
    _, rep, rss = render(a.bin, fog_albedo(0.99, a.out), a.out)
    print("fog albedo 0.99: peak RSS %.0f MB, volume map %s, keep probability %s, total %.1f s"
          % (rss / 1024, rep["maps"].get("volume"),
             rep["stats"].get("volume_keep_probability"), rep["total_seconds"]))


if __name__ == "__main__":
    main()
