#!/usr/bin/env python3
"""Prints the README's performance tables from `polyopt bench --json --target opencl,c --threads 2`.

Usage: python3 scripts/bench_table.py [build/polyopt] [lens.json ...]
(default lenses: the double Gauss, the Cooke triplet and the Tessar of lenses/).
Compile times: median of 5 runs; throughputs: median of 5 kernel runs over 1,000,000 rays at
degree 5; one-thread CPU figures per second of the thread's CPU time, two-thread ones by the
wall clock. The polynomial kernels: PREFIX_trace_rays (one work item per ray) and the lanes
kernels PREFIX_trace_rays_lanes and PREFIX_trace_soa (16 rays per work item on vector types); the
double Gauss's also at degree 9. The roofline table: each kernel's operations and bytes per ray, its bound from the
peaks measured by bench's calibration kernels, and the fraction of it reached.
"""
import json, os, subprocess, sys

args = sys.argv[1:]
binary = args.pop(0) if args and not args[0].endswith(".json") else "build/polyopt"
root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
lenses = args or [os.path.join(root, "lenses", f) for f in
                  ("double_gauss_50mm.json", "cooke_triplet.json", "tessar.json")]

def bench(path, *extra):
    out = subprocess.run([binary, "bench", path, "--json", "--target", "opencl,c", "--threads", "2", *extra],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout)

results = [bench(p) for p in lenses]
degree9 = bench(lenses[0], "--degree", "9", "--max-degree", "3")
spectral = bench(lenses[0], "--spectral", "--max-degree", "15", "--repeat", "3", "--rays", "200000")

def compile_ms(r, degree):
    return next(row for row in r["compile"] if row["degree"] == degree)

def rate(v):
    return f"{v / 1e6:.1f} M rays/s"

names = [r["lens"] for r in results]
print("| | " + " | ".join(names) + " |")
print("|---|" + "---|" * len(names))
rows = [
    ("compile, degree 5, 4 variables", lambda r: f"{compile_ms(r, 5)['compile_ms']:.2f} ms"),
    ("compile, degree 11, 4 variables", lambda r: f"{compile_ms(r, 11)['compile_ms']:.1f} ms"),
    ("exact tracer kernel, double", lambda r: rate(r["exact_kernel_double"]["rays_per_second"])),
    ("exact tracer kernel, float", lambda r: rate(r["exact_kernel_float"]["rays_per_second"])),
    ("polynomial kernel, float", lambda r: rate(r["polynomial_kernel_float"]["rays_per_second"])),
    ("polynomial kernel on vectors of 16 rays, interleaved (trace_rays_lanes)",
     lambda r: rate(r["polynomial_kernel_float_lanes"]["rays_per_second"])),
    ("polynomial kernel on vectors of 16 rays, SoA (trace_soa)",
     lambda r: rate(r["polynomial_kernel_float_soa"]["rays_per_second"])),
    ("polynomial / exact (double, float)", lambda r: f"{r['speedup_vs_exact_double']:.1f}x, {r['speedup_vs_exact_float']:.1f}x"),
    ("CPU BatchEvaluator, one thread", lambda r: rate(r["cpu_evaluate"]["rays_per_second"])),
    ("CPU BatchEvaluator, two threads (wall clock)", lambda r: f"{rate(r['cpu_evaluate_threads']['rays_per_second'])}, "
                                                             f"{r['cpu_evaluate_threads']['scaling']:.2f}x one"),
    ("C target, float, one thread", lambda r: rate(r["c_target_float"]["rays_per_second"])),
    ("CPU exact tracer, one thread", lambda r: rate(r["cpu_exact_tracer"]["rays_per_second"])),
]
for label, f in rows:
    print(f"| {label} | " + " | ".join(f(r) for r in results) + " |")

kernels = [
    ("polynomial kernel, float", "polynomial_kernel_float"),
    ("polynomial kernel, vectors of 16, interleaved", "polynomial_kernel_float_lanes"),
    ("polynomial kernel, vectors of 16, SoA", "polynomial_kernel_float_soa"),
    ("exact tracer kernel, double (estimated ops)", "exact_kernel_double"),
    ("exact tracer kernel, float (estimated ops)", "exact_kernel_float"),
    ("CPU BatchEvaluator, one thread", "cpu_evaluate"),
    ("CPU BatchEvaluator, two threads", "cpu_evaluate_threads"),
    ("C target, float, one thread", "c_target_float"),
]

def roofline(k):
    return (f"{k['fma_per_ray']:.0f} + {k['other_flops_per_ray']:.0f} + {k['sqrt_div_per_ray']:.0f}, "
            f"{k['bytes_per_ray']:.0f} B: {rate(k['roofline_rays_per_second'])} ({k['roofline_limit']}), "
            f"{100 * k['roofline_fraction']:.0f} %")

print("\nRoofline per ray (multiply-adds + other flops + square roots and divisions, bytes: bound, "
      "fraction reached):\n")
print("| | " + " | ".join(names) + " |")
print("|---|" + "---|" * len(names))
for label, key in kernels:
    print(f"| {label} | " + " | ".join(roofline(r[key]) for r in results) + " |")
print(f"\n{degree9['lens']} at degree {degree9['degree']}:\n")
print("| | rays/s | roofline |")
print("|---|---|---|")
for label, key in kernels[:3]:
    print(f"| {label} | {rate(degree9[key]['rays_per_second'])} | {roofline(degree9[key])} |")
print("\nMeasured peaks (bench's calibration kernels, best of 5):\n")
print("| | multiply-adds/s | divisions/s | bytes/s |")
print("|---|---|---|---|")
for name, p in results[0]["device_peak"].items():
    print(f"| {name} | {p['fma_per_second']:.3g} | {p['divisions_per_second']:.3g} | {p['bytes_per_second']:.3g} |")

s11, s15 = compile_ms(spectral, 11), compile_ms(spectral, 15)
print(f"\n{spectral['lens']}, 5 variables: degree 11 in {s11['compile_ms']:.1f} ms, degree 15 in "
      f"{s15['compile_ms']:.0f} ms (peak memory {s15['peak_rss_mb']:.0f} MB). Device: {results[0]['device']}.")
