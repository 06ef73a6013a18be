#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Closed-loop co-simulation controller -> DCMotors -> ParallelRobot through the
FMUs in target/fmu, with fmpy at the 0.8 ms communication step.

The defaults are the README case: ABS, circle r = 0.15 m, f = 0.1 Hz, 100 g load.

Examples:
  .venv/bin/python scripts/cosim.py --out out/              # the README case
  .venv/bin/python scripts/cosim.py --controller PD --task circle --radius 0.2 --frequency 0.2 --load 0
  .venv/bin/python scripts/cosim.py --twin --radius 0.2 --frequency 0.2   # the calibrated robot

With --twin the plant formulation is the calibration's (the reduced ODE); where the reduced ODE
stops near the singular set (the r = 0.2 m circles pass close to it) the run is repeated with the
GGL DAE, which passes through it, and the output says so: the rule of the calibration's own
predictions, so --twin reproduces every cell of docs/calibration.md. An explicit --formulation is
run as given.

Writes <out>/<stem>.csv (all signals), <stem>_path.png, <stem>_signals.png,
<stem>_errors.png and prints the thesis's error norms and the time breakdown.
See docs/python.md.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from fivebar.config import FORMULATIONS, TASKS, apply_param_args, base_params, nominal_duration
from fivebar.fmu import CONTROLLERS, FMUError
from fivebar.loop import H, ORDERS, ClosedLoop, time_breakdown_text
from fivebar.metrics import norms_text, thesis_norms

# The README case (README.md, scripts/run): the defaults of the task options.
README_CASE = {"controller": "ABS", "task": "circle", "radius": 0.15, "frequency": 0.1, "load": 100.0}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--controller", choices=list(CONTROLLERS), default=README_CASE["controller"])
    ap.add_argument("--task", choices=list(TASKS), default=README_CASE["task"])
    ap.add_argument("--radius", type=float, default=None,
                    help=f"circle radius r (m); default {README_CASE['radius']} (the README case)")
    ap.add_argument("--frequency", type=float, default=None,
                    help=f"circle frequency f (Hz); default {README_CASE['frequency']} (the README case)")
    ap.add_argument("--load", type=float, default=README_CASE["load"],
                    help=f"load at the end effector (g); default {README_CASE['load']:g} (the README case)")
    ap.add_argument("--formulation", choices=list(FORMULATIONS), default=None,
                    help="plant formulation: GGL DAE, index-1 DAE, reduced ODE (default ggl; with --twin the "
                         "calibration's, with the GGL DAE where the reduced ODE stops near the singular set)")
    ap.add_argument("--duration", type=float, default=None,
                    help="simulated time (s); default one period of the task (circle 1/f, line 6 s, square 8 s)")
    ap.add_argument("--step", type=float, default=H, help="communication step (s), default 0.8 ms")
    ap.add_argument("--out", default="out", help="output folder")
    ap.add_argument("--stem", default=None, help="file name stem (default from the options)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="any FMU parameter by name (repeatable); FMU-qualified: robot.rtol=1e-9, "
                         "motor.R=0.7, controller.tau=0.05")
    ap.add_argument("--deadzone", action="store_true",
                    help="give the motor the backlash voltage dead zone that the controller's compensation "
                         "(section 5.1) inverts (motor.backlash=1): the chapter-5 virtual experiment")
    ap.add_argument("--twin", action="store_true",
                    help="the calibrated robot (docs/calibration.md): the preset of fivebar.twin (drive-train "
                         "friction and play, encoder noise and its seed, computation delay, the calibration's plant "
                         "formulation) on top of the chapter-5 experiment with the motor dead zone (--deadzone); "
                         "--param entries override it")
    ap.add_argument("--start", choices=["rest", "trajectory"], default="rest",
                    help="tracking tasks: the robot starts at rest at q_d(0) (default) or exactly on the "
                         "trajectory (q_d(0) and dq_d(0) from the controller FMU)")
    ap.add_argument("--order", choices=list(ORDERS), default="gauss-seidel",
                    help="master algorithm: gauss-seidel (controller -> motor -> plant within each step) or "
                         "jacobi (step all FMUs, then pass the outputs on, as libcosim does)")
    ap.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                    help="FMI version of the FMUs: 2 (target/fmu/*.fmu) or 3 (target/fmu/fmi3/*.fmu); "
                         "both give the same signals bit for bit")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--locals", action="store_true",
                    help="also record every Real local of the FMUs (der(...), lambda, mu, W, Va_eff) in the CSV")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--json", action="store_true", help="also print the norms and timings as JSON")
    return ap


