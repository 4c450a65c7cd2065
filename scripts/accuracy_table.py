#!/usr/bin/env python3
"""Prints the README's accuracy table: `polyopt validate` on every corpus lens at degrees 3..11.

Usage: python3 scripts/accuracy_table.py [build/polyopt] [--rays N] [--spectral] [LENS.json ...]
(with lens names, only their rows)
Each cell is the RMS image-plane position error (um) over 0-80 % of the field, float kernel
on the default OpenCL device (PoCL's CPU), against the exact tracer kernel on the same device.
"""
import glob, json, os, subprocess, sys

args = sys.argv[1:]
binary = args.pop(0) if args and not args[0].startswith("--") else "build/polyopt"
only = {a for a in args if a.endswith(".json")}
extra = [a for a in args if not a.endswith(".json")]
degrees = [3, 5, 7, 9, 11]
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
rows = []
print("| lens | " + " | ".join(f"degree {d}" for d in degrees) + " | lowest degree <= 2 um | vignetting agreement |")
print("|---|" + "---|" * (len(degrees) + 2))
for path in sorted(glob.glob(os.path.join(root, "lenses", "*.json"))):
    if path.endswith("regression.json") or (only and os.path.basename(path) not in only):
        continue
    cells, best, agreement = [], None, None
    for d in degrees:
        out = subprocess.run([binary, "validate", path, "--degree", str(d), "--json", *extra],
                             capture_output=True, text=True)
        if out.returncode != 0:
            cells.append("error")
            continue
        j = json.loads(out.stdout)
        rms = j["field_0_80"]["rms_position_error_um"]
        cells.append(f"{rms:.3g}")
        if best is None and rms <= 2.0:
            best = d
            agreement = j["vignetting_agreement"]
        if agreement is None and d == degrees[-1]:
            agreement = j["vignetting_agreement"]
    name = os.path.basename(path)
    reached = f"{best}" if best else f"not reached (best {min((float(c) for c in cells if c != 'error'), default=float('nan')):.3g} um)"
    print(f"| {name} | " + " | ".join(cells) + f" | {reached} | {100 * agreement:.1f} % |" if agreement is not None else f"| {name} | " + " | ".join(cells) + " | | |")
    sys.stdout.flush()
