#!/usr/bin/env bash
# Image-equality check across a refactor (issue 31: "Behaviour is unchanged: a script
# renders the three shared scenes and every shipped scene at small fixed settings (no
# `--time-budget`, whose plan depends on timing) and a fixed seed, and compares the
# images' hashes before and after").
#
# Usage: scripts/image_hashes.sh PHOTONMAP_BINARY OUT_DIR
#
# Renders, with the given binary, at small fixed settings, a fixed seed and a fixed
# thread count:
#   * shared-NAME    the shared scenes ../shared/refs/scenes/*.gltf (photon mapping);
#   * scene-NAME     every scene `PHOTONMAP_BINARY scenes` lists (`render --scene NAME`);
#   * oracle-NAME    the path-tracing oracle (`--method path`) on one scene;
#   * progressive-NAME        `--progressive --passes 2` on one scene;
#   * progressive-merged-NAME the same two passes rendered as parts (`--only 0..1`,
#                             `--only 1..2`) and added by `photonmap merge`;
#   * threads1-NAME  one shared scene again with `--threads 1`;
#   * variant-*      a few renders with other knobs (filters, estimates, roulette, full
#                    k-NN gathering, debug views, spectral transport, translucency by
#                    photons, effects disabled, no AOVs, the oracle in fog), for the code
#                    paths the defaults do not take.
# Each EXR and PNG goes into OUT_DIR; one line `<sha256>  <file>` per image is printed
# and saved to OUT_DIR/hashes.txt. The hash is of the decoded pixels, not of the file
# bytes: for an EXR, every channel's name, type, size and raw samples (beauty and AOVs;
# ZIP/ZIPS/uncompressed EXRs are decoded in pure Python, others fall back to the file
# bytes); for a PNG, its size, colour type and unfiltered 8-bit samples
# (scripts/pixel_hash.py). OUT_DIR/files.txt also lists the plain sha256 of every file (an
# EXR's header holds its command line and timings, so those differ from run to run).
# Also written: OUT_DIR/channels.txt (per-channel hashes, to see which layer differs),
# OUT_DIR/inputs.txt (sha256 of every scene file and the files it references: the binary
# reads `--scene NAME` files from the source tree it was built in, at run time, so an
# edited scene file would change an image without any code change), OUT_DIR/*.json (each
# render's --report, with timings: not hashed) and OUT_DIR/logs/.
#
# Self-checks (the renderer claims the same image at any thread count, and merged parts
# bit-identical to one progressive render): threads1-NAME must hash as shared-NAME and
# progressive-merged-NAME as progressive-NAME; a mismatch is reported on stderr and in
# OUT_DIR/checks.txt and the script exits 2 (after writing everything).
#
# Comparing two builds (e.g. before and after a refactor):
#   scripts/image_hashes.sh /tmp/photonmap-base /tmp/hashes-base
#   scripts/image_hashes.sh target/release/photonmap /tmp/hashes-new
#   diff /tmp/hashes-base/inputs.txt /tmp/hashes-new/inputs.txt   # same scene files?
#   diff /tmp/hashes-base/hashes.txt /tmp/hashes-new/hashes.txt   # no output: unchanged
#   diff /tmp/hashes-base/channels.txt /tmp/hashes-new/channels.txt  # which layer, if not
#
# Environment: THREADS (default 2), SEED (default 7). Runs in well under a minute on 2 cores.
set -euo pipefail

if [ $# -ne 2 ]; then
    echo "usage: $0 PHOTONMAP_BINARY OUT_DIR" >&2
    exit 64
fi
bin=$(realpath "$1")
out=$2
[ -x "$bin" ] || { echo "$0: $1: not an executable" >&2; exit 66; }
root=$(cd "$(dirname "$0")/.." && pwd)
threads=${THREADS:-2}
seed=${SEED:-7}

mkdir -p "$out/logs"
out=$(realpath "$out")
rm -f "$out"/*.exr "$out"/*.png "$out"/*.sums "$out"/*.json "$out"/logs/*.log \
    "$out"/hashes.txt "$out"/files.txt "$out"/channels.txt "$out"/inputs.txt "$out"/checks.txt

# Small fixed settings, the same for every image (the scenes' own image sizes: photonmap
# has no size flag; 256x256, marble 384x384). The test is about bits, not accuracy.
common=(--seed "$seed" --threads "$threads" --quiet)
photon=(--photons 20000 --caustic-photons 20000 --gather-rays 4 --spp 1)

shared=("$root"/../shared/refs/scenes/*.gltf)
[ -f "${shared[0]}" ] || { echo "$0: no scenes in $root/../shared/refs/scenes" >&2; exit 66; }
one=${shared[0]}                          # the scene of the threads-1 check
for s in "${shared[@]}"; do                 # oracle and progressive: cornell-spheres if any
    case $s in */cornell-spheres.gltf) one_pp=$s ;; esac
done
one_pp=${one_pp:-$one}

renders=()                                  # names, in order
render() {                                  # render NAME ARGS...: NAME.exr, NAME.png
    local name=$1 t0
    shift
    t0=$EPOCHREALTIME
    "$bin" render "$@" -o "$out/$name.exr" --report "$out/$name.json" 2>"$out/logs/$name.log" || {
        echo "$0: render $name failed (exit $?): $out/logs/$name.log" >&2
        cat "$out/logs/$name.log" >&2
        exit 1
    }
    printf '%-40s %6.1f s\n' "$name" "$(awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { print b - a }')" >&2
    renders+=("$name")
}

"$bin" --version >"$out/binary.txt" 2>&1 || true
sha256sum "$bin" >>"$out/binary.txt"
start=$(date +%s)

