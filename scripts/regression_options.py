"""The compile options a run of lenses/regression.json sets besides its degree, as polyopt flags:
one place for the keys that scripts/regression_limits.py and scripts/fit_table.py both read (the
test suite reads the same keys in tests/device/validate_test.cpp)."""


def compile_flags(run):
    flags = ["--prune-apertures"] if run.get("prune_apertures") else []
    if run.get("aperture_degree"):
        flags += ["--aperture-degree", str(run["aperture_degree"])]
    if "fit_pupil_mm" in run:
        flags += ["--fit-pupil-mm", str(run["fit_pupil_mm"])]
    if "fit_rim_stretch" in run:
        flags += ["--fit-rim-stretch", str(run["fit_rim_stretch"])]
    return flags
