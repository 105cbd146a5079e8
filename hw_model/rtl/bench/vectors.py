"""A vector set as the benches read it: manifest.json, the stimulus and response hex
files of one unit, and every field by its name (offset, width, format from the manifest;
no offset is written down here)."""

import json
import os
import tomllib

ROUND = {"trn": 0, "rnd": 1, "rnd_conv": 2}


class Word:
    """One file's word layout: fields by name."""

    def __init__(self, info):
        self.info = info
        self.fields = {f["name"]: f for f in info["fields"]}
        self.bits = info["word_bits"]

    def has(self, name):
        return name in self.fields

    def width(self, name):
        return self.fields[name]["width"]

    def format(self, name):
        return self.fields[name]["format"]

    def get(self, word, name):
        f = self.fields[name]
        return (word >> f["offset"]) & ((1 << f["width"]) - 1)

    def names(self):
        return [f["name"] for f in self.info["fields"]]


def format_params(fmt, prefix=""):
    """A manifest format as RTL parameters: W, FRAC, SIGNED, ROUND, OVERFLOW (prefixed)."""
    return {
        f"{prefix}W": fmt["bits"],
        f"{prefix}FRAC": fmt["frac"],
        f"{prefix}SIGNED": int(fmt["signed"]),
        f"{prefix}ROUND": ROUND[fmt["round"]],
        f"{prefix}OVERFLOW": int(fmt["overflow"] == "sat"),
    }


def toml_format(spec):
    """A `{ bits, frac, ... }` table of a hardware configuration as a manifest format."""
    return {
        "bits": spec["bits"],
        "frac": spec["frac"],
        "signed": spec.get("signed", True),
        "round": spec.get("round", "trn"),
        "overflow": spec.get("overflow", "wrap"),
    }


class VectorSet:
    """DIR/manifest.json and the files it names."""

    def __init__(self, directory):
        self.dir = directory
        with open(os.path.join(directory, "manifest.json")) as fh:
            self.manifest = json.load(fh)
        self.units = self.manifest.get("units", {})
        text = self.manifest.get("config", {}).get("text", "")
        try:
            self.config = tomllib.loads(text) if text else {}
        except tomllib.TOMLDecodeError:
            self.config = {}

    def entry(self, unit):
        return self.units[unit]

    def stimulus(self, unit):
        return Word(self.units[unit]["stimulus"])

    def response(self, unit):
        return Word(self.units[unit]["response"])

    def lines(self, unit, which):
        """The words of `which` ("stimulus" or "response") as integers."""
        path = os.path.join(self.dir, self.units[unit][which]["file"])
        with open(path) as fh:
            return [int(l, 16) for l in (s.strip() for s in fh) if l]

    def path(self, name):
        return os.path.join(self.dir, name)

    def timing(self, unit):
        """(latency, interval) of `unit` in the configuration, (1, 1) when absent."""
        t = self.config.get("units", {}).get(unit, {})
        return int(t.get("latency", 1)), int(t.get("interval", 1))
