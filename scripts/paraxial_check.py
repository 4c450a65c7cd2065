#!/usr/bin/env python3
"""Standalone paraxial checker for polyopt lens prescriptions (lenses/*.json).

For every lens file given on the command line (or every lenses/*.json when none is given) it
computes, with a paraxial y-nu trace at the lens's design wavelength and separately in the x and
y sections (a cylindrical surface has curvature only in its own section):

  * EFL, BFL (last vertex to paraxial focus for an object at infinity),
  * the image distance (last vertex to paraxial image) for the lens's object distance,
  * the f-number EFL / entrance-pupil diameter, the entrance pupil found from the stop by a
    paraxial trace,

and checks:

  * the required keys and their types, exactly one stop (a flat plane: no radius),
  * |EFL - focal_length_mm| <= 0.5 % (y section), and focal_length_x_mm for the x section,
  * that the last thickness puts the image plane at the paraxial image (both sections),
  * semi_diameter < |radius| / within the domain of the conic + asphere sag,
  * that adjacent surfaces do not cross inside the smaller rim (glass edge thickness > 0).

Warnings (not failures): the nominal f_number differs from the computed one by more than 10 %,
or the axial beam that fills the stop is clipped paraxially by another surface's rim.

One line per lens is printed (details follow with -v or on failure). The exit status is 1 if any
lens fails. Python 3 standard library only. See lenses/README.md and docs/conventions.md.
"""

import argparse
import glob
import json
import math
import os
import sys

DEFAULT_CATALOGS = []
REPO_CATALOG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src", "optics",
                            "glass_catalog.json")
CATALOG_ORDER = ["SCHOTT", "OHARA", "HOYA", "CDGM", "HIKARI", "SUMITA"]  # as polyopt resolves them

L_D, L_F, L_C = 0.5875618, 0.4861327, 0.6562725  # micrometres

EFL_TOL = 0.005          # relative
FOCUS_TOL = 0.002        # relative to |EFL|, plus FOCUS_ABS mm
FOCUS_ABS = 0.005
FNUM_WARN = 0.10

# "coating" and "absorption" change only the transmittance, which the paraxial check ignores.
SURFACE_KEYS = {"radius", "thickness", "material", "semi_diameter", "stop", "conic", "aspheric",
                "cylindrical", "reflect", "coating", "comment"}
LENS_KEYS = {"name", "source", "focal_length_mm", "focal_length_x_mm", "f_number",
             "wavelength_nm", "object_distance_mm", "sensor", "notes", "glass_catalogs", "absorption",
             "surfaces"}


class CheckError(Exception):
    pass


class NeedsCatalog(Exception):
    pass


# ----------------------------------------------------------------------------------------------
# Glass catalogue and indices

def lookup_key(name):
    """Upper case without blanks and underscores, as polyopt matches names ('-' still matters)."""
    return "".join(ch for ch in name if not ch.isspace() and ch != "_").upper()


def load_catalog(path):
    """Return {(CATALOG, NAME): entry} or None if the file cannot be read/understood."""
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, ValueError):
        return None
    if isinstance(data, dict) and "glasses" in data:
        glasses = data["glasses"]
    else:
        glasses = data
    entries = []
    if isinstance(glasses, list):
        entries = glasses
    elif isinstance(glasses, dict):  # {"CAT:NAME": {...}} or {"NAME": {...}}
        for key, g in glasses.items():
            if isinstance(g, dict):
                g = dict(g)
                if ":" in key:
                    g.setdefault("catalog", key.split(":", 1)[0])
                    g.setdefault("name", key.split(":", 1)[1])
                g.setdefault("name", key)
                entries.append(g)
    table = {}
    for g in entries:
        if not isinstance(g, dict):
            continue
        # Two layouts: the long keys (name, catalog, formula, coefficients) of the source
        # catalogue, and the short keys (n, m, f, c) of polyopt's own src/optics/glass_catalog.json
        # (scripts/build_glass_catalog.py).
        name = g.get("name", g.get("n"))
        maker = g.get("catalog", g.get("maker", g.get("m", "")))
        formula = g.get("formula", g.get("f"))
        coeffs = g.get("coefficients", g.get("coeffs", g.get("c")))
        if not isinstance(name, str) or formula not in ("sellmeier", "power_series") \
                or not isinstance(coeffs, list):
            continue
        key = (lookup_key(str(maker)), lookup_key(name))
        table.setdefault(key, {"formula": formula, "c": [float(x) for x in coeffs],
                               "catalog": maker, "name": name})
    if not table:
        return None
    return table


