#!/usr/bin/env python3
"""Measures every run of the corpus regression (lenses/regression.json) with `polyopt validate
--json` (float kernel on PoCL) and prints each run's limits: 25 % above the measured values, and
the exact ray count. With --write it rewrites lenses/regression.json in place.

The runs of a lens entry: the Taylor expansion at the entry's "degree"; "fit" (compile --fit);
"spectral" (Taylor, wavelength as fifth variable, rays at 400-700 nm); "reverse" (Taylor, image to
object). Each run has its own "degree".

    python3 scripts/regression_limits.py build/polyopt [--write] [--only taylor|fit|spectral|reverse] [LENS.json ...]
"""
import json
import math
import os
import subprocess
import sys

from regression_options import compile_flags

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
argv = sys.argv[1:]
only_kind = None
if "--only" in argv:
    i = argv.index("--only")
    only_kind = argv[i + 1]
    del argv[i:i + 2]
args = [a for a in argv if not a.startswith("--")]
if not args:
    sys.exit(__doc__)
binary, only = args[0], set(args[1:])
path = os.path.join(root, "lenses", "regression.json")
config = json.load(open(path))

FLAGS = {"taylor": [], "fit": ["--fit"], "spectral": ["--spectral"], "reverse": ["--reverse"]}


def limit(value):
    """25 % above the measured value, to three significant digits, rounded up."""
    v = 1.25 * value
    if v <= 0:
        return 0.0
    scale = 10 ** (math.floor(math.log10(v)) - 2)
    return float(f"{math.ceil(v / scale) * scale:.3g}")


def measure(name, kind, run):
    out = subprocess.run([binary, "validate", os.path.join(root, "lenses", name), *FLAGS[kind], "--degree",
                          str(run["degree"]), *compile_flags(run), "--rays", str(config["rays"]), "--json"],
                         check=True, capture_output=True, text=True).stdout
    j = json.loads(out)
    run["rays"] = j["rays"]
    run["max_rms_80_um"] = limit(j["field_0_80"]["rms_position_error_um"])
    run["max_rms_100_um"] = limit(j["zones"]["80-100%"]["rms_position_error_um"])
    run["max_p99_um"] = limit(j["p99_position_error_um"])
    run["max_rms_direction"] = limit(j["rms_direction_error"])
    run["max_transmittance_error"] = limit(j["max_transmittance_error"])
    run.setdefault("min_vignetting_agreement", 0.995)


for name, entry in config["lenses"].items():
    if only and name not in only:
        continue
    for kind in FLAGS:
        if only_kind and kind != only_kind:
            continue
        run = entry if kind == "taylor" else entry.get(kind)
        if run is None or "degree" not in run:
            continue
        measure(name, kind, run)
        shown = {k: v for k, v in run.items() if not isinstance(v, dict)}
        print(f"{name} {kind}: {json.dumps(shown)}", flush=True)

if "--write" in argv:
    with open(path, "w") as f:
        json.dump(config, f, indent=2)
        f.write("\n")
