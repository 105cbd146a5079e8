"""The node fields of the perturbation max and binary-depth units (nodes, mask,
parent<k>, node<k>_a11 ..) as the RTL's buses, for an instance of NMAX nodes: the
largest tree of the vectors rounded up to 4 nodes or the next power of two, so that
scenes share builds."""

import coefs


def bucket(n):
    """The RTL's NMAX for trees of at most `n` nodes: 1 for lone quadrics, else 4 or the
    next power of two."""
    if n <= 1:
        return 1
    m = 4
    while m < n:
        m *= 2
    return m


def params(vs, unit):
    """NMAX, NB and PB of `unit`'s vectors: the largest `nodes` value the stimulus holds
    (not the width of `mask`, which may be wider than any tree), the parent field's
    width."""
    word = vs.stimulus(unit)
    most = max((word.get(v, "nodes") for v in vs.lines(unit, "stimulus")), default=1)
    nmax = bucket(min(most, word.width("mask")))
    return {"NMAX": nmax, "NB": nmax.bit_length(),
            "PB": word.width("parent1") if word.has("parent1") else 1}


def ports(word, value):
    """in_nodes, in_mask, in_parents, in_coefs of a stimulus word (the tree's own nodes;
    the RTL's slots beyond them stay zero)."""
    nodes = word.get(value, "nodes")
    pb = word.width("parent1") if word.has("parent1") else 1
    w = word.width("node0_a11")
    parents = 0
    for k in range(1, nodes):
        parents |= word.get(value, f"parent{k}") << (k * pb)
    bus = 0
    for k in range(nodes):
        bus |= coefs.pack(word, value, f"node{k}_") << (k * 10 * w)
    return {
        "in_nodes": nodes,
        "in_mask": word.get(value, "mask"),
        "in_parents": parents,
        "in_coefs": bus,
    }
