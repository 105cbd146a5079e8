"""Bench of units/envelope_tester.v: every transaction through the handshake, the upper
bound and the cull bit compared."""

import cocotb

import coefs
import harness


def stimulus(vs, unit, w, word):
    return {"in_coefs": coefs.pack(w, word), "in_r": w.get(word, "r"),
            "in_tight": w.get(word, "tight")}


def observe(dut, rsp):
    return {"outside": int(dut.out_outside.value), "upper": int(dut.out_upper.value)}


def label(vs, unit, w, word):
    return " (tight)" if w.get(word, "tight") else " (paper)"


@cocotb.test()
async def vectors(dut):
    unit, vs, _ = harness.env()
    await harness.run(dut, stimulus, observe, label, vs.timing("envelope_tester"))
