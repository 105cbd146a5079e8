"""Bench of units/perturbation_max.v: every shell's tree through the handshake, R and the
new live mask compared."""

import cocotb

import harness
import tree


def stimulus(vs, unit, w, word):
    p = tree.ports(w, word)
    p["in_tight"] = w.get(word, "tight")
    return p


def observe(dut, rsp):
    return {"r": int(dut.out_r.value), "mask": int(dut.out_mask.value)}


def label(vs, unit, w, word):
    return f" ({w.get(word, 'nodes')} nodes, mask {w.get(word, 'mask'):x})"


@cocotb.test()
async def vectors(dut):
    await harness.run(dut, stimulus, observe, label)