def catalog_index(entry, lam_um):
    c = entry["c"]
    L2 = lam_um * lam_um
    if entry["formula"] == "sellmeier":
        n2 = 1.0 + c[0]
        for i in range(1, len(c) - 1, 2):
            n2 += c[i] * L2 / (L2 - c[i + 1])
    else:
        n2 = c[0]
        for i in range(1, len(c) - 1, 2):
            n2 += c[i] * lam_um ** int(round(c[i + 1]))  # integer exponents, as polyopt
    return math.sqrt(n2)


def find_glass(catalog, name):
    key = lookup_key(name)
    if ":" in key:
        cat, gname = key.split(":", 1)
        return catalog.get((cat, gname))
    hits = [(k, v) for k, v in catalog.items() if k[1] == key]
    if not hits:
        return None

    def order(k):
        return CATALOG_ORDER.index(k[0]) if k[0] in CATALOG_ORDER else len(CATALOG_ORDER)
    hits.sort(key=lambda kv: (order(kv[0][0]), kv[0][0]))
    return hits[0][1]


def cauchy_index(nd, vd, lam_um):
    B = (nd - 1.0) / vd / (1.0 / L_F ** 2 - 1.0 / L_C ** 2)
    A = nd - B / L_D ** 2
    return A + B / (lam_um * lam_um)


def material_index(mat, lam_um, catalog, where):
    if mat is None or mat == "air" or (isinstance(mat, str) and mat.lower() == "air"):
        return 1.0
    if isinstance(mat, str):
        if catalog is None:
            raise NeedsCatalog(mat)
        g = find_glass(catalog, mat)
        if g is None:
            raise CheckError("%s: unknown glass %r" % (where, mat))
        return catalog_index(g, lam_um)
    if isinstance(mat, dict):
        if "n" in mat:
            n = mat["n"]
            if not isinstance(n, (int, float)) or n < 1.0:
                raise CheckError("%s: bad index n" % where)
            return float(n)
        if "nd" in mat and "vd" in mat:
            nd, vd = mat["nd"], mat["vd"]
            if not all(isinstance(v, (int, float)) for v in (nd, vd)) or nd < 1.0 or vd <= 0:
                raise CheckError("%s: bad nd/vd" % where)
            return cauchy_index(float(nd), float(vd), lam_um)
    raise CheckError("%s: bad material %r" % (where, mat))


# ----------------------------------------------------------------------------------------------
# Surfaces

