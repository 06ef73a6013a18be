#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""The same closed loop (controller -> DCMotors -> ParallelRobot through the
FMUs) with the plant's three formulations: GGL index-2 DAE (IDA), index-1 DAE
(IDA) and the reduced ODE (ARKODE), and fourth the reduced ODE through Model
Exchange integrated by fmpy's own CVode (at the plant's rtol). Prints max |dq| for q1..q4 between formulations,
the constraint residual phi_norm of each, the run times; exits 1 when the
GGL-vs-ODE difference exceeds --tol (default 1e-6 rad).

Two settings make the comparison one of the plant formulations (override either with
--param; --as-is keeps the FMUs' defaults):
* the controller's encoder quantization is off (counts_per_rev = 0): rounding to counts
  (6.3e-5 rad) turns a 1e-9 rad difference between two solvers into a one-count difference
  of the measurement whenever q is near a count boundary, and the loop then follows another,
  equally valid, trajectory (about 5e-4 rad apart after 1 s);
* the plant is solved tightly (rtol = 1e-10, atol = 1e-12): with the default rtol = 1e-8 the
  solver differences (1e-7 rad) are amplified in the same way, more slowly, by the switching
  of the backlash voltage compensation at +-0.01 V (6e-5 rad after 10 s).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fivebar.config import FORMULATIONS, TASKS
from fivebar.fmu import CONTROLLERS, FMUError
from fivebar.formulations import NAMES, RUNS, compare


def print_report(rep, tol):
    print(f"[dae_vs_ode] {rep['controller']} {rep['task']}"
          + (f" r={rep['radius']} f={rep['frequency']}" if rep['task'] == 'circle' else "")
          + f", load {rep['load_g']:g} g, {rep['duration']:.3f} s ({rep['steps']} steps)")
    print("  settings: " + (" ".join(rep["params"]) if rep["params"] else "the FMUs' defaults"))
    print("  max |dq| (rad)       q1          q2          q3          q4")
    for k, d in rep["max_abs_dq_rad"].items():
        a, b = k.split("-")
        print(f"  {a:>6} vs {b:<7} " + " ".join(f"{d[q]:11.3e}" for q in ("q1", "q2", "q3", "q4")))
    print("  constraint residual |phi| (max over run / final), wall time (loop, plant doStep):")
    for f in RUNS:
        print(f"    {NAMES[f]:<17} max {rep['phi_norm_max'][f]:.3e}  final {rep['phi_norm_final'][f]:.3e}  "
              f"wall {rep['wall_s'][f]:.3f} s (loop {rep['loop_s'][f]:.3f} s, plant {rep['plant_doStep_s'][f]:.3f} s)")
    ok = rep["ggl_vs_ode_max"] <= tol
    print(f"  ODE (co-simulation, ARKODE) vs ODE (Model Exchange, fmpy CVode): max |dq| = {rep['ode_vs_me_max']:.3e} rad")
    print(f"  GGL vs ODE: max |dq| = {rep['ggl_vs_ode_max']:.3e} rad "
          f"{'<=' if ok else '>'} {tol:g} rad: {'OK' if ok else 'FAIL'}")
    return ok


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", choices=list(CONTROLLERS), default="ABS")
    ap.add_argument("--task", choices=list(TASKS), default="circle")
    ap.add_argument("--radius", type=float, default=0.15)
    ap.add_argument("--frequency", type=float, default=0.1)
    ap.add_argument("--load", type=float, default=100.0, help="g")
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--tol", type=float, default=1e-6, help="GGL-vs-ODE limit (rad)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--json", default=None, help="write the report as JSON to this file")
    ap.add_argument("--progress", action="store_true")
    ap.add_argument("--as-is", action="store_true",
                    help="keep the FMUs' quantization and tolerances (see above)")
    a = ap.parse_args(argv)
    try:
        rep, _ = compare(a.controller, a.task, a.radius if a.task == "circle" else None,
                         a.frequency if a.task == "circle" else None, a.load, a.duration, a.param,
                         progress=a.progress, keep_quantization=a.as_is)
    except FMUError as e:
        print(f"[dae_vs_ode] error: {e}", file=sys.stderr)
        return 2
    ok = print_report(rep, a.tol)
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(rep, indent=1))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
