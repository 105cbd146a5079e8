#!/usr/bin/env python3
"""Run the reference RTL benches on a vector set written by `convpipe vectors`.

    python3 hw_model/rtl/run_bench.py DIR [UNIT ...]

For each unit with a reference bench (coefficient_transformer, envelope_tester) that DIR
holds, or only the UNITs named: read DIR/manifest.json, compile the unit and its bench
with Icarus Verilog using the formats and count of the manifest, run it, and print the
bench's last line ("N passed, M failed"). Exits 1 if any bench fails, 2 on bad use.
Needs only the Python standard library, `iverilog` and `vvp`.
"""

import json
import os
import subprocess
import sys
import tempfile

RTL = os.path.dirname(os.path.abspath(__file__))
BENCHES = ("coefficient_transformer", "envelope_tester")
ROUND = {"trn": 0, "rnd": 1, "rnd_conv": 2}


def field(word, name):
    for f in word["fields"]:
        if f["name"] == name:
            return f
    raise SystemExit(f"manifest: no field {name}")


def format_params(f, names):
    fmt = f["format"]
    vals = (fmt["bits"], fmt["frac"], int(fmt["signed"]), ROUND[fmt["round"]],
            int(fmt["overflow"] == "sat"))
    return [(n, v) for n, v in zip(names, vals) if n]


def params(unit, entry):
    p = format_params(field(entry["stimulus"], "a11"), ("W", "FRAC", "SIGNED", "ROUND", "OVERFLOW"))
    if unit == "envelope_tester":
        p += format_params(field(entry["stimulus"], "r"), ("RW", "RFRAC", "RSIGNED", None, None))
    return p + [("N", entry["count"])]


def run(directory, unit, entry, work):
    top = f"tb_{unit}"
    vvp = os.path.join(work, f"{unit}.vvp")
    cmd = ["iverilog", "-g2005", "-I", RTL, "-o", vvp]
    cmd += [f"-P{top}.{k}={v}" for k, v in params(unit, entry)]
    cmd += [os.path.join(RTL, f"{unit}.v"), os.path.join(RTL, f"{top}.v")]
    subprocess.run(cmd, check=True)
    stim = os.path.join(directory, entry["stimulus"]["file"])
    resp = os.path.join(directory, entry["response"]["file"])
    out = subprocess.run(["vvp", "-n", vvp, f"+STIM={stim}", f"+RESP={resp}"],
                         capture_output=True, text=True)
    lines = [l for l in out.stdout.splitlines() if l.strip()]
    summary = next((l for l in reversed(lines) if " passed, " in l), "no summary printed")
    ok = out.returncode == 0 and summary == f"{entry['count']} passed, 0 failed"
    if not ok:
        sys.stdout.write(out.stdout + out.stderr)
    print(f"{unit}: {summary}")
    return ok


def main(argv):
    if len(argv) < 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    directory = argv[1]
    with open(os.path.join(directory, "manifest.json")) as fh:
        units = json.load(fh)["units"]
    wanted = argv[2:] or [u for u in BENCHES if u in units]
    for u in wanted:
        if u not in BENCHES or u not in units:
            print(f"no reference bench or no vectors for `{u}`", file=sys.stderr)
            return 2
    with tempfile.TemporaryDirectory() as work:
        results = [run(directory, u, units[u], work) for u in wanted]
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