# (a) the shared scenes.
inputs=()
for s in "${shared[@]}"; do
    n=$(basename "$s" .gltf)
    render "shared-$n" "$s" "${photon[@]}" "${common[@]}"
    inputs+=("shared-$n=$s")
done

# (b) every shipped scene: `scenes` prints "NAME  ABOUT" and an indented source line.
mapfile -t listing < <("$bin" scenes)
for ((i = 0; i < ${#listing[@]}; i++)); do
    line=${listing[i]}
    case $line in "" | " "*) continue ;; esac
    n=${line%% *}
    src=$(echo "${listing[i + 1]:-}" | sed 's/^ *//')
    render "scene-$n" --scene "$n" "${photon[@]}" "${common[@]}"
    inputs+=("scene-$n=$src")
done

# (c) the oracle, a 2-pass progressive render and the same passes as merged parts.
pp=$(basename "$one_pp" .gltf)
render "oracle-$pp" "$one_pp" --method path --spp 4 "${common[@]}"
render "progressive-$pp" "$one_pp" --progressive --passes 2 "${photon[@]}" "${common[@]}"
for part in 0..1 1..2; do
    "$bin" render "$one_pp" --progressive --passes 2 --only "$part" "${photon[@]}" "${common[@]}" \
        -o "$out/part-${part/../-}.exr" 2>"$out/logs/part-${part/../-}.log"
done
"$bin" merge "$out/part-0-1.sums" "$out/part-1-2.sums" -o "$out/progressive-merged-$pp.exr" \
    2>"$out/logs/progressive-merged-$pp.log"
renders+=("progressive-merged-$pp")
rm -f "$out"/part-*.exr "$out"/part-*.png

# (d) one shared scene on one thread.
n1=$(basename "$one" .gltf)
render "threads1-$n1" "$one" "${photon[@]}" --seed "$seed" --threads 1 --quiet

# (e) other knobs' code paths.
sh=$root/../shared/refs/scenes
fog=$sh/cornell-fog.gltf
[ -f "$fog" ] || fog=$one
render "variant-$pp-knobs" "$one_pp" "${photon[@]}" "${common[@]}" --filter gaussian \
    --caustic-estimate disk --global-estimate sphere --interaction total --precompute-every 0 \
    --shadow-rays 2 --k 30 --k-caustic 30 --max-radius 0.05
render "variant-$pp-differential" "$one_pp" "${photon[@]}" "${common[@]}" --filter differential
render "variant-$pp-box-filter-no-aov" "$one_pp" "${photon[@]}" "${common[@]}" --filter none --aov none
render "variant-$pp-spectral" "$one_pp" "${photon[@]}" "${common[@]}" --spectral-everywhere
render "variant-prism-550nm" --scene prism "${photon[@]}" "${common[@]}" --wavelength 550
render "variant-marble-photons" --scene marble "${photon[@]}" "${common[@]}" --translucency photons
render "variant-fog-sphere-no-media" --scene fog-sphere "${photon[@]}" "${common[@]}" --disable-effect media
render "variant-water-no-caustics" --scene water "${photon[@]}" "${common[@]}" --disable-effect caustics
for map in global caustic volume; do
    render "variant-$(basename "$fog" .gltf)-show-$map" "$fog" "${photon[@]}" "${common[@]}" --show "$map"
done
render "variant-oracle-$(basename "$fog" .gltf)" "$fog" --method path --spp 2 "${common[@]}"
render "variant-progressive-$(basename "$fog" .gltf)" "$fog" --progressive --passes 2 --alpha 0.5 \
    --alpha-volume 0.5 "${photon[@]}" "${common[@]}"

# Inputs: each scene file and what it references (buffers, textures).
python3 - "${inputs[@]}" >"$out/inputs.txt" <<'PY'
import hashlib, json, os, sys
for arg in sys.argv[1:]:
    name, path = arg.split("=", 1)
    if not path.endswith(".gltf"):
        print(f"{'-' * 64}  {name}: {path}")
        continue
    files = [path]
    doc = json.load(open(path))
    for item in doc.get("buffers", []) + doc.get("images", []):
        uri = item.get("uri", "")
        if uri and not uri.startswith("data:"):
            files.append(os.path.join(os.path.dirname(path), uri))
    for f in files:
        h = hashlib.sha256(open(f, "rb").read()).hexdigest()
        print(f"{h}  {name}: {os.path.basename(path) if f == path else os.path.relpath(f, os.path.dirname(path))}")
PY

# Hashes of the decoded pixels.
files=()
for n in "${renders[@]}"; do
    files+=("$n.exr")
    [ -f "$out/$n.png" ] && files+=("$n.png")
done
(cd "$out" && sha256sum "${files[@]}") >"$out/files.txt"
(cd "$out" && python3 "$root/scripts/pixel_hash.py" "${files[@]}" 3>"$out/channels.txt") | tee "$out/hashes.txt"

# Self-checks.
hash_of() { awk -v f="$1" '$2 == f { print $1 }' "$out/hashes.txt"; }
status=0
check() {                                   # check A B WHY
    local ext
    for ext in exr png; do
        if [ "$(hash_of "$1.$ext")" = "$(hash_of "$2.$ext")" ]; then
            echo "OK        $1.$ext = $2.$ext ($3)"
        else
            echo "MISMATCH  $1.$ext != $2.$ext ($3)"
            status=2
        fi
    done
}
{
    check "threads1-$n1" "shared-$n1" "same image at any thread count"
    check "progressive-merged-$pp" "progressive-$pp" "merged parts = one progressive render"
} >"$out/checks.txt"
cat "$out/checks.txt" >&2
echo "$(wc -l <"$out/hashes.txt") images in $(($(date +%s) - start)) s -> $out/hashes.txt" >&2
exit $status
