"""Bit-level fingerprint of the README closed loop and the DAE-vs-ODE loop through the FMUs.

Runs the two loops of scripts/run (the README loop: ABS, circle r = 0.15 m, f = 0.1 Hz, 100 g,
GGL plant, motor dead zone; the DAE-vs-ODE loop: the same with each plant formulation and the
check settings of scripts/dae_vs_ode.py) and records, for every communication step, a 64-bit
BLAKE2b digest of the IEEE-754 bytes of every Real output and local of each FMU (plant, controller,
motor). `--write FILE` writes the fingerprint (gzip CSV); `--check FILE` recomputes it and
reports the first step and FMU whose outputs differ by a single bit.

  FIVEBAR_FMU_DIR=<the FMUs of the reference code> \
      .venv/bin/python scripts/reference_signals.py --write tests/reference/closed_loop_bits.csv.gz

The committed fingerprint was made so from the FMUs of commit 0fa7a3d (before the
single-declaration refactor and the core floors).

The README loop is run as the README runs it (scripts/cosim.py in a subprocess, whose CSV holds
every value at %.17g, which reads back exactly).
"""

from __future__ import annotations

import argparse
import gzip
import hashlib
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from .formulations import compare
from .manifest import scripts_dir

SCRIPTS = scripts_dir()

ROLES = ("plant", "controller", "motor")
# The fingerprint checks the behaviour it was made from: the controller without computation delay
# and with the velocity filter (5.1) started at 0 (both are the FMUs' defaults no longer).
LEGACY_TIMING = ["controller.computation_delay=0", "controller.filter_start_on_reference=0"]
README_ARGS = ["--controller", "ABS", "--task", "circle", "--radius", "0.15", "--frequency", "0.1",
               "--load", "100", "--formulation", "ggl", "--deadzone", "--no-plots", "--no-progress",
               *[a for p in LEGACY_TIMING for a in ("--param", p)]]


def readme_run(record_locals=False):
    """(columns, time, data) of the README loop, read back from the CSV cosim writes (%.17g is exact)."""
    with tempfile.TemporaryDirectory() as d:
        extra = ["--locals"] if record_locals else []
        subprocess.run([sys.executable, str(SCRIPTS / "cosim.py"), *README_ARGS, *extra, "--out", d, "--stem", "readme"],
                       check=True, stdout=subprocess.DEVNULL)
        path = Path(d) / "readme.csv"
        cols = path.read_text().split("\n", 1)[0].split(",")[1:]
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return cols, data[:, 0], data[:, 1:]


def dae_vs_ode_runs(record_locals=False):
    _, runs = compare("ABS", "circle", 0.15, 0.1, 100.0, None, ["motor.backlash=1", *LEGACY_TIMING],
                      record_locals=record_locals)
    return {form: (res.columns, res.t, res.data) for form, res in runs.items()}


def all_runs(record_locals=True):
    """The README loop and the three DAE-vs-ODE loops, with every Real output and (by default)
    every Real local of the FMUs (der(q), der(dq), lambda, mu, phi_dot_norm, plant_time, Va_eff, W)."""
    runs = {"readme": readme_run(record_locals)}
    for form, r in dae_vs_ode_runs(record_locals).items():
        runs[f"dae_vs_ode_{form}"] = r
    return runs


def digests(cols, data):
    """Per row, per FMU role: BLAKE2b-64 of the row's little-endian float64 bytes, in `cols` order."""
    out = {}
    for role in ROLES:
        idx = [k for k, c in enumerate(cols) if c.startswith(role + ".")]
        block = np.ascontiguousarray(data[:, idx], dtype="<f8")
        out[role] = [hashlib.blake2b(row.tobytes(), digest_size=8).hexdigest() for row in block]
    return out


def write(path: Path, runs) -> None:
    lines = ["# fingerprint of every Real output at every step: scripts/reference_signals.py"]
    for name, (cols, t, data) in runs.items():
        lines.append(f"# columns {name}: {' '.join(cols)}")
    lines.append("run,step,time," + ",".join(ROLES))
    for name, (cols, t, data) in runs.items():
        d = digests(cols, data)
        for k in range(len(t)):
            lines.append(f"{name},{k},{float(t[k]).hex()}," + ",".join(d[r][k] for r in ROLES))
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wt") as f:
        f.write("\n".join(lines) + "\n")


def read(path: Path):
    cols, rows = {}, {}
    with gzip.open(path, "rt") as f:
        for line in f:
            line = line.rstrip("\n")
            if line.startswith("# columns "):
                name, c = line[len("# columns "):].split(": ", 1)
                cols[name] = c.split(" ")
            elif line.startswith("#") or line.startswith("run,"):
                continue
            else:
                name, k, t, *d = line.split(",")
                rows.setdefault(name, []).append((int(k), float.fromhex(t), d))
    return cols, rows


def check(path: Path, runs=None, record_locals=True) -> list[str]:
    """Differences between the FMUs' outputs now and the fingerprint in `path` (empty: bit-identical)."""
    ref_cols, ref_rows = read(path)
    runs = runs or all_runs(record_locals)
    problems = []
    for name, rows in ref_rows.items():
        if name not in runs:
            problems.append(f"{name}: run missing")
            continue
        cols, t, data = runs[name]
        want = ref_cols[name]
        missing = [c for c in want if c not in cols]
        if missing:
            problems.append(f"{name}: outputs missing now: {missing}")
            continue
        # the reference's columns, in its order (outputs added later do not enter the fingerprint)
        sel = [cols.index(c) for c in want]
        d = digests(want, data[:, sel])
        if len(t) != len(rows):
            problems.append(f"{name}: {len(t)} steps now, {len(rows)} in the reference")
            continue
        for k, tk, ref in rows:
            if float(t[k]) != tk:
                problems.append(f"{name}: step {k} time {float(t[k])!r} != {tk!r}")
                break
            bad = [r for r, a in zip(ROLES, ref) if d[r][k] != a]
            if bad:
                problems.append(f"{name}: first difference at step {k} (t = {tk:.4f} s) in the outputs of {bad}")
                break
    return problems
