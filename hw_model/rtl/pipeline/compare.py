#!/usr/bin/env python3
"""Compare the timing model's events.hex with the RTL pipeline's rtl_events.hex.

    compare.py EVENTS RTL_EVENTS [--kinds all|items]

Both files are one event a line (cycle kind part item arg, docs/simulate.md §Trace).
The events of each cycle are compared as sets (their order within a cycle is the
parts', which both sides keep, but a set is what item-for-item equality needs).
`--kinds items` compares only issue and retire events (the items' cycles); the default
compares every kind. Prints the first disagreement (the cycle and the events only one
side has) and exits 1, or prints `equal: N events` and exits 0.
"""
import argparse
import collections
import sys

NAMES = {1: "issue", 2: "retire", 3: "push", 4: "pop", 5: "stack_push", 6: "stack_pop",
         7: "steal", 8: "spill", 9: "refill", 10: "write", 11: "fill", 12: "cull"}


def load(path, kinds):
    by_cycle = collections.defaultdict(collections.Counter)
    n = 0
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            c, k, p, i, a = (int(line[0:16], 16), int(line[16:18], 16), int(line[18:22], 16),
                             int(line[22:34], 16), int(line[34:42], 16))
            if kinds is not None and k not in kinds:
                continue
            by_cycle[c][(k, p, i, a)] += 1
            n += 1
    return by_cycle, n


def show(e):
    k, p, i, a = e
    lvl, y, x = i >> 40, (i >> 20) & 0xFFFFF, i & 0xFFFFF
    return f"{NAMES.get(k, k)} part {p} item L{lvl}({x},{y}) arg {a}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("events")
    ap.add_argument("rtl_events")
    ap.add_argument("--kinds", choices=["all", "items"], default="all")
    a = ap.parse_args()
    kinds = None if a.kinds == "all" else {1, 2}
    m, nm = load(a.events, kinds)
    r, nr = load(a.rtl_events, kinds)
    for c in sorted(set(m) | set(r)):
        if m.get(c) != r.get(c):
            only_m = (m.get(c, collections.Counter()) - r.get(c, collections.Counter()))
            only_r = (r.get(c, collections.Counter()) - m.get(c, collections.Counter()))
            print(f"first disagreement at cycle {c}:")
            for e in sorted(only_m):
                print(f"  model only: {show(e)}")
            for e in sorted(only_r):
                print(f"  rtl only:   {show(e)}")
            sys.exit(1)
    print(f"equal: {nm} events")


if __name__ == "__main__":
    main()
