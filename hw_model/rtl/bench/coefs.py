"""Coefficient buses: the ten coefficients of one quadric, a11 in the most significant
word (the RTL's bus order), from fields named `<prefix>a11` .. `<prefix>a44`."""

NAMES = ("a11", "a22", "a33", "a12", "a13", "a23", "a14", "a24", "a34", "a44")


def pack(word, value, prefix=""):
    """The bus of the fields `<prefix>a11` .. of a stimulus or response word."""
    out = 0
    for n in NAMES:
        w = word.width(prefix + n)
        out = (out << w) | word.get(value, prefix + n)
    return out


def unpack(bus, w, prefix=""):
    """The fields of a bus of W-bit coefficients."""
    out = {}
    for k, n in enumerate(NAMES):
        out[prefix + n] = (bus >> ((9 - k) * w)) & ((1 << w) - 1)
    return out
