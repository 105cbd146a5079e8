#!/usr/bin/env python3
"""Capture every output a refactor must leave bit-identical, host times stripped.

    python3 tools/bitcheck/run.py BINARY OUTDIR [--quick]
    diff -r OUTDIR_BEFORE OUTDIR_AFTER        # empty: the change is exact

For every bundled scene (scenes/*.toml) and stress scene (scenes/stress/*.toml) it runs
BINARY (a `convpipe` build) and keeps:

- `render --model golden|hw` at two odd sizes: the PNG, the PFM depth map and the
  statistics JSON (minus `wall_ms`);
- `simulate`: stats.txt (minus `host.*`), report.json (minus host times), the images;
- `vectors` (every unit the scene instantiates, `--limit 300`) and, at a small size,
  the whole frame's vectors;
- a VCD of fig5 at 64x64.

Stress scenes run at their own size when it is small (1x1, 1000x3). `--quick` takes one
size and skips the full-frame vectors. Runs on all cores, one command per core.
"""

import concurrent.futures as cf
import json
import os
import shutil
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
HOST_KEYS = {"wall_ms", "timing_ms", "timing_cpu_ms", "sim_cycles_per_s",
             "sim_cycles_per_cpu_s", "host"}


def strip(v):
    """The JSON value without host-time keys, at any depth."""
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in HOST_KEYS}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


def clean_json(path):
    if not os.path.exists(path):
        return
    with open(path) as f:
        v = json.load(f)
    with open(path, "w") as f:
        json.dump(strip(v), f, indent=1, sort_keys=True)


def clean_stats_txt(path):
    if not os.path.exists(path):
        return
    with open(path) as f:
        lines = [l for l in f if not l.startswith("host.")]
    with open(path, "w") as f:
        f.writelines(lines)


def run(cmd, log, out):
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    text = " ".join(cmd[1:]) + f"\nexit {r.returncode}\n" + r.stdout + r.stderr
    with open(log, "w") as f:
        # Only the lines that carry no host time, with no path of this run.
        for line in text.splitlines():
            if not any(w in line for w in (" ms", "/s", "simulator", "CPU", "reports in")):
                f.write(line.replace(out, "OUT") + "\n")


def jobs(binary, out, quick):
    scenes = sorted(f"scenes/{f}" for f in os.listdir(os.path.join(ROOT, "scenes"))
                    if f.endswith(".toml"))
    stress = sorted(f"scenes/stress/{f}" for f in os.listdir(os.path.join(ROOT, "scenes/stress"))
                    if f.endswith(".toml"))
    sizes = [(48, 32)] if quick else [(48, 32), (67, 41)]
    own = {"image_1x1", "image_1000x3"}
    for s in scenes + stress:
        name = os.path.splitext(os.path.basename(s))[0]
        szs = [None] if name in own else sizes
        for sz in szs:
            size = [] if sz is None else ["--width", str(sz[0]), "--height", str(sz[1])]
            tag = "own" if sz is None else f"{sz[0]}x{sz[1]}"
            for model in ("golden", "hw"):
                d = os.path.join(out, "render", f"{name}.{tag}.{model}")
                yield ("render", d, [binary, "render", s, "--model", model, "-o", f"{d}/img.png",
                                     "--depth", f"{d}/depth.pfm", "--stats", f"{d}/stats.json"]
                       + size)
            d = os.path.join(out, "simulate", f"{name}.{tag}")
            yield ("simulate", d, [binary, "simulate", s, "--out", d] + size)
        sz = ["--width", "40", "--height", "24"] if name not in own else []
        d = os.path.join(out, "vectors", f"{name}.limit")
        yield ("vectors", d, [binary, "vectors", s, "--limit", "300", "--out", d] + sz)
        if not quick:
            d = os.path.join(out, "vectors", f"{name}.full")
            small = ["--width", "24", "--height", "16"] if name not in own else []
            yield ("vectors", d, [binary, "vectors", s, "--out", d] + small)
    d = os.path.join(out, "vcd")
    yield ("vcd", d, [binary, "simulate", "scenes/fig5.toml", "--width", "64", "--height", "64",
                      "--out", f"{d}/sim", "--vcd", f"{d}/fig5.vcd", "--vcd-window", "0..3000"])


def one(job, out):
    kind, d, cmd = job
    parent = os.path.dirname(d) if kind == "vectors" else d
    os.makedirs(parent, exist_ok=True)
    run(cmd, d + ".log" if kind == "vectors" else os.path.join(d, "log.txt"), out)
    if kind == "render":
        clean_json(os.path.join(d, "stats.json"))
    elif kind in ("simulate", "vcd"):
        sd = d if kind == "simulate" else os.path.join(d, "sim")
        clean_json(os.path.join(sd, "report.json"))
        clean_stats_txt(os.path.join(sd, "stats.txt"))
        html = os.path.join(sd, "report.html")
        if os.path.exists(html):
            os.remove(html)  # carries host times throughout
        if kind == "vcd":
            vcd = os.path.join(d, "fig5.vcd")
            if os.path.exists(vcd):
                with open(vcd) as f:
                    lines = [l for l in f if "$date" not in l]
                with open(vcd, "w") as f:
                    f.writelines(lines)
    return d


def main(argv):
    if len(argv) < 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    binary = os.path.abspath(argv[1])
    out = os.path.abspath(argv[2])
    quick = "--quick" in argv[3:]
    if os.path.exists(out):
        shutil.rmtree(out)
    os.makedirs(out)
    todo = list(jobs(binary, out, quick))
    with cf.ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as ex:
        for _ in ex.map(lambda j: one(j, out), todo):
            pass
    print(f"{len(todo)} runs into {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
