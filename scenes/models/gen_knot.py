#!/usr/bin/env python3
"""Write knot.obj: a (2,3) torus knot (the trefoil) as one closed OBJ polyline of N
vertices, as a curve exporter writes one (vertices, then a line referring to them).
Run from this directory: python3 gen_knot.py > knot.obj"""
import math

N = 36

print("# (2,3) torus knot: one closed polyline")
print("# written by scenes/models/gen_knot.py")
print("o knot")
for k in range(N):
    t = 2 * math.pi * k / N
    r = 2 + math.cos(3 * t)
    print("v %.6f %.6f %.6f" % (r * math.cos(2 * t), r * math.sin(2 * t), -math.sin(3 * t)))
print("g knot_line")
print("l " + " ".join(str(k + 1) for k in range(N)) + " 1")
