"""Bench of funits/atan2_unit.v: every operand pair through the handshake, the angle
compared."""

import cocotb

import harness


def stimulus(vs, unit, w, word):
    return {"in_y": w.get(word, "y"), "in_x": w.get(word, "x")}


def observe(dut, rsp):
    return {"atan2": int(dut.out_atan2.value)}


def label(vs, unit, w, word):
    return f" (y = {w.get(word, 'y'):x}, x = {w.get(word, 'x'):x})"


@cocotb.test()
async def vectors(dut):
    await harness.run(dut, stimulus, observe, label)