def thesis_cell(args) -> str | None:
    """The thesis's experimental norms for the same law, circle and load (Tables 5-3..5-10)."""
    from fivebar.tables import CIRCLE_TABLES
    from fivebar.thesis_tables import TABLES
    laws = ["ABS", "BS", "APD", "PD"]
    i = laws.index(args.controller)
    if args.task == "circle" and args.frequency in CIRCLE_TABLES and args.radius is not None:
        tn, _ = CIRCLE_TABLES[args.frequency]
        key = f"{args.radius:g}/{args.load:g}"
    elif args.task in ("line", "square"):
        tn, key = "5-9", f"{args.task.capitalize()}/{args.load:g}"
    else:
        return None
    row = TABLES[tn].get(key)
    if not row:
        return None
    return (f"  thesis, Table {tn} row {key}, {args.controller} (experiment on the real robot, one period): "
            f"||q1d - q1|| = {row[i]:.4f} deg, ||q2d - q2|| = {row[4 + i]:.4f} deg")


def ode_stop(err: Exception) -> float | None:
    """The communication point at which the reduced ODE stopped near the singular set, from the
    loop's error (None for any other error)."""
    text = str(err)
    m = re.search(r"failed at step \d+ \(t = ([0-9.eE+-]+) s\)", text)
    return float(m.group(1)) if m and "reduced ODE stopped" in text else None


def run(args) -> dict:
    if args.task == "circle":
        # the README case's circle unless given
        args.radius = README_CASE["radius"] if args.radius is None else args.radius
        args.frequency = README_CASE["frequency"] if args.frequency is None else args.frequency
    fallback = False
    if args.formulation is None:
        from fivebar.twin import formulation as twin_formulation
        args.formulation = twin_formulation() if args.twin else "ggl"
        fallback = args.twin and args.formulation != "ggl"
    try:
        return run_formulation(args)
    except FMUError as e:
        t_stop = ode_stop(e)
        if not fallback or t_stop is None:
            raise
    print(f"[cosim] the reduced ODE stopped at t = {t_stop:g} s near the singular set; running the case again "
          f"with the GGL DAE, which passes through it (the calibration's predictions do the same)")
    args.formulation = "ggl"
    return run_formulation(args, ode_stopped_at=t_stop)


