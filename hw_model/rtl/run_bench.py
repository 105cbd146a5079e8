#!/usr/bin/env python3
"""Entry point of the reference RTL benches: `python3 hw_model/rtl/run_bench.py DIR [UNIT ...]`.
scripts/run_bench.py says what it does."""

import os
import runpy
import sys

sys.argv[0] = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scripts", "run_bench.py")
runpy.run_path(sys.argv[0], run_name="__main__")
