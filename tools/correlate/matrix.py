#!/usr/bin/env python3
"""The correlation table: `convpipe correlate` over named configurations and scenes.

    tools/correlate/matrix.py [--convpipe BIN] [--scenes a.toml,b.toml] [--size N]
                              [--configs NAME,...] [--rtl-units LIST] [--set KEY=VALUE]...
                              [--json FILE]

Each configuration is hw_model/default.toml with some keys changed (CONFIGS below,
given to `convpipe correlate` as `--vary KEY=VALUE`); each is run on every scene at
N x N (default: fig8 at 32). Prints a Markdown table, one row per run: the frame's cycles
on both sides, their difference, whether every item agrees, the busiest unit on each
side, the timing model's speed against Verilator's, and with --rtl-units (given to
`convpipe correlate`) whether the real units' results equal the bit-accurate model's. A
configuration the real units cannot take (a latency of 0) is skipped, and says so. Exit
1 if any run disagrees: item for item with shells; with real units, a result that
differs, a frame more than 2 % off or another busiest unit. --set KEY=VALUE (repeatable)
sets a key in every configuration, over the configuration's own (the latency and
interval `correlate --learn` measured for a real unit).
Every distinct configuration and scene is one Verilator build (cached,
docs/correlate.md).
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

REPO = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
UNITS = ("coefficient_transformer", "perturbation_max", "envelope_tester", "binary_depth",
         "root_solver")
LINKS = ("ctx_to_ct", "ct_to_pmu", "pmu_to_et", "et_to_bdu", "bdu_to_rs", "rs_to_fb")

# name: {configuration key: value}, each a change to hw_model/default.toml.
CONFIGS = {
    "default": {},
    "one_lane_one_context_stall": {"timing.contexts": 1, **{
        f"units.{u}.{k}": 1 for u in UNITS for k in ("lanes", "in_flight")}},
    "one_lane_one_context_elastic": {"timing.contexts": 1, "timing.discipline": "elastic", **{
        f"units.{u}.{k}": 1 for u in UNITS for k in ("lanes", "in_flight")}},
    "fifos_1_contexts_1": {"timing.contexts": 1, **{f"fifos.{l}": 1 for l in LINKS}},
    "fifos_32_contexts_32": {"timing.contexts": 32, **{f"fifos.{l}": 32 for l in LINKS}},
    "contexts_32_stack_2": {"timing.contexts": 32, "timing.stack_depth": 2},
    "contexts_4_stack_1_buffer_2k": {"timing.contexts": 4, "timing.stack_depth": 1,
                                     "memory.coefficient_buffer": 2048},
    "elastic": {"timing.discipline": "elastic"},
    "memory_slow": {"memory.bytes_per_cycle": 0.5, "memory.latency": 300},
    "memory_fractional_no_record_buffer": {"memory.bytes_per_cycle": 3.3,
                                           "memory.primitive_buffer": 0},
    "beat_64": {"fifos.width": 64},
    "beat_128_fifos_2": {"fifos.width": 128, **{f"fifos.{l}": 2 for l in LINKS}},
    "ct_slow": {"units.coefficient_transformer.lanes": 1,
                "units.coefficient_transformer.interval": 3,
                "units.coefficient_transformer.latency": 10,
                "units.coefficient_transformer.in_flight": 2},
    "et_deep": {"units.envelope_tester.latency": 20, "units.envelope_tester.in_flight": 16,
                "units.envelope_tester.lanes": 4},
    "bdu_latency_30": {"units.binary_depth.latency": 30, "units.binary_depth.in_flight": 2},
    "bdu_wide": {"units.binary_depth.in_flight": 32, "units.binary_depth.lanes": 3,
                 "units.binary_depth.interval": 2},
    "rs_narrow": {"units.root_solver.lanes": 1, "units.root_solver.in_flight": 4,
                  "units.root_solver.latency": 100},
    "rs_function_units_busy": {
        "units.root_solver.lanes": 3, "units.root_solver.in_flight": 7,
        "units.root_solver.interval": 2,
        "units.root_solver.recip.latency": 60, "units.root_solver.recip.interval": 2,
        "units.root_solver.recip.lanes": 1,
        "units.root_solver.sqrt.latency": 20, "units.root_solver.sqrt.interval": 3,
        "units.root_solver.sqrt.lanes": 1},
    "pmu_slow": {"units.perturbation_max.latency": 12, "units.perturbation_max.lanes": 2,
                 "units.perturbation_max.in_flight": 2},
    "contexts_16_elastic_tight_fifos": {"timing.contexts": 16, "timing.discipline": "elastic",
                                        "fifos.ctx_to_ct": 1, "fifos.ct_to_pmu": 2,
                                        "fifos.et_to_bdu": 1},
    "latency_0": {f"units.{u}.latency": 0 for u in UNITS},
    "contexts_2_spills_elastic": {"timing.contexts": 2, "timing.stack_depth": 4,
                                  "memory.coefficient_buffer": 1024, "memory.latency": 0,
                                  "timing.discipline": "elastic"},
    "rs_steps": {"units.root_solver.field.triangle.latency": 40,
                 "units.root_solver.field.triangle.interval": 5,
                 "units.root_solver.field.point.latency": 5,
                 "units.root_solver.field.point.interval": 2,
                 "units.root_solver.polynomial.latency": 10,
                 "units.root_solver.polynomial.interval": 2},
}


def initials(name):
    return "".join(w[0].upper() for w in name.split("_"))


def checks(c):
    """The real units' results: `N/N equal` per unit, or how many differ."""
    out = []
    for unit, k in sorted(c.get("checks", {}).items()):
        if k["checked"] == k["expected"] and k["mismatched"] == 0:
            out.append(f"{initials(unit)} {k['checked']}/{k['expected']} equal")
        else:
            out.append(f"{initials(unit)} {k['mismatched']} of {k['checked']}/{k['expected']} DIFFER")
    return " " + ", ".join(out) + " |"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--convpipe", default=os.path.join(REPO, "target", "release", "convpipe"))
    ap.add_argument("--scenes", default="scenes/fig8.toml")
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--configs", default=",".join(CONFIGS))
    ap.add_argument("--rtl-units", default="none")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--json", help="write every run's comparison here")
    a = ap.parse_args()
    names = a.configs.split(",")
    for n in names:
        if n not in CONFIGS:
            print(f"matrix: --configs: unknown configuration `{n}` (one of {', '.join(CONFIGS)})",
                  file=sys.stderr)
            return 2
    scenes = a.scenes.split(",")
    real = a.rtl_units != "none"
    print("| configuration | scene | model cycles | RTL cycles | delta | items | busiest "
          "(model / RTL) | timing model ÷ Verilator |" + (" real results |" if real else ""))
    print("| --- | --- | --- | --- | --- | --- | --- | --- |" + (" --- |" if real else ""))
    bad, exact, every = 0, 0, []
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            out = os.path.join(tmp, f"{name}.json")
            cmd = [a.convpipe, "correlate", *scenes, "--width", str(a.size), "--height",
                   str(a.size), "--json", out, "--progress", "none", "--rtl-units", a.rtl_units]
            keys = dict(CONFIGS[name])
            for kv in a.set:
                k, _, v = kv.partition("=")
                keys[k] = v
            for k, v in keys.items():
                cmd += ["--vary", f"{k}={v}"]
            r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
            if real and r.returncode == 2 and "latency: 0 with the unit's reference RTL" in r.stderr:
                print(f"| {name} | | | | | skipped: a real unit at latency 0 | | |" + " |",
                      flush=True)
                continue
            if r.returncode not in (0, 1) or not os.path.exists(out):
                print(f"| {name} | | | | | FAILED: {r.stderr.strip().splitlines()[-1:]} | | |",
                      flush=True)
                bad += 1
                continue
            v = json.load(open(out))
            runs = v.get("runs", [v])
            for c in runs:
                c["name"] = name
                every.append(c)
                ok = c["items_equal"] and c["model_cycles"] == c["rtl_cycles"]
                passed = all(k["checked"] == k["expected"] and k["mismatched"] == 0
                             for k in c.get("checks", {}).values())
                # With real units the goal is correlation (docs/correlate.md): every result
                # equal, the frame within 2 %, the same busiest unit.
                agree = passed and abs(c["delta_frac"]) <= 0.02 and \
                    c["model_busiest"] == c["rtl_busiest"] if real else ok
                bad += not agree
                exact += ok
                print(f"| {name} | {os.path.basename(c['scene'])[:-5]} | {c['model_cycles']} | "
                      f"{c['rtl_cycles']} | {100 * c['delta_frac']:+.2f} % | "
                      f"{'equal' if ok else 'DIFFER: ' + (c['items'].get('first') or '')} | "
                      f"{initials(c['model_busiest'])} / {initials(c['rtl_busiest'])} | "
                      f"{c['speed_ratio']:.0f}× |" + (checks(c) if real else ""), flush=True)
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"runs": every}, f, indent=1)
    if real:
        print(f"\n{len(every) - bad} of {len(every)} runs agree (real results equal, the frame "
              f"within 2 %, the same busiest unit); {exact} item for item", flush=True)
    else:
        print(f"\n{len(every) - bad} of {len(every)} runs agree item for item", flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
