"""The cocotb side every bench shares: clock and reset, a driver that offers each
stimulus on in_* with random gaps, a monitor that takes results on out_* under random
back-pressure (both seeded), and the closing line "N passed, M failed".

A bench module gives `stimulus(vs, unit, word) -> {port: value}` and
`observe(dut, rsp) -> {field: value}`; `run(dut, ...)` does the rest. The unit, the
vector directory, the seed and the summary file come from the environment
(BENCH_UNIT, BENCH_VECTORS, BENCH_SEED, BENCH_SUMMARY) that scripts/run_bench.py sets.
"""

import json
import os
import random
import time

import cocotb
from cocotb.clock import Clock
from cocotb.triggers import First, ReadOnly, RisingEdge, Timer
from cocotb.utils import get_sim_time

from vectors import VectorSet

SHOW = 10  # mismatches printed in full


def env():
    unit = os.environ["BENCH_UNIT"]
    vs = VectorSet(os.environ["BENCH_VECTORS"])
    seed = int(os.environ.get("BENCH_SEED", "1"))
    return unit, vs, seed


async def run(dut, stimulus, observe, label=None, timing=None):
    """Drive every transaction of the unit through the handshake and compare every
    response field. `timing` (latency, interval) adds the handshake's promise as a
    check: no result before LATENCY cycles, no two inputs closer than INTERVAL."""
    unit, vs, seed = env()
    stim_w, rsp_w = vs.stimulus(unit), vs.response(unit)
    stim, resp = vs.lines(unit, "stimulus"), vs.lines(unit, "response")
    n = vs.entry(unit)["count"]
    rng = random.Random(seed)
    p_ready = float(os.environ.get("BENCH_READY", "0.7"))
    p_valid = float(os.environ.get("BENCH_VALID", "0.8"))

    period = 10
    cocotb.start_soon(Clock(dut.clk, period, unit="ns").start())
    dut.rst.value = 1
    dut.in_valid.value = 0
    dut.out_ready.value = 0
    for _ in range(3):
        await RisingEdge(dut.clk)
    dut.rst.value = 0

    passed = failed = 0
    problems = []
    sent = got = 0
    cycle = 0
    sent_at = []
    last_in = None
    t0 = time.perf_counter()
    offering = False

    def offer():
        nonlocal offering
        if sent < n and rng.random() < p_valid:
            for port, v in stimulus(vs, unit, stim_w, stim[sent]).items():
                getattr(dut, port).value = v
            dut.in_valid.value = 1
            offering = True
        else:
            dut.in_valid.value = 0
            offering = False

    offer()
    dut.out_ready.value = int(rng.random() < p_ready)
    limit = 200000 + 20000 * n  # cycles: a hung unit fails instead of running forever
    while got < n and cycle < limit:
        await ReadOnly()
        in_ready = int(dut.in_ready.value) == 1
        out_valid = int(dut.out_valid.value) == 1
        if offering and not in_ready and not out_valid:
            # Busy on its own (a sequential unit's search): nothing moves until it is
            # ready or has a result, so wait for that instead of every clock.
            await First(RisingEdge(dut.in_ready), RisingEdge(dut.out_valid),
                        Timer(period * 100000, unit="ns"))
            cycle = int(get_sim_time(unit="ns")) // period
            continue
        take_in = offering and in_ready
        take_out = out_valid and int(dut.out_ready.value) == 1
        result = observe(dut, rsp_w) if take_out else None
        await RisingEdge(dut.clk)
        cycle = int(get_sim_time(unit="ns")) // period
        if take_in:
            if timing and last_in is not None and cycle - last_in < timing[1]:
                problems.append(f"transaction {sent}: taken {cycle - last_in} cycles after "
                                f"the previous one (INTERVAL {timing[1]})")
            last_in = cycle
            sent_at.append(cycle)
            sent += 1
        if result is not None:
            k = got
            got += 1
            if k >= sent:
                print(f"transaction {k}: a result before its input")
                failed += 1
                continue
            ok = True
            want = resp[k]
            for name in rsp_w.names():
                e = rsp_w.get(want, name)
                if result.get(name) != e:
                    if failed < SHOW:
                        what = label(vs, unit, stim_w, stim[k]) if label else ""
                        print(f"transaction {k}{what}: {name} = {result.get(name, 0):x}, "
                              f"expected {e:x}")
                    ok = False
                    break
            if timing and cycle - sent_at[k] < timing[0]:
                if failed < SHOW:
                    print(f"transaction {k}: result after {cycle - sent_at[k]} cycles "
                          f"(LATENCY {timing[0]})")
                ok = False
            if ok:
                passed += 1
            else:
                failed += 1
        offer_next = not offering or take_in
        if offer_next:
            offer()
        dut.out_ready.value = int(rng.random() < p_ready)
    wall = time.perf_counter() - t0
    for p in problems[:SHOW]:
        print(p)
    failed += n - got  # never answered
    if got < n:
        print(f"{n - got} transactions unanswered after {cycle} cycles")
    failed += len(problems)
    line = f"{passed} passed, {failed} failed"
    print(line)
    summary = os.environ.get("BENCH_SUMMARY")
    if summary:
        with open(summary, "w") as fh:
            json.dump({"unit": unit, "passed": passed,
                       "failed": failed,
                       "cycles": cycle, "seconds": wall, "line": line}, fh)
    assert failed == 0, line


async def run_comb(dut, stimulus, observe, label=None):
    """The same comparison for a combinational module of lib/ or units/ (no clock, no
    handshake): apply each stimulus, let it settle, compare every response field."""
    unit, vs, _ = env()
    stim_w, rsp_w = vs.stimulus(unit), vs.response(unit)
    stim, resp = vs.lines(unit, "stimulus"), vs.lines(unit, "response")
    n = vs.entry(unit)["count"]
    passed = failed = 0
    t0 = time.perf_counter()
    for k in range(n):
        for port, v in stimulus(vs, unit, stim_w, stim[k]).items():
            getattr(dut, port).value = v
        await Timer(1, unit="ns")
        result = observe(dut, rsp_w)
        ok = True
        for name in rsp_w.names():
            e = rsp_w.get(resp[k], name)
            if result.get(name) != e:
                if failed < SHOW:
                    what = label(vs, unit, stim_w, stim[k]) if label else ""
                    print(f"transaction {k}{what}: {name} = {result.get(name, 0):x}, "
                          f"expected {e:x}")
                ok = False
                break
        if ok:
            passed += 1
        else:
            failed += 1
    wall = time.perf_counter() - t0
    line = f"{passed} passed, {failed} failed"
    print(line)
    summary = os.environ.get("BENCH_SUMMARY")
    if summary:
        with open(summary, "w") as fh:
            json.dump({"unit": unit, "passed": passed, "failed": failed, "cycles": n,
                       "seconds": wall, "line": line}, fh)
    assert failed == 0, line
