"""Bench of units/binary_depth.v: every depth search through the handshake, the found
flag and both leaf cells compared."""

import cocotb

import harness
import tree


def stimulus(vs, unit, w, word):
    p = tree.ports(w, word)
    p.update({
        "in_within": w.get(word, "within") if w.has("within") else 0,
        "in_tight": w.get(word, "tight"),
        "in_levels": w.get(word, "levels"),
        "in_leaf_lo": w.get(word, "leaf_lo"),
        "in_leaf_hi": w.get(word, "leaf_hi"),
    })
    return p


def observe(dut, rsp):
    return {"found": int(dut.out_found.value), "first": int(dut.out_first.value),
            "last": int(dut.out_last.value)}


def label(vs, unit, w, word):
    kind = ""
    if w.has("tile") and w.get(word, "tile"):
        kind = ", tile"
    elif w.has("within") and w.get(word, "within"):
        kind = ", within"
    return (f" (pixel {w.get(word, 'px')},{w.get(word, 'py')}{kind}, leaves "
            f"{w.get(word, 'leaf_lo')}..{w.get(word, 'leaf_hi')})")


@cocotb.test()
async def vectors(dut):
    await harness.run(dut, stimulus, observe, label)
