#!/usr/bin/env python3
"""Peak memory of a progressive render against one pass's compact maps (issue #14: at most
3x): VmHWM of a run minus that of the same run with no photons, over the maps' bytes the
report lists.

Usage: scripts/peak_memory.py [--bin PATH] [--photons N] [--caustic-photons N] [--runs R]
(a release build; the embedded default scene, 2 passes of 1 sample a pixel).
"""
import argparse, json, os, statistics, tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def peak_kib(cmd):
    """Peak resident set (KiB) of a child running `cmd`, alone (fork, exec, wait4)."""
    pid = os.fork()
    if pid == 0:
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            os.execv(cmd[0], cmd)
        finally:
            os._exit(127)
    _, status, usage = os.wait4(pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(cmd)} failed")
    return usage.ru_maxrss


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "photonmap"))
    ap.add_argument("--photons", type=int, default=2_000_000)
    ap.add_argument("--caustic-photons", type=int, default=5_000_000)
    ap.add_argument("--runs", type=int, default=3)
    a = ap.parse_args()
    out = tempfile.mkdtemp()
    report = os.path.join(out, "r.json")

    def cmd(g, c):
        return [a.bin, "render", "--progressive", "--passes", "2", "--spp", "1",
                "--photons", str(g), "--caustic-photons", str(c), "--quiet",
                "-o", os.path.join(out, "m.exr"), "--report", report]

    full = [peak_kib(cmd(a.photons, a.caustic_photons)) for _ in range(a.runs)]
    maps = sum(m["bytes"] for name, m in json.load(open(report))["maps"].items()
               if name in ("global", "caustic", "volume"))
    empty = [peak_kib(cmd(0, 0)) for _ in range(a.runs)]
    over = (statistics.median(full) - statistics.median(empty)) * 1024
    print(f"peak {statistics.median(full) / 1024:.0f} MiB (runs {[f // 1024 for f in full]}), "
          f"no photons {statistics.median(empty) / 1024:.0f} MiB, maps {maps / 2**20:.1f} MiB: "
          f"{over / maps:.2f}x the maps")


if __name__ == "__main__":
    main()
