#!/usr/bin/env bash
# The render farm on a real single-node Slurm (run by .ci/run after `cargo test`):
#   1. bring the local cluster up (scripts/slurm-local.sh; under CI a failure to install or
#      start it fails the test, outside CI it skips with a message);
#   2. render cornell-spheres as 8 progressive passes in one `photonmap render`, and as 8
#      passes in 1 task and over 4 array tasks through `photonmap farm slurm`: the merged
#      EXRs' pixels must be bit-identical to the one render's (scripts/pixel_hash.py);
#   3. again, SIGKILLing one task's renderer mid-run once: Slurm requeues the task
#      (RequeueExit=137) and the merge's pixels are still bit-identical;
#   4. a farm whose tasks cannot succeed: the merge exits non-zero naming the passes;
#   5. bring the cluster down.
# Prints the wall time of the 8 passes in one render, in 1 task and in 4 array tasks.
set -euo pipefail
cd "$(dirname "$0")/.."
# The dev-profile binary `cargo test` built (`.ci/run` runs this after it).
bin=$PWD/target/debug/photonmap
scene=../shared/refs/scenes/cornell-spheres.gltf
[ -f "$scene" ] || scene=cornell-box
work=$(mktemp -d /tmp/photonmap-farm-test.XXXXXX)
# Reduced settings (the same for every run): the test is about bits, not accuracy.
flags=(--photons 20000 --caustic-photons 50000 --spp 4 --gather-rays 4)

skip_or_fail() {
    if [ -n "${CI:-}" ]; then
        echo "slurm-test: FAILED: $*" >&2
        exit 1
    fi
    echo "slurm-test: skipped: $* (CI is not set)" >&2
    exit 0
}

if [ "$(id -u)" -ne 0 ]; then
    skip_or_fail "the local cluster needs root"
fi
cargo build -q
if ! out=$(scripts/slurm-local.sh up); then
    skip_or_fail "the local Slurm cluster did not start"
fi
eval "$out"
trap 'scripts/slurm-local.sh down; rm -rf "$work"' EXIT

echo "slurm-test: one render of 8 passes" >&2
t0=$(date +%s.%N)
"$bin" render "$scene" --progressive --passes 8 -o "$work/one.exr" --quiet "${flags[@]}"
t1=$(date +%s.%N)

echo "slurm-test: 8 passes in 1 task, then over 4 array tasks" >&2
"$bin" farm slurm "$scene" -o "$work/task.exr" --passes 8 --jobs 1 --wait -- "${flags[@]}"
t2=$(date +%s.%N)
"$bin" farm slurm "$scene" -o "$work/farm.exr" --passes 8 --jobs 4 --wait -- "${flags[@]}"
t3=$(date +%s.%N)
# The pixels, every layer's, not the file bytes: an EXR's header holds its command line
# and timings.
pixels() { python3 scripts/pixel_hash.py "$1" | cut -d' ' -f1; }
for f in task farm; do
    [ "$(pixels "$work/one.exr")" = "$(pixels "$work/$f.exr")" ] || { echo "slurm-test: FAILED: the farm's merge ($f) differs from one render" >&2; exit 1; }
done
python3 - "$t0" "$t1" "$t2" "$t3" <<'EOF'
import sys
t0, t1, t2, t3 = map(float, sys.argv[1:])
print(f"slurm-test: 8 passes, submit to merged: one render {t1 - t0:.1f} s, 1 task {t2 - t1:.1f} s, "
      f"4 array tasks {t3 - t2:.1f} s (overhead {t3 - t2 - (t1 - t0):+.1f} s over one render)", file=sys.stderr)
EOF

echo "slurm-test: again, killing one task's renderer mid-run" >&2
"$bin" farm slurm "$scene" -o "$work/killed.exr" --passes 8 --jobs 4 --wait -- "${flags[@]}" &
farm=$!
killed=""
for _ in $(seq 1 600); do
    pid=$(pgrep -f -- "--only 2..4 -o $work/killed.farm/part-1.exr" | head -n 1 || true)
    if [ -n "$pid" ]; then
        sleep 0.2
        kill -KILL "$pid" && killed=$pid && break
    fi
    sleep 0.1
done
[ -n "$killed" ] || { echo "slurm-test: FAILED: never saw task 1's renderer running" >&2; exit 1; }
wait "$farm"
grep -q "attempt 2" "$work/killed.farm/task-1.log" || { echo "slurm-test: FAILED: task 1 was not retried" >&2; cat "$work/killed.farm/task-1.log" >&2; exit 1; }
[ "$(pixels "$work/one.exr")" = "$(pixels "$work/killed.exr")" ] || { echo "slurm-test: FAILED: the retried farm's merge differs from one render" >&2; exit 1; }
echo "slurm-test: task 1 killed (pid $killed), retried by Slurm, merge pixel-identical" >&2

echo "slurm-test: tasks that cannot succeed" >&2
if "$bin" farm slurm "$scene" -o "$work/bad.exr" --passes 8 --jobs 4 --retries 0 --wait -- "${flags[@]}" --k 0 2>"$work/bad.err"; then
    echo "slurm-test: FAILED: a farm of failing tasks succeeded" >&2
    exit 1
fi
grep -q "passes 0..2 2..4 4..6 6..8 of 8 are missing" "$work/bad.farm/merge.log" || {
    echo "slurm-test: FAILED: the merge did not name the missing passes" >&2
    cat "$work/bad.farm/merge.log" "$work/bad.err" >&2
    exit 1
}
echo "slurm-test: failing tasks: the merge exited non-zero naming passes 0..8" >&2
echo "slurm-test: passed" >&2
