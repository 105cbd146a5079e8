#!/usr/bin/env python3
"""Check the RTL pipeline top (every slot a shell) against the timing model item for
item over scenes and configurations: for each, `convpipe simulate --trace`, a Verilator
build with the trace's params.f, a run, compare.py on the events, and the summary
against report.json (cycles, per unit busy / stalled / starved, per link max and mean).

    sweep.py CONVPIPE WORKDIR [--scenes a.toml,b.toml] [--size N] [--configs NAME,...]
             [--fast]

A configuration is hw_model/default.toml with dotted keys changed (CONFIGS below).
Prints one line per run and exits 1 if any disagreed. `--fast` compiles the C++ at -O0
(a quicker build, a slower run).
"""
import argparse
import json
import os
import subprocess
import sys
import time
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", "..", ".."))

# name: {dotted key: value}
CONFIGS = {
    "default": {},
    "trivial_elastic": {"timing.contexts": 1, "timing.discipline": "elastic",
                        **{f"units.{u}.{k}": 1 for u in ("coefficient_transformer", "perturbation_max",
                                                         "envelope_tester", "binary_depth", "root_solver")
                           for k in ("lanes", "in_flight")}},
    "trivial_stall": {"timing.contexts": 1,
                      **{f"units.{u}.{k}": 1 for u in ("coefficient_transformer", "perturbation_max",
                                                       "envelope_tester", "binary_depth", "root_solver")
                         for k in ("lanes", "in_flight")}},
    "fifos1_ctx1": {"timing.contexts": 1, **{f"fifos.{l}": 1 for l in (
        "ctx_to_ct", "ct_to_pmu", "pmu_to_et", "et_to_bdu", "bdu_to_rs", "rs_to_fb")}},
    "fifos32_ctx32": {"timing.contexts": 32, **{f"fifos.{l}": 32 for l in (
        "ctx_to_ct", "ct_to_pmu", "pmu_to_et", "et_to_bdu", "bdu_to_rs", "rs_to_fb")}},
    "ctx32_stack2": {"timing.contexts": 32, "timing.stack_depth": 2},
    "ctx4_stack1_buf2k": {"timing.contexts": 4, "timing.stack_depth": 1,
                          "memory.coefficient_buffer": 2048},
    "elastic": {"timing.discipline": "elastic"},
    "mem_slow": {"memory.bytes_per_cycle": 0.5, "memory.latency": 300},
    "mem_frac_records": {"memory.bytes_per_cycle": 3.3, "memory.primitive_buffer": 0},
    "beat64": {"fifos.width": 64},
    "beat128_fifos2": {"fifos.width": 128, **{f"fifos.{l}": 2 for l in (
        "ctx_to_ct", "ct_to_pmu", "pmu_to_et", "et_to_bdu", "bdu_to_rs", "rs_to_fb")}},
    "ct_slow": {"units.coefficient_transformer.lanes": 1,
                "units.coefficient_transformer.interval": 3,
                "units.coefficient_transformer.latency": 10,
                "units.coefficient_transformer.in_flight": 2},
    "et_deep": {"units.envelope_tester.latency": 20, "units.envelope_tester.in_flight": 16,
                "units.envelope_tester.lanes": 4},
    "bdu_lat30": {"units.binary_depth.latency": 30, "units.binary_depth.in_flight": 2},
    "bdu_wide": {"units.binary_depth.in_flight": 32, "units.binary_depth.lanes": 3,
                 "units.binary_depth.interval": 2},
    "rs_narrow": {"units.root_solver.lanes": 1, "units.root_solver.in_flight": 4,
                  "units.root_solver.latency": 100},
    "rs_fu_busy": {"units.root_solver.lanes": 3, "units.root_solver.in_flight": 7,
                   "units.root_solver.interval": 2,
                   "units.root_solver.recip": {"latency": 60, "interval": 2, "lanes": 1},
                   "units.root_solver.sqrt": {"latency": 20, "interval": 3, "lanes": 1}},
    "pmu_slow": {"units.perturbation_max.latency": 12, "units.perturbation_max.lanes": 2,
                 "units.perturbation_max.in_flight": 2},
    "ctx16_elastic_tight": {"timing.contexts": 16, "timing.discipline": "elastic",
                            "fifos.ctx_to_ct": 1, "fifos.ct_to_pmu": 2, "fifos.et_to_bdu": 1},
    "latency0": {f"units.{u}.latency": 0 for u in ("coefficient_transformer", "perturbation_max",
                                                   "envelope_tester", "binary_depth", "root_solver")},
    "ctx2_spill_elastic": {"timing.contexts": 2, "timing.stack_depth": 4,
                           "memory.coefficient_buffer": 1024, "memory.latency": 0,
                           "timing.discipline": "elastic"},
    "rs_steps": {"units.root_solver.field.triangle": {"latency": 40, "interval": 5},
                 "units.root_solver.field.point": {"latency": 5, "interval": 2},
                 "units.root_solver.polynomial": {"latency": 10, "interval": 2}},
}


