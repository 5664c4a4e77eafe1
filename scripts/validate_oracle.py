#!/usr/bin/env python3
"""Validates the path-tracing oracle (`photonmap render --method path`) against the shared
references: for each scene, two independent renders (seeds 1 and 2) at the reference's
256x256, then

* the mean luminance of their average against the reference's;
* the relMSE of 8x8-block means against what noise alone explains (our noise from the two
  halves, (a - b)^2 / 4 per block; the reference's from the spread of its seed images):
  a ratio near 1 means no structured bias;
* the pixel relMSE against our own noise plus the reference's floor.

Usage: scripts/validate_oracle.py [--spp-diffuse N] [--spp-spheres N] [--spp-fog N]
(needs numpy and OpenEXR, as ../shared/tools/compare.py does, and a release build).
"""
import argparse, glob, json, os, subprocess, sys, time

import numpy as np
import OpenEXR, Imath

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REFS = os.path.join(ROOT, "..", "shared", "refs")
BIN = os.path.join(ROOT, "target", "release", "photonmap")
W = np.array([0.2126, 0.7152, 0.0722])


def read(path):
    f = OpenEXR.InputFile(path)
    dw = f.header()["dataWindow"]
    w, h = dw.max.x - dw.min.x + 1, dw.max.y - dw.min.y + 1
    ch = [np.frombuffer(f.channel(c, Imath.PixelType(Imath.PixelType.FLOAT)), np.float32).reshape(h, w) for c in "RGB"]
    return np.stack(ch, -1).astype(np.float64)


def blocks(x, b):
    h, w = x.shape[:2]
    return x.reshape(h // b, b, w // b, b, -1).mean((1, 3))


def validate(name, spp, out):
    halves, seconds = [], []
    for seed in (1, 2):
        exr = os.path.join(out, f"{name}.path.seed{seed}.exr")
        rep = os.path.join(out, f"{name}.path.seed{seed}.json")
        subprocess.run([BIN, "render", os.path.join(REFS, "scenes", f"{name}.gltf"), "--method", "path",
                        # The references were rendered at depth 64 (../shared/refs/README.md).
                        "--max-depth", "64", "--spp", str(spp // 2), "--seed", str(seed), "-o", exr, "--report", rep, "--quiet"], check=True)
        halves.append(read(exr))
        seconds.append(json.load(open(rep))["stages"]["render_path_traced"]["seconds"])
    a, b = halves
    m = (a + b) / 2
    ref = read(os.path.join(REFS, f"{name}.exr"))
    seeds = [read(p) for p in sorted(glob.glob(os.path.join(REFS, "seeds", f"{name}.seed*.exr")))]
    floor = json.load(open(os.path.join(REFS, f"{name}.json"))).get("relmse_ref_estimate", float("nan"))
    lum = lambda x: float((x * W).sum(-1).mean())
    k = len(seeds)
    A, B, R = blocks(a, 8), blocks(b, 8), blocks(ref, 8)
    S = np.stack([blocks(s, 8) for s in seeds])
    wgt = 1 / (R ** 2 + 0.01)
    err = (((A + B) / 2 - R) ** 2 * wgt).mean()
    noise = (((A - B) ** 2 / 4 + S.var(0, ddof=1) / k) * wgt).mean()
    pw = 1 / (ref ** 2 + 0.01)
    relmse = float((((m - ref) ** 2) * pw).mean())
    own = float(((((a - b) ** 2) / 4) * pw).mean())
    total = sum(seconds)
    return {
        "scene": name, "spp": spp, "seconds": round(total, 1), "spp_per_second": round(spp / total, 2),
        "luminance_ratio": round(lum(m) / lum(ref), 5),
        "luminance_ratio_halves": [round(lum(a) / lum(ref), 5), round(lum(b) / lum(ref), 5)],
        "block_relmse": err, "block_noise": noise, "block_ratio": round(err / noise, 3),
        "relmse": relmse, "own_noise": own, "reference_floor": floor,
    }


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--spp-diffuse", type=int, default=1024)
    p.add_argument("--spp-spheres", type=int, default=2048)
    p.add_argument("--spp-fog", type=int, default=1024)
    p.add_argument("--out", default=os.path.join(ROOT, "target", "oracle-validation"))
    args = p.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = [validate("cornell-diffuse", args.spp_diffuse, args.out),
            validate("cornell-spheres", args.spp_spheres, args.out),
            validate("cornell-fog", args.spp_fog, args.out)]
    print("| scene | spp | time | spp/s | luminance ratio | 8x8-block relMSE / noise | relMSE | own noise + floor |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scene']} | {r['spp']} | {r['seconds']} s | {r['spp_per_second']} | {r['luminance_ratio']:.4f} "
              f"| {r['block_ratio']:.2f} | {r['relmse']:.2e} | {r['own_noise'] + r['reference_floor']:.2e} |")
    json.dump(rows, open(os.path.join(args.out, "validation.json"), "w"), indent=1)


if __name__ == "__main__":
    sys.exit(main())
