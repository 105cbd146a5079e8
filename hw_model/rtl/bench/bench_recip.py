"""Bench of funits/recip_unit.v: every operand through the handshake, the result word
compared."""

import cocotb

import harness


def stimulus(vs, unit, w, word):
    return {"in_x": w.get(word, "x")}


def observe(dut, rsp):
    return {"recip": int(dut.out_recip.value)}


def label(vs, unit, w, word):
    return f" (x = {w.get(word, 'x'):x})"


@cocotb.test()
async def vectors(dut):
    await harness.run(dut, stimulus, observe, label)