def number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def validate(lens):
    errs = []
    if not isinstance(lens, dict):
        return ["top level is not an object"]
    for k in lens:
        if k not in LENS_KEYS:
            errs.append("unknown key %r" % k)
    if not isinstance(lens.get("name"), str) or not lens.get("name"):
        errs.append("missing/invalid 'name'")
    for k in ("focal_length_mm", "focal_length_x_mm", "f_number", "wavelength_nm"):
        if k in lens and (not number(lens[k]) or lens[k] <= 0):
            errs.append("invalid %r" % k)
    od = lens.get("object_distance_mm", "infinity")
    if not (od == "infinity" or (number(od) and od > 0)):
        errs.append("invalid 'object_distance_mm'")
    if "sensor" in lens:
        s = lens["sensor"]
        if not (isinstance(s, dict) and number(s.get("width_mm")) and number(s.get("height_mm"))
                and s["width_mm"] > 0 and s["height_mm"] > 0):
            errs.append("invalid 'sensor'")
    surfs = lens.get("surfaces")
    if not isinstance(surfs, list) or not surfs:
        errs.append("missing/empty 'surfaces'")
        return errs
    nstop = 0
    for i, s in enumerate(surfs):
        w = "surface %d" % i
        if not isinstance(s, dict):
            errs.append("%s: not an object" % w)
            continue
        for k in s:
            if k not in SURFACE_KEYS:
                errs.append("%s: unknown key %r" % (w, k))
        if not number(s.get("thickness")):
            errs.append("%s: missing/invalid thickness" % w)
        if not number(s.get("semi_diameter")) or s.get("semi_diameter", 0) <= 0:
            errs.append("%s: missing/invalid semi_diameter" % w)
        if s.get("stop", False) is True:
            nstop += 1
            if s.get("radius", 0) not in (0, 0.0) or "conic" in s or "aspheric" in s \
                    or "cylindrical" in s or s.get("reflect"):
                errs.append("%s: the stop must be a flat plane" % w)
        elif "stop" in s and s["stop"] is not False:
            errs.append("%s: 'stop' must be a boolean" % w)
        else:
            if "material" not in s:
                errs.append("%s: missing material" % w)
            if not number(s.get("radius", None)):
                errs.append("%s: missing/invalid radius" % w)
        if "conic" in s and not number(s["conic"]):
            errs.append("%s: invalid conic" % w)
        if "aspheric" in s and not (isinstance(s["aspheric"], list)
                                    and all(number(a) for a in s["aspheric"])):
            errs.append("%s: invalid aspheric" % w)
        if "cylindrical" in s and s["cylindrical"] not in ("x", "y"):
            errs.append("%s: cylindrical must be \"x\" or \"y\"" % w)
        if "reflect" in s and not isinstance(s["reflect"], bool):
            errs.append("%s: reflect must be a boolean" % w)
        if "comment" in s and not isinstance(s["comment"], str):
            errs.append("%s: comment must be a string" % w)
    if nstop != 1:
        errs.append("%d stops (exactly one required)" % nstop)
    return errs


def curvature(s):
    r = s.get("radius", 0) or 0
    return 0.0 if r == 0 else 1.0 / r


def section_curvature(s, section):
    cyl = s.get("cylindrical")
    if cyl is None or cyl == section:
        return curvature(s)
    return 0.0


def sag_rho2(s, rho2):
    """Sag at rho^2 (rho measured as the surface defines it). None outside the domain."""
    c = curvature(s)
    k = s.get("conic", 0.0)
    arg = 1.0 - (1.0 + k) * c * c * rho2
    if arg < 0:
        return None
    z = c * rho2 / (1.0 + math.sqrt(arg))
    p = rho2 * rho2
    for a in s.get("aspheric", []):
        z += a * p
        p *= rho2
    return z


def sag_xy(s, x, y):
    if s.get("stop") or (s.get("radius", 0) or 0) == 0 and not s.get("aspheric"):
        return 0.0
    cyl = s.get("cylindrical")
    rho2 = x * x if cyl == "x" else y * y if cyl == "y" else x * x + y * y
    return sag_rho2(s, rho2)


def check_geometry(surfs):
    errs = []
    for i, s in enumerate(surfs):
        if s.get("stop"):
            continue
        sd = s["semi_diameter"]
        c = curvature(s)
        k = s.get("conic", 0.0)
        if c != 0 and 1.0 - (1.0 + k) * c * c * sd * sd <= 0:
            if k == 0:
                errs.append("surface %d: semi_diameter %.4g >= |radius| %.4g" % (i, sd, 1 / abs(c)))
            else:
                errs.append("surface %d: semi_diameter %.4g outside the conic's domain" % (i, sd))
    # gaps: direction of travel flips at each mirror
    direction = 1.0
    for i in range(len(surfs) - 1):
        a, b = surfs[i], surfs[i + 1]
        if a.get("reflect"):
            direction = -direction
        t = a["thickness"]
        if t * direction < 0:
            errs.append("surface %d: thickness %.4g has the wrong sign for the direction of travel"
                        % (i, t))
            continue
        rmax = min(a["semi_diameter"], b["semi_diameter"])
        worst = None
        nr, na = 64, 24
        for ir in range(nr + 1):
            r = rmax * ir / nr
            for ia in range(na if ir else 1):
                phi = 2 * math.pi * ia / na
                x, y = r * math.cos(phi), r * math.sin(phi)
                za, zb = sag_xy(a, x, y), sag_xy(b, x, y)
                if za is None or zb is None:
                    continue
                gap = (t + zb - za) * direction
                if worst is None or gap < worst[0]:
                    worst = (gap, r)
        if worst is not None and worst[0] <= 0 and not (t == 0 and worst[0] == 0):
            errs.append("surfaces %d/%d cross inside the rim: gap %.4g mm at r = %.3g mm"
                        % (i, i + 1, worst[0], worst[1]))
        elif worst is not None and worst[0] <= 0 and t == 0 and rmax > 0:
            # zero thickness with identical flat surfaces: allowed only if nothing curves
            pass
    return errs