def run_formulation(args, ode_stopped_at: float | None = None) -> dict:
    loop = ClosedLoop(args.controller, fmi=args.fmi)
    params = base_params(loop, task=args.task, radius=args.radius, frequency=args.frequency,
                         load_g=args.load, formulation=args.formulation)
    if args.task == "setpoint":
        # the FMUs' defaults are the tracking experiment (section 5.3); the set point uses the
        # gains of section 5.2 (c = 3, 3, 10, 10; kp = 35, kv = 11) unless --param says otherwise
        from fivebar.cases import SET_POINT_EXP
        from fivebar.config import merge, settings_params
        sp = {k: SET_POINT_EXP[k] for k in ("c", "kp", "kv")}
        params = merge(params, settings_params(loop, sp))
    if args.deadzone or args.twin:
        params["motor"][loop.motor.var("backlash").name] = 1
    if args.twin:
        from fivebar.twin import preset_param_args
        apply_param_args(loop, params, preset_param_args())
    apply_param_args(loop, params, args.param)
    if args.duration is not None:
        duration = args.duration
    else:
        from fivebar.config import resolve
        fname = resolve(loop.ctrl, "controller", "frequency")
        freq = float(params["controller"][fname]) if fname in params["controller"] else args.frequency
        duration = nominal_duration(args.task, args.radius, freq, loop, params["controller"])
    res = loop.run(params, duration=duration, h=args.step, progress=not args.no_progress,
                   record_locals=args.locals, start_on_trajectory=args.start == "trajectory", order=args.order)
    desc = f"{args.controller} {args.task}"
    if args.task == "circle":
        from fivebar.config import resolve
        nr, nf = resolve(loop.ctrl, "controller", "radius"), resolve(loop.ctrl, "controller", "frequency")
        r = float(params["controller"].get(nr, loop.ctrl.start_value(nr)))
        f = float(params["controller"].get(nf, loop.ctrl.start_value(nf)))
        desc += f" r={r:g} m f={f:g} Hz"
    desc += f", load {args.load:g} g, plant {args.formulation}" + (", motor dead zone" if args.deadzone else "")
    if ode_stopped_at is not None:
        desc += f" (the reduced ODE stopped at t = {ode_stopped_at:g} s)"
    if args.twin:
        desc += ", calibrated twin (docs/calibration.md)"
    # the timing mode (docs/control.md section 8a): the values the FMUs ran with
    timing = [f"{n} {params[r].get(n, f.start_value(n))}" for r, f, n in
              (("controller", loop.ctrl, "computation_delay"), ("motor", loop.motor, "output_mode")) if f.has(n)]
    desc += (", " + ", ".join(timing) if timing else "") + f", {args.order}"
    if args.fmi == 3:
        desc += ", FMI 3.0"
    res.meta["title"] = desc
    stem = args.stem or (f"{args.controller}_{args.task}"
                         + (f"_r{args.radius:g}_f{args.frequency:g}" if args.task == "circle" and args.radius
                            and args.frequency else "")
                         + f"_load{args.load:g}_{args.formulation}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / f"{stem}.csv"
    res.write_csv(csv)
    figs = []
    if not args.no_plots:
        from fivebar.plots import all_figures
        figs = all_figures(res, out, stem)
    nm = thesis_norms(res)
    print(f"[cosim] {desc}: {res.meta['duration']:.3f} s simulated, {res.timing['steps']} steps of {args.step * 1e3:g} ms")
    print(norms_text(nm))
    th = thesis_cell(args)
    if th:
        print(th)
    if args.task == "setpoint":
        from fivebar.metrics import steady_state_error
        from fivebar.thesis_tables import TABLES
        sw = loop.ctrl.start_value("switch_time") if loop.ctrl.has("switch_time") else res.meta["duration"] / 2
        sw = float(params["controller"].get("switch_time", sw))
        i = ["ABS", "BS", "APD", "PD"].index(args.controller)
        for mv, t_end, name in (("D", sw, "Downward"), ("U", res.meta["duration"] + args.step, "Upward")):
            if t_end > res.meta["duration"] + args.step:
                continue
            e1, e2 = steady_state_error(res, t_end)
            row = TABLES["5-1"].get(f"{name}/{args.load:g}")
            ref = f"; thesis Table 5-1 {name}/{args.load:g}: {row[i]:.4f}, {row[4 + i]:.4f}" if row else ""
            print(f"  steady-state error at the end of the {name.lower()} move (t = {min(t_end, res.meta['duration']):.3f} s): "
                  f"q1d - q1 = {e1:+.4f} deg, q2d - q2 = {e2:+.4f} deg{ref}")
    print(time_breakdown_text(res.timing))
    print(f"[cosim] wrote {csv}" + (f" and {', '.join(str(f) for f in figs)}" if figs else ""))
    summary = {"norms": nm, "timing": res.timing, "csv": str(csv), "figures": [str(f) for f in figs],
               "params": params, "duration": res.meta["duration"], "formulation": args.formulation,
               "ode_stopped_at": ode_stopped_at}
    if args.json:
        print(json.dumps(summary, indent=1, default=str))
    return summary


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        run(args)
    except FMUError as e:
        print(f"[cosim] error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
