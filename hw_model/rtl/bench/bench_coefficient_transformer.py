"""Bench of units/coefficient_transformer.v: every transaction of the vector set through
the handshake, every response coefficient compared."""

import cocotb

import coefs
import harness


def stimulus(vs, unit, w, word):
    return {"in_coefs": coefs.pack(w, word), "in_i": w.get(word, "i"), "in_j": w.get(word, "j")}


def observe(dut, rsp):
    return coefs.unpack(int(dut.out_coefs.value), rsp.width("a11"))


def label(vs, unit, w, word):
    return (f" (level {w.get(word, 'level')}, tile {w.get(word, 'tx')},{w.get(word, 'ty')}, "
            f"child {w.get(word, 'i')}{w.get(word, 'j')})")


@cocotb.test()
async def vectors(dut):
    unit, vs, _ = harness.env()
    await harness.run(dut, stimulus, observe, label, vs.timing("coefficient_transformer"))
