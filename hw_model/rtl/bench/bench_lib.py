"""Bench of the combinational building blocks (lib/fx_add.v, lib/fx_mul.v,
lib/fx_cast.v, units/depth_step.v) on vectors of tests/rtl_lib.rs: the manifest entry's
`function` names the module; every result word compared."""

import cocotb

import coefs
import harness


def stimulus(vs, unit, w, word):
    f = vs.entry(unit)["function"]
    if f == "depth_step":
        return {"pa": coefs.pack(w, word), "k_pos": w.get(word, "k")}
    if f == "fx_cast":
        return {"x": w.get(word, "x")}
    return {"x": w.get(word, "x"), "y": w.get(word, "y")}


def observe(dut, rsp):
    if rsp.has("a11"):
        return coefs.unpack(int(dut.ch.value), rsp.width("a11"))
    return {"q": int(dut.q.value)}


def label(vs, unit, w, word):
    return " (" + ", ".join(f"{n} = {w.get(word, n):x}" for n in w.names()[:2]) + ")"


@cocotb.test()
async def vectors(dut):
    await harness.run_comb(dut, stimulus, observe, label)
