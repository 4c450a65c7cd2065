#!/usr/bin/env python3
"""Prints the README's fit table: for every corpus lens with a "fit" entry in lenses/regression.json,
the best Taylor expansion (degrees 3..11) beside the fit at its configured degree.

Usage: python3 scripts/fit_table.py [build/polyopt] [--rays N] [LENS.json ...]
(with lens names, only their rows: for updating the rows of the lenses a change affects)
Errors are `polyopt validate` (float kernel against the exact tracer kernel, PoCL, the standard
rays, which are not training rays); the fit time and the kernels' rays per second are
`polyopt bench --fit` on 1,000,000 rays, the median of 3 runs: the fit's one-ray kernel
(PREFIX_trace_rays), its lanes kernel (PREFIX_trace_rays_lanes, 16 rays per work item, the same
interleaved layout) and the exact tracer kernel, all in float.
"""
import json, os, subprocess, sys

from regression_options import compile_flags

args = sys.argv[1:]
binary = args.pop(0) if args and not args[0].startswith("--") else "build/polyopt"
only = {a for a in args if a.endswith(".json")}
extra = [a for a in args if not a.endswith(".json")]
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
config = json.load(open(os.path.join(root, "lenses", "regression.json")))


def run(*cmd):
    out = subprocess.run([binary, *cmd], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: {out.stderr.strip()}")
    return json.loads(out.stdout)


def zones(j):
    return (j["field_0_80"]["rms_position_error_um"], j["zones"]["80-100%"]["rms_position_error_um"],
            j["p99_position_error_um"])


print("| lens | best Taylor: degree, terms, RMS 0-80 % / 80-100 % / p99 (um) | fit: degree, terms, RMS 0-80 % / "
      "80-100 % / p99 (um) | vignetting agreement (fit) | fit time | kernel rays/s (fit one-ray; fit lanes; exact) |")
print("|---|---|---|---|---|---|")
for name, entry in config["lenses"].items():
    if "fit" not in entry or (only and name not in only):
        continue
    path = os.path.join(root, "lenses", name)
    best = None
    for d in [3, 5, 7, 9, 11]:
        j = run("validate", path, "--degree", str(d), "--json", *extra)
        if best is None or j["field_0_80"]["rms_position_error_um"] < best[1]["field_0_80"]["rms_position_error_um"]:
            best = (d, j)
    degree = entry["fit"]["degree"]
    options = compile_flags(entry["fit"])
    fit = run("validate", path, "--fit", "--degree", str(degree), *options, "--json", *extra)
    bench = run("bench", path, "--fit", "--degree", str(degree), *options, "--rays", "1000000", "--repeat", "3",
                "--json")
    t, f = zones(best[1]), zones(fit)
    print(f"| {name} | {best[0]}, {best[1]['terms']}, {t[0]:.3g} / {t[1]:.3g} / {t[2]:.3g} "
          f"| {degree}, {fit['terms']}, {f[0]:.3g} / {f[1]:.3g} / {f[2]:.3g} "
          f"| {100 * fit['vignetting_agreement']:.2f} % | {bench['fit_ms'] / 1000:.1f} s "
          f"| {bench['polynomial_kernel_float']['rays_per_second'] / 1e6:.1f} M; "
          f"{bench['polynomial_kernel_float_lanes']['rays_per_second'] / 1e6:.1f} M; "
          f"{bench['exact_kernel_float']['rays_per_second'] / 1e6:.1f} M |")
    sys.stdout.flush()
