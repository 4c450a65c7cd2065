#!/usr/bin/env python3
"""Measures every corpus lens's fit at the degree of its "fit" entry in lenses/regression.json
(`polyopt validate --fit --json`, float kernel on PoCL) and prints the entries with limits 25 %
above the measured values, the exact ray count, and the configured degree. With --write it
rewrites the "fit" entries of lenses/regression.json in place.

    python3 scripts/fit_regression_limits.py build/polyopt [--write] [LENS.json ...]
"""
import json
import math
import os
import subprocess
import sys

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
args = [a for a in sys.argv[1:] if not a.startswith("--")]
if not args:
    sys.exit(__doc__)
binary, only = args[0], set(args[1:])
path = os.path.join(root, "lenses", "regression.json")
config = json.load(open(path))


def limit(value):
    """25 % above the measured value, to three significant digits, rounded up."""
    v = 1.25 * value
    if v <= 0:
        return 0.0
    scale = 10 ** (math.floor(math.log10(v)) - 2)
    return math.ceil(v / scale) * scale


for name, entry in config["lenses"].items():
    if "fit" not in entry or (only and name not in only):
        continue
    fit = entry["fit"]
    out = subprocess.run([binary, "validate", os.path.join(root, "lenses", name), "--fit", "--degree",
                          str(fit["degree"]), "--rays", str(config["rays"]), "--json"],
                         check=True, capture_output=True, text=True).stdout
    j = json.loads(out)
    fit["rays"] = j["rays"]
    fit["max_rms_80_um"] = float(f"{limit(j['field_0_80']['rms_position_error_um']):.3g}")
    fit["max_rms_100_um"] = float(f"{limit(j['zones']['80-100%']['rms_position_error_um']):.3g}")
    fit["max_p99_um"] = float(f"{limit(j['p99_position_error_um']):.3g}")
    fit["max_rms_direction"] = float(f"{limit(j['rms_direction_error']):.3g}")
    print(f"{name}: {json.dumps(fit)}", flush=True)

if "--write" in sys.argv:
    with open(path, "w") as f:
        json.dump(config, f, indent=2)
        f.write("\n")