# ----------------------------------------------------------------------------------------------
# Paraxial trace

def indices(lens, catalog):
    lam_um = float(lens.get("wavelength_nm", 550.0)) * 1e-3
    ns = []
    sign = 1.0
    for i, s in enumerate(lens["surfaces"]):
        if s.get("reflect"):
            sign = -sign
        mat = None if s.get("stop") and "material" not in s else s.get("material")
        ns.append(sign * material_index(mat, lam_um, catalog, "surface %d" % i))
    return ns


def trace(surfs, ns, section, y0, u0, until=None):
    """y-nu trace from the first vertex (height y0, slope u0 in air).
    Returns list of (y at surface i, slope after surface i); stops after surface `until`."""
    y, n, u = y0, 1.0, u0
    out = []
    for i, s in enumerate(surfs):
        c = section_curvature(s, section)
        n2 = ns[i]
        nu = n * u - y * (n2 - n) * c
        u = nu / n2
        n = n2
        out.append((y, u))
        if until is not None and i == until:
            break
        y = y + s["thickness"] * u
    return out


def section_data(lens, ns, section):
    surfs = lens["surfaces"]
    res = trace(surfs, ns, section, 1.0, 0.0)
    y_last, u_last = res[-1]
    n_last = ns[-1]
    if abs(u_last) < 1e-15:
        raise CheckError("section %s is afocal" % section)
    efl = -1.0 / (n_last * u_last)
    bfl = -y_last / u_last
    od = lens.get("object_distance_mm", "infinity")
    if od == "infinity":
        img = bfl
    else:
        u0 = 1e-3
        r2 = trace(surfs, ns, section, od * u0, u0)
        yl, ul = r2[-1]
        img = -yl / ul if abs(ul) > 1e-15 else float("inf")
    # entrance pupil: marginal ray from infinity scaled to fill the stop
    istop = next(i for i, s in enumerate(surfs) if s.get("stop"))
    y_stop = res[istop][0]
    fnum = None
    clipped = []
    if abs(y_stop) > 1e-15:
        scale = surfs[istop]["semi_diameter"] / abs(y_stop)
        epd = 2.0 * scale
        fnum = abs(efl) / epd
        for i, (yy, _) in enumerate(res):
            if abs(yy) * scale > surfs[i]["semi_diameter"] * (1 + 1e-9):
                clipped.append(i)
    return {"efl": efl, "bfl": bfl, "img": img, "fnum": fnum, "clipped": clipped}


