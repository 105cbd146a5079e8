"""Bench of funits/sqrt_unit.v: every operand through the handshake, both results
(sqrt, rsqrt) compared."""

import cocotb

import harness


def stimulus(vs, unit, w, word):
    return {"in_x": w.get(word, "x")}


def observe(dut, rsp):
    return {"sqrt": int(dut.out_sqrt.value), "rsqrt": int(dut.out_rsqrt.value)}


def label(vs, unit, w, word):
    return f" (x = {w.get(word, 'x'):x})"


@cocotb.test()
async def vectors(dut):
    await harness.run(dut, stimulus, observe, label)
