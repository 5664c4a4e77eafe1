#!/usr/bin/env bash
# The render farm on a real single-node Slurm (run by .ci/run after `cargo test`):
#   1. bring the local cluster up (scripts/slurm-local.sh; under CI a failure to install or
#      start it fails the test, outside CI it skips with a message);
#   2. render cornell-spheres as 8 progressive passes in one `photonmap render`, and as 8
#      passes in 1 task and over 4 array tasks through `photonmap farm slurm`: the merged
#      EXRs' pixels must be bit-identical to the one render's (scripts/pixel_hash.py);
#      the 4-task farm asks for resources (--cpus-per-task 1 --mem --time): its batch
#      scripts carry them, the merge asks for one core, a task renders with 1 thread;
#   3. again (8 passes, 2 tasks of 4), SIGKILLing task 1's renderer after its pass 2 of 4:
#      Slurm requeues the task (RequeueExit=137), which resumes at its pass 3 (its part
#      file holds passes 4..6), and the merge's pixels are still bit-identical;
#   4. `farm status` during a run lists done and missing passes, and all done after;
#   5. a time budget: a calibration job times a pass on the node, the array waits for it
#      (afterok), and the merge's report holds the pass count it chose;
#   6. a project scene by name (`farm slurm cornell-glossy`) from a copy of the binary
#      outside the source tree: the scene is copied into the farm directory and the tasks
#      read it there;
#   7. a farm whose tasks cannot succeed: the merge exits non-zero naming the passes;
#   8. bring the cluster down.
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
"$bin" farm slurm "$scene" -o "$work/farm.exr" --passes 8 --jobs 4 --cpus-per-task 1 --mem 500M --time 20 --wait -- "${flags[@]}"
t3=$(date +%s.%N)
fail() { echo "slurm-test: FAILED: $*" >&2; exit 1; }
for line in "#SBATCH --cpus-per-task=1" "#SBATCH --mem=500M" "#SBATCH --time=20"; do
    grep -qx -- "$line" "$work/farm.farm/passes.sbatch" || fail "the tasks' script lacks $line"
done
grep -qx -- "#SBATCH --cpus-per-task=1" "$work/farm.farm/merge.sbatch" || fail "the merge asks for more than one core"
grep -q '"threads": 1,' "$work/farm.farm/part-0.json" || fail "a task of one core did not render with one thread"
echo "slurm-test: the batch scripts carry the resources; a task of 1 core renders with 1 thread" >&2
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

echo "slurm-test: again (2 tasks of 4 passes), killing task 1's renderer after its pass 2" >&2
"$bin" farm slurm "$scene" -o "$work/killed.exr" --passes 8 --jobs 2 --wait -- "${flags[@]}" &
farm=$!
killed=""
for _ in $(seq 1 3000); do
    # The part file's header (its first line) names the passes it holds.
    if [ -f "$work/killed.farm/part-1.sums" ] && head -n 1 "$work/killed.farm/part-1.sums" | grep -q '"passes":\[4,6\]'; then
        pid=$(pgrep -f -- "--only 4..8 --resume -o $work/killed.farm/part-1.exr" | head -n 1 || true)
        if [ -n "$pid" ]; then kill -KILL "$pid" && killed=$pid && break; fi
    fi
    sleep 0.1
done
[ -n "$killed" ] || fail "never saw task 1's part hold passes 4..6 while it ran"
wait "$farm"
grep -q "attempt 2" "$work/killed.farm/task-1.log" || { cat "$work/killed.farm/task-1.log" >&2; fail "task 1 was not retried"; }
# Passes 4..6 were in its part when it was killed (4..7 if its third pass ended in between).
grep -Eq "resuming: passes 4\.\.[67] " "$work/killed.farm/task-1.log" || { cat "$work/killed.farm/task-1.log" >&2; fail "task 1 did not resume past the passes its part held"; }
[ "$(pixels "$work/one.exr")" = "$(pixels "$work/killed.exr")" ] || fail "the resumed farm's merge differs from one render"
echo "slurm-test: task 1 killed after 2 of its 4 passes (pid $killed), requeued, resumed at pass 3, merge pixel-identical" >&2

echo "slurm-test: farm status during a run" >&2
"$bin" farm slurm "$scene" -o "$work/status.exr" --passes 8 --jobs 2 -- "${flags[@]}"
seen=""
for _ in $(seq 1 3000); do
    st=$("$bin" farm status "$work/status.farm")
    # A task with passes done and passes missing while it runs (not "none done").
    if echo "$st" | grep -Eq ": [0-9]+\.\.[0-9]+ done, [0-9]+\.\.[0-9]+ missing; running"; then seen=$st; break; fi
    sleep 0.1
done
[ -n "$seen" ] || fail "farm status never showed a running task with passes done and missing"
echo "$seen" | sed 's/^/slurm-test:   /' >&2
for _ in $(seq 1 3000); do
    st=$("$bin" farm status "$work/status.farm")
    echo "$st" | grep -q "passes done: 8 of 8; merge job [0-9]*: done" && break
    sleep 0.2
done
echo "$st" | grep -q "passes done: 8 of 8; merge job [0-9]*: done" || { echo "$st" >&2; fail "farm status never said all done"; }
echo "slurm-test: farm status listed done and missing passes during the run, all done after" >&2

echo "slurm-test: a time budget calibrated on the node" >&2
"$bin" farm slurm "$scene" -o "$work/budget.exr" --time-budget 20 --jobs 2 --wait -- "${flags[@]}"
grep -q "one pass took" "$work/budget.farm/calibrate.log" || fail "no calibration job ran"
chosen=$(cat "$work/budget.farm/passes")
grep -q "of $chosen, attempt 1" "$work/budget.farm/task-0.log" || fail "the tasks did not render the calibrated $chosen passes"
python3 -c 'import json, sys; r = json.load(open(sys.argv[1])); assert r["passes"] == [0, int(sys.argv[2])], (r["passes"], sys.argv[2])' "$work/budget.json" "$chosen" || fail "the merge's report lacks the calibrated pass count"
echo "slurm-test: the calibration job chose $chosen passes; the array rendered them; the merge's report says so" >&2

echo "slurm-test: a project scene by name from a binary outside the source tree" >&2
mkdir -p "$work/bin"
cp "$bin" "$work/bin/photonmap"
(cd "$work" && "$work/bin/photonmap" farm slurm cornell-glossy -o "$work/named.exr" --passes 2 --jobs 2 --wait -- --resolution 48x32 --photons 5000 --caustic-photons 5000 --spp 1 --gather-rays 2)
[ -f "$work/named.farm/scene/cornell-glossy.gltf" ] || fail "the scene was not copied into the farm directory"
grep -q -- "'$work/named.farm/scene/cornell-glossy.gltf' '--scene-hash'" "$work/named.farm/passes.sbatch" || fail "the tasks do not read the copied scene"
[ -f "$work/named.exr" ] || fail "the named scene's farm wrote no image"
echo "slurm-test: cornell-glossy (by name) copied into the farm directory and rendered from it" >&2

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