def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def write_toml(d, path):
    lines = []

    def table(prefix, t):
        scal = {k: v for k, v in t.items() if not isinstance(v, dict) or prefix.endswith("field")
                or k in ("polynomial", "recip", "sqrt", "atan2", "coefficient", "perturbation", "field")
                and not any(isinstance(x, dict) for x in v.values())}
        subs = {k: v for k, v in t.items() if k not in scal}
        if prefix and scal:
            lines.append(f"[{prefix}]")
        for k, v in scal.items():
            lines.append(f"{k} = {toml_value(v)}")
        for k, v in subs.items():
            table(f"{prefix}.{k}" if prefix else k, v)

    table("", d)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


def config(name, path):
    with open(os.path.join(REPO, "hw_model", "default.toml"), "rb") as f:
        d = tomllib.load(f)
    for key, v in CONFIGS[name].items():
        t = d
        parts = key.split(".")
        for p in parts[:-1]:
            t = t.setdefault(p, {})
        t[parts[-1]] = v
    write_toml(d, path)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("convpipe")
    ap.add_argument("work")
    ap.add_argument("--scenes", default="scenes/fig8.toml")
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--configs", default=",".join(CONFIGS))
    ap.add_argument("--fast", action="store_true")
    ap.add_argument("--verilator-args", default="")
    a = ap.parse_args()
    D = "/root/.pyenv/versions/3.11.7/lib/python3.11/site-packages/verilator"
    env = dict(os.environ, VERILATOR_ROOT=D,
               MAKEFLAGS="CFG_CXXFLAGS_PCH_I=-include" + (" OPT_FAST=-O0" if a.fast else ""))
    bad = 0
    for scene in a.scenes.split(","):
        for name in a.configs.split(","):
            tag = f"{os.path.basename(scene)[:-5]}_{a.size}_{name}"
            w = os.path.join(a.work, tag)
            os.makedirs(w, exist_ok=True)
            cfg = os.path.join(w, "hw.toml")
            config(name, cfg)
            tr, out, rtl, build = (os.path.join(w, x) for x in ("trace", "out", "rtl", "build"))
            os.makedirs(rtl, exist_ok=True)
            r = subprocess.run([a.convpipe, "simulate", os.path.join(REPO, scene), "--hw", cfg,
                                "--width", str(a.size), "--height", str(a.size), "-o", out,
                                "--trace", tr, "--progress", "none"], capture_output=True, text=True)
            if r.returncode != 0:
                print(f"{tag}: simulate failed: {r.stderr.strip()}", flush=True)
                bad += 1
                continue
            t0 = time.time()
            cmd = ["nice", "-n", "10", f"{D}/bin/verilator", *a.verilator_args.split(), "--cc", "--exe",
                   "--build", "-O3", "-Mdir", build, "--top-module", "pipeline_top",
                   "-f", "hw_model/rtl/pipeline/files.f", "-f", os.path.join(tr, "params.f"),
                   "hw_model/rtl/pipeline/harness.cpp"]
            r = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True)
            tb = time.time() - t0
            if r.returncode != 0:
                print(f"{tag}: build failed:\n{r.stdout[-2000:]}{r.stderr[-2000:]}", flush=True)
                bad += 1
                continue
            r = subprocess.run([os.path.join(build, "Vpipeline_top"), tr, rtl, "50000000"],
                               capture_output=True, text=True)
            rep = json.load(open(os.path.join(out, "report.json")))
            c = subprocess.run([sys.executable, os.path.join(HERE, "compare.py"),
                                os.path.join(tr, "events.hex"), os.path.join(rtl, "rtl_events.hex")],
                               capture_output=True, text=True)
            msg = []
            if r.returncode != 0:
                msg.append(r.stderr.strip())
            ok = c.returncode == 0
            try:
                s = json.load(open(os.path.join(rtl, "rtl_summary.json")))
            except Exception as e:  # noqa: BLE001
                s = {"cycles": -1, "units": {}, "fifos": {}, "sim_seconds": 0}
                msg.append(f"summary: {e}")
            if s["cycles"] != rep["cycles"]:
                msg.append(f"cycles {s['cycles']} vs model {rep['cycles']}")
            for u, v in rep["units"].items():
                sv = s["units"].get(u, {})
                for k in ("busy", "stalled", "starved"):
                    if sv.get(k) != v[k]:
                        msg.append(f"{u}.{k} {sv.get(k)} vs {v[k]}")
            for l, v in rep["fifos"].items():
                sv = s["fifos"].get(l, {})
                if sv.get("max") != v["max_occupancy"] or abs(sv.get("mean", -1) - v["mean_occupancy"]) > 1e-9:
                    msg.append(f"{l} {sv} vs {v['max_occupancy']} {v['mean_occupancy']}")
            good = ok and not msg
            bad += not good
            cps = s["cycles"] / s["sim_seconds"] if s.get("sim_seconds") else 0
            print(f"{tag}: {'EQUAL' if good else 'DIFFER'} cycles {rep['cycles']} "
                  f"build {tb:.0f} s rtl {cps/1e3:.0f} kcycles/s | {c.stdout.strip().splitlines()[0] if c.stdout else ''}"
                  + ("" if good else "\n    " + "\n    ".join([*c.stdout.strip().splitlines()[1:4], *msg[:6]])),
                  flush=True)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
