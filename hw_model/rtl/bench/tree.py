"""The node fields of the perturbation max and binary-depth units (nodes, mask,
parent<k>, node<k>_a11 ..) as the RTL's buses, for an instance of NMAX nodes (at least
the manifest's mask width: the benches round a tree up to 4 nodes or the next power of
two so that scenes share builds; the slots beyond the tree are zero)."""

import coefs


def nmax_of(word):
    """The RTL's NMAX for a word whose mask field has `n` bits: 1 for a lone quadric,
    else 4 or the next power of two."""
    n = word.width("mask")
    if n == 1:
        return 1
    m = 4
    while m < n:
        m *= 2
    return m


def params(word):
    nmax = nmax_of(word)
    return {"NMAX": nmax, "NB": nmax.bit_length(),
            "PB": word.width("parent1") if word.has("parent1") else 1}


def ports(word, value):
    """in_nodes, in_mask, in_parents, in_coefs of a stimulus word."""
    n = word.width("mask")
    nmax = nmax_of(word)
    pb = word.width("parent1") if word.has("parent1") else 1
    w = word.width("node0_a11")
    parents = 0
    for k in range(1, n):
        parents |= word.get(value, f"parent{k}") << (k * pb)
    bus = 0
    for k in range(n):
        bus |= coefs.pack(word, value, f"node{k}_") << (k * 10 * w)
    assert nmax >= n
    return {
        "in_nodes": word.get(value, "nodes"),
        "in_mask": word.get(value, "mask"),
        "in_parents": parents,
        "in_coefs": bus,
    }