def check_lens(path, catalog, catalog_ok):
    with open(path) as f:
        lens = json.load(f)
    if isinstance(lens, dict) and "surfaces" not in lens and "lenses" in lens:
        # lenses/regression.json and the like: not a prescription
        return "SKIP", "(not a prescription)", [], [], ""
    errs = validate(lens)
    if errs:
        return "FAIL", lens.get("name", "?") if isinstance(lens, dict) else "?", errs, [], ""
    name = lens["name"]
    surfs = lens["surfaces"]
    try:
        ns = indices(lens, catalog)
    except NeedsCatalog as e:
        return "SKIP", name, [], [], "uses catalogue glass %s but no catalogue was read" % e
    except CheckError as e:
        return "FAIL", name, [str(e)], [], ""
    errs += check_geometry(surfs)
    warns = []
    cyl = any("cylindrical" in s for s in surfs)
    sections = ["y", "x"] if cyl or "focal_length_x_mm" in lens else ["y"]
    data = {}
    try:
        for sec in sections:
            data[sec] = section_data(lens, ns, sec)
    except CheckError as e:
        return "FAIL", name, errs + [str(e)], warns, ""
    for sec in sections:
        d = data[sec]
        key = "focal_length_mm" if sec == "y" else "focal_length_x_mm"
        nominal = lens.get(key)
        if nominal is None and sec == "x" and "focal_length_x_mm" not in lens:
            nominal = lens.get("focal_length_mm") if not cyl else None
            if cyl:
                errs.append("cylindrical surfaces but no focal_length_x_mm")
        if nominal is not None and abs(d["efl"] - nominal) > EFL_TOL * abs(nominal):
            errs.append("%s: EFL %.4f differs from %s %.4f by %.2f %%"
                        % (sec, d["efl"], key, nominal, 100 * (d["efl"] / nominal - 1)))
        tl = surfs[-1]["thickness"]
        if abs(tl - d["img"]) > FOCUS_TOL * abs(d["efl"]) + FOCUS_ABS:
            errs.append("%s: image plane at %.4f mm but the paraxial image is at %.4f mm"
                        % (sec, tl, d["img"]))
        if d["clipped"]:
            warns.append("%s: the axial beam filling the stop is clipped at surface(s) %s"
                         % (sec, ",".join(map(str, d["clipped"]))))
    fn = lens.get("f_number")
    fy = data["y"]["fnum"]
    if fn is not None and fy is not None and abs(fy - fn) > FNUM_WARN * fn:
        warns.append("f-number %.2f computed vs %.2f nominal" % (fy, fn))
    parts = []
    for sec in sections:
        d = data[sec]
        tag = sec + ": " if len(sections) > 1 else ""
        parts.append("%sEFL %.3f BFL %.3f img %.3f f/%.2f" % (tag, d["efl"], d["bfl"], d["img"],
                                                             d["fnum"] or float("nan")))
    summary = "; ".join(parts)
    if len(sections) > 1:
        summary += "; astig. diff %.4f mm" % (data["x"]["img"] - data["y"]["img"])
    return ("FAIL" if errs else "OK"), name, errs, warns, summary


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("files", nargs="*", help="lens JSON files (default: lenses/*.json)")
    ap.add_argument("--catalog", help="glass catalogue JSON (default: the repo's src/optics/glass_catalog.json)")
    ap.add_argument("-v", "--verbose", action="store_true", help="print warnings for every lens")
    args = ap.parse_args(argv)
    files = args.files or sorted(glob.glob(os.path.join(os.path.dirname(
        os.path.abspath(__file__)), "..", "lenses", "*.json")))
    if not files:
        print("no lens files", file=sys.stderr)
        return 2
    catalog = None
    tried = [args.catalog] if args.catalog else DEFAULT_CATALOGS + [REPO_CATALOG]
    for p in tried:
        catalog = load_catalog(p)
        if catalog is not None:
            break
    if catalog is None:
        print("note: no glass catalogue could be read (%s); lenses with catalogue glasses are "
              "skipped" % ", ".join(tried))
    nfail = 0
    for path in files:
        try:
            status, name, errs, warns, summary = check_lens(path, catalog, catalog is not None)
        except (OSError, ValueError) as e:
            status, name, errs, warns, summary = "FAIL", "?", ["cannot read: %s" % e], [], ""
        line = "%-4s %-26s %-40s %s" % (status, os.path.basename(path), name[:40], summary)
        if warns:
            line += "  [%d warning%s]" % (len(warns), "s" if len(warns) > 1 else "")
        print(line.rstrip())
        for e in errs:
            print("       error: " + e)
        if args.verbose or status == "FAIL":
            for w in warns:
                print("       warning: " + w)
        if status == "FAIL":
            nfail += 1
    return 1 if nfail else 0


if __name__ == "__main__":
    sys.exit(main())
