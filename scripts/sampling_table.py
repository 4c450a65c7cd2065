#!/usr/bin/env python3
"""Aperture sampling through the polynomials against the exact aiming, with `polyopt sample`.

For each lens: sensor points at 0, 50, 70 and 90 % of the half-diagonal (along x, y and the
diagonal), each with stop points on a 16 x 16 grid clipped to the unit disc plus rings at 0.98 and
0.999; prints the convergence rate over the points the exact aiming solves, the Newton steps, the
largest difference of the rays found, and the relative illumination (mean weight per sensor point
over the on-axis one) of both, with their largest ratio. Usage:
    scripts/sampling_table.py [build/polyopt]   (README "Rendering"; about a minute)
"""
import csv, io, math, subprocess, sys, tempfile, os

POLYOPT = sys.argv[1] if len(sys.argv) > 1 else "build/polyopt"
CASES = [("double_gauss_50mm.json", ["--degree", "7"]), ("double_gauss_50mm.json", ["--degree", "7", "--fstop", "4"]),
         ("cooke_triplet.json", ["--degree", "7"]), ("tessar.json", ["--degree", "7"]),
         ("wide_angle_28mm.json", ["--fit", "--degree", "9"]), ("double_gauss_50mm.json", ["--degree", "7", "--reverse"])]
SENSOR = {"double_gauss_50mm.json": (36, 24), "cooke_triplet.json": (36, 24), "tessar.json": (36, 24),
          "wide_angle_28mm.json": (36, 24)}


def points(w, h):
    uvs = []
    for i in range(16):
        for j in range(16):
            u, v = -1 + (i + 0.5) / 8, -1 + (j + 0.5) / 8
            if u * u + v * v <= 1:
                uvs.append((u, v))
    for ring in (0.98, 0.999):
        uvs += [(ring * math.cos(k * math.pi / 8), ring * math.sin(k * math.pi / 8)) for k in range(16)]
    sensors = [(0, 0)]
    for f in (0.5, 0.7, 0.9):
        sensors += [(f * w / 2, 0), (0, -f * h / 2), (f * w / 2, f * h / 2)]
    return [(s, uv) for s in sensors for uv in uvs], sensors


def run(lens, options, path, exact):
    args = [POLYOPT, "sample", "lenses/" + lens, path] + options + (["--exact"] if exact else [])
    return list(csv.DictReader(io.StringIO(subprocess.run(args, check=True, capture_output=True, text=True).stdout)))


print("| lens | options | exact solutions | converged | Newton steps (mean) | max ray difference | relative illumination at 90 % (poly / exact) | worst RI ratio |")
print("|---|---|---|---|---|---|---|---|")
for lens, options in CASES:
    pts, sensors = points(*SENSOR[lens])
    with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as f:
        f.write("x,y,u,v\n" + "".join(f"{s[0]},{s[1]},{uv[0]},{uv[1]}\n" for s, uv in pts))
        path = f.name
    try:
        poly, exact = run(lens, options, path, False), run(lens, options, path, True)
    finally:
        os.unlink(path)
    solved = converged = steps = 0
    max_diff = 0.0
    weight = {s: [0.0, 0.0] for s in sensors}
    for (s, uv), p, e in zip(pts, poly, exact):
        weight[s][0] += float(p["weight"])
        weight[s][1] += float(e["weight"])
        if e["valid"] != "1":
            continue
        solved += 1
        if p["reason"] != "no-convergence":
            converged += 1
        if p["valid"] == "1":
            steps += int(p["iterations"])
            max_diff = max(max_diff, max(abs(float(p[k]) - float(e[k])) for k in ("x", "y", "dx", "dy")))
    centre = weight[(0, 0)]
    ratios = [(w[0] / centre[0]) / (w[1] / centre[1]) for s, w in weight.items() if w[1] > 0]
    corner = weight[sensors[-1]]
    print(f"| {lens} | {' '.join(options)} | {solved} | {100 * converged / solved:.2f} % | {steps / max(1, converged):.2f} | "
          f"{max_diff:.2g} | {corner[0] / centre[0]:.4f} / {corner[1] / centre[1]:.4f} | "
          f"{max(abs(r - 1) for r in ratios) * 100:.2f} % |")
