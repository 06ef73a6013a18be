#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Calibrates the virtual robot against the thesis's measured tables and predicts the held-out ones.

Fits at most 8 global parameters (drive-train friction and play per joint, the encoder noise, the
controller's computation delay) to the per-joint error norms of Table 5-5 (circle, f = 0.1 Hz, all
radii, loads and laws), then predicts Tables 5-1 (set point), 5-3 (f = 0.05 Hz), 5-7 (f = 0.2 Hz)
and 5-9 (line, square) without refitting. The method is in fivebar/calibration.py; the results go
to docs/calibration.json (everything the document needs) and are rendered into docs/calibration.md
and docs/figures/calibration/*.png.

Every closed-loop run goes through the persistent run cache (fivebar.runcache; default
out/run-cache, --cache DIR, --no-cache): a calibration that is killed and restarted with the same
arguments recomputes none of the runs it had completed, and the JSON's "cache" entry counts the
hits and misses. Progress (runs done of planned, cache hits, best cost, ETA) goes to stderr.

  .venv/bin/python scripts/calibrate.py                    # full calibration on 2 Dask workers
  .venv/bin/python scripts/calibrate.py --quick --serial   # a reduced grid, a few minutes
  .venv/bin/python scripts/calibrate.py --smoke --serial   # the smallest grid (tests): every step, under a minute
  .venv/bin/python scripts/calibrate.py --render           # docs/calibration.md from the JSON only
  .venv/bin/python scripts/calibrate.py --synthetic coulomb1=0.5,coulomb2=1.0,noise=1e-4 --quick --serial
                                                           # recovery of known parameters
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from fivebar import calibration as K
from fivebar import cases as C
from fivebar.calibration_report import render, write_twin_ssv
from fivebar.fmu import ROOT

JSON = ROOT / "docs" / "calibration.json"
DOC = ROOT / "docs" / "calibration.md"
FIGS = ROOT / "docs" / "figures" / "calibration"

QUICK = {"laws": ["ABS", "PD"], "radii": [0.05, 0.2], "loads": [0, 261], "n_screen": 4, "n_starts": 1,
         "max_nfev": 5, "delays": [1, 2], "n_boot": 100}
# the smallest grid that runs every step (screening, optimizer, delay profile, intervals, predictions of
# every table, baseline, GGL check): one law, one radius, two loads, two parameters, one delay; for tests
SMOKE = {"laws": ["ABS"], "radii": [0.05], "loads": [0, 261], "n_screen": 2, "n_starts": 1, "max_nfev": 2,
         "delays": [1], "n_boot": 50, "params": "coulomb1@plant,noise"}
FULL = {"laws": C.LAWS, "fit_laws": ["ABS", "PD"], "radii": C.RADII, "loads": C.LOADS, "n_screen": 8, "n_starts": 3,
        "max_nfev": 10,
        "delays": list(K.DELAYS), "n_boot": 400}


def parse_synthetic(text: str, params: list[K.Param]) -> tuple[dict, int]:
    """'key=value,...' (keys of the fitted parameters, and 'delay') -> ({Param: value}, delay)."""
    by = {p.key: p for p in params}
    vals, delay = {}, K.DELAY_START
    for item in text.split(","):
        k, _, v = item.partition("=")
        k = k.strip()
        if k == "delay":
            delay = int(v)
        elif k in by:
            vals[by[k]] = float(v)
        else:
            raise SystemExit(f"--synthetic: '{k}' is not a fitted parameter (fitted: {', '.join(by)}, delay)")
    missing = [p.key for p in params if p not in vals]
    if missing:
        raise SystemExit(f"--synthetic: give a value for every fitted parameter, missing {missing}")
    return vals, delay


def calibrate(a, log=print) -> dict:
    """The whole calibration in one dict (the JSON): fit, predictions, baseline, statistics."""
    from fivebar.loop import ClosedLoop
    from fivebar.runcache import RunCache
    grid = dict(SMOKE if a.smoke else QUICK if a.quick else FULL)
    if a.starts:
        grid["n_starts"] = a.starts
    if a.max_nfev:
        grid["max_nfev"] = a.max_nfev
    if a.delays:
        grid["delays"] = [int(x) for x in a.delays.split(",")]
    t_all = time.perf_counter()
    plant = ClosedLoop("ABS").plant
    grid_params = grid.pop("params", None)
    keys = a.params or grid_params
    params = K.params_by_keys(keys.split(",")) if keys else K.default_param_set(plant)
    if a.bounds == "plausible":
        params = [K.plausible_bounds(p) for p in params]
        lo, hi = K.DELAY_PLAUSIBLE
        grid["delays"] = [d for d in grid["delays"] if lo <= d <= hi]
    if len(params) + 1 > 8:
        raise SystemExit(f"--params: {len(params)} parameters and the delay exceed the 8 global parameters")
    g = {k: grid[k] for k in ("laws", "radii", "loads")}
    fit_laws = a.fit_laws.split(",") if a.fit_laws else grid.get("fit_laws", g["laws"])
    grid["fit_laws"] = fit_laws
    fit_table = a.fit_table
    held_out = [t for t in (K.FIT_TABLE,) + K.HELD_OUT if t != fit_table]
    fit_cells = K.table_cells(fit_table, **dict(g, laws=fit_laws))
    if fit_laws != g["laws"]:
        # the fit table's other laws are predicted with the held-out tables
        held_fit = [c for c in K.table_cells(fit_table, **g) if c.law not in fit_laws]
    else:
        held_fit = []
    held = held_fit + [c for t in held_out for c in K.table_cells(t, **g)]
    cache = None if a.no_cache else RunCache(a.cache)
    pr = K.Progress(not a.no_progress)
    if log is print:
        log = pr.write
    if cache is not None:
        log(f"[calibrate] run cache {cache.dir} ({len(cache.entries())} runs in it)")
    ctx = K.local_client(a.workers, a.scheduler) if not a.serial else _null()
    with ctx as client:
        ev = K.Evaluator(params, formulation=a.formulation, seed=a.seed, serial=a.serial, client=client,
                         progress=pr, log=log, cache=cache, ggl_where_ode_stops=a.ggl_where_ode_stops, engine=a.engine)
        # the plan of the phases after the fit (their run counts are known; the GGL reruns of the
        # runs the reduced ODE stops are added when they happen)
        n_pred = len({K.run_id(c) for c in fit_cells + held})
        sub = [c for c in fit_cells if c.law in ("ABS", "PD") and c.radius in (0.05, 0.2) and c.load in (0, 261)]
        with_probe = plant.has("backlash1") and not (a.quick or a.smoke)
        pr.expect(prediction=n_pred, baseline=n_pred, GGL_check=len(sub), probe=len(K.PROBE) if with_probe else 0)
        synthetic = None
        if a.synthetic:
            truth, d_true = parse_synthetic(a.synthetic, params)
            # the "measured" tables of a robot with known parameters; its noise realisation is another
            # one than the fit's (seed + 1), as the real robot's would be
            gen = K.Evaluator(params, formulation=a.formulation, seed=a.seed + 1, serial=a.serial, client=client,
                              progress=pr, log=log, cache=cache, ggl_where_ode_stops=a.ggl_where_ode_stops, engine=a.engine)
            with pr.phase("synthetic tables", len({K.run_id(c) for c in fit_cells + held})):
                meas = K.synthetic_values(gen, fit_cells + held, truth, d_true, a.scatter, a.seed + 2)
            synthetic = {"truth": {p.key: v for p, v in truth.items()}, "delay": d_true, "seed": a.seed + 1,
                         "scatter": a.scatter}
        else:
            meas = K.thesis_values(fit_cells + held)
        log(f"[calibrate] fitting {[p.key for p in params]} and the delay to {len(fit_cells)} cells of Table "
            f"{fit_table} ({2 * len(fit_cells)} values), plant formulation {a.formulation}, "
            f"{'serial' if a.serial else f'{a.workers} Dask workers'}, seed {a.seed}")
        res = K.fit(ev, fit_cells, meas, n_screen=grid["n_screen"], n_starts=grid["n_starts"],
                    max_nfev=grid["max_nfev"], delays=grid["delays"], n_boot=grid["n_boot"], log=log)
        fit_wall = res["fit_wall_s"]
        log(f"[calibrate] fit done in {fit_wall:.0f} s wall ({ev.runs} runs, {ev.sim_s:.0f} s simulated)")
        values = {p: q["value"] for p, q in zip(params, res["params"])}
        delay = res["delay"]["value"]
        runs_fit, sim_fit = ev.runs, ev.sim_s
        with pr.phase("prediction"):
            pred = K.predictions(ev, fit_cells + held, values, delay, meas, desc="prediction")
        with pr.phase("baseline"):
            base = K.predictions(ev, fit_cells + held, {}, K.DELAY_START, meas, desc="baseline")
        # the plant formulation: the same optimum with the GGL DAE on a corner subset of the fit table
        ev.formulation = "ggl"
        with pr.phase("GGL check"):
            ggl = K.predictions(ev, sub, values, delay, meas, desc="GGL check")[fit_table] if sub else {}
        ev.formulation = a.formulation
        probe = K.stability_probe(ev) if with_probe else None
    pr.close()
    cstats = dict(cache.stats(), computed=cache.misses) if cache is not None else None
    if cache is not None:
        log(f"[calibrate] {pr.done} runs: {cache.hits} from the run cache {cache.dir}, {cache.misses} computed "
            f"({cache.writes} written)")
    rel = []
    for cid, v in ggl.items():
        o = pred[fit_table][cid]["ours"]
        # (a cell the reduced ODE fails is predicted by the DAE: nothing to compare)
        if v["ours"] is not None and o is not None and pred[fit_table][cid].get("formulation") != "ggl":
            rel += [abs(x / y - 1.0) for x, y in zip(o, v["ours"])]
    tables = [fit_table] + held_out
    out = {
        "provenance": K.provenance(),
        "settings": {"quick": bool(a.quick), "smoke": bool(a.smoke), "formulation": a.formulation, "seed": a.seed,
                     "workers": 1 if a.serial else a.workers, "serial": bool(a.serial), **grid,
                     "fit_table": fit_table, "held_out": held_out, "engine": a.engine, "fd_step": 0.05,
                     "noise_seed": K.noise_seed(a.seed), "bounds": a.bounds,
                     "ggl_where_ode_stops": bool(a.ggl_where_ode_stops),
                     "sensors": "motor side" if plant.has("motor_angle1") else "link side"},
        "synthetic": synthetic,
        "fit": res,
        "predictions": pred, "baseline": base,
        "stats": {t: K.table_stats(t, pred[t]) for t in tables if t in pred},
        "baseline_stats": {t: K.table_stats(t, base[t]) for t in tables if t in base},
        "qualitative": K.qualitative(pred), "baseline_qualitative": K.qualitative(base),
        "formulation_check": {"cells": len(ggl), "values": len(rel),
                              "median_rel": (sorted(rel)[len(rel) // 2] if rel else None),
                              "max_rel": (max(rel) if rel else None)},
        "timing": {"fit_wall_s": fit_wall, "total_wall_s": time.perf_counter() - t_all, "runs_fit": runs_fit,
                   "sim_s_fit": sim_fit, "runs_total": ev.runs, "sim_s_total": ev.sim_s,
                   "runs_computed": ev.computed},
        "cache": cstats,
        "failures": ev.failures[:50],
        "probe": probe,
        "twin": twin_preset(params, res, a),
    }
    return out


def twin_preset(params, res, a) -> dict:
    """The calibrated robot as FMU parameters (the named preset 'twin')."""
    tw = {"plant": {}, "motor": {}, "controller": {}}
    for p, q in zip(params, res["params"]):
        tw[p.role][p.var] = q["value"]
    tw["controller"][K.DELAY_VAR] = res["delay"]["value"]
    tw["controller"]["noise_seed"] = K.noise_seed(a.seed)
    return {"values": tw, "formulation": a.formulation, "settings": "cases.TRACKING_EXP (motor dead zone and "
            "controller compensation of section 5.1 on)"}


class _null:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        return False


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="reduced grid and optimizer budget (a few minutes)")
    ap.add_argument("--smoke", action="store_true",
                    help="the smallest grid that runs every step: ABS, r = 0.05 m, 0 and 261 g, the Coulomb "
                         "friction of joint 1 and the encoder noise, delay 1, 2 evaluations (tests; under a minute)")
    ap.add_argument("--cache", default=None, metavar="DIR",
                    help="folder of the persistent run cache (default out/run-cache, or $FIVEBAR_RUN_CACHE): completed "
                         "runs are read from it and not run again, so a killed calibration resumes")
    ap.add_argument("--no-cache", action="store_true", help="run every closed loop, read and write no cache")
    ap.add_argument("--serial", action="store_true", help="run in this process without Dask")
    from fivebar.native import engine_arg
    engine_arg(ap)
    ap.add_argument("--fit-table", choices=["5-3", "5-5", "5-7"], default=K.FIT_TABLE,
                    help="the circle table fitted (default 5-5, f = 0.1 Hz); the others are predicted "
                         "(cross-validation: fit one table, predict the rest)")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    ap.add_argument("--seed", type=int, default=1, help="seed of the Sobol screening, the bootstrap and the noise")
    ap.add_argument("--formulation", choices=["ggl", "index1", "ode"], default="ode",
                    help="plant formulation of the fit (default the reduced ODE: about 8x cheaper per plant step "
                         "than the GGL DAE, 2.3-2.7x per closed-loop run, docs/performance.md)")
    ap.add_argument("--ggl-where-ode-stops", action="store_true",
                    help="in the fit too, run a case the reduced ODE stops near the singular set again with the GGL "
                         "DAE (as the predictions and cosim.py --twin do) instead of counting it as a factor-20 error "
                         "(the r = 0.2 m circles; default off: the committed fit counts them as failed)")
    ap.add_argument("--params", default=None,
                    help=f"comma-separated fitted parameters (default: the plant's drive train if it has one); "
                         f"known: {', '.join(K.ALL_PARAMS)}")
    ap.add_argument("--starts", type=int, default=None, help="least_squares starts (default: 3; quick 1)")
    ap.add_argument("--max-nfev", type=int, default=None, help="evaluations per start (default: 10; quick 5)")
    ap.add_argument("--delays", default=None, help="comma-separated delays of the profile (default 0,1,2,3,4)")
    ap.add_argument("--bounds", choices=["wide", "plausible"], default="plausible",
                    help="fit bounds: the plausible ranges of the data sheets (default: the best physically "
                         "plausible fit, the twin) or wide (what the data ask for, to the physical limits)")
    ap.add_argument("--fit-laws", default=None,
                    help="comma-separated laws of the fit table (default ABS and PD, the quick grid: ABS and PD; the "
                         "predictions always use all four)")
    ap.add_argument("--synthetic", default=None, metavar="KEY=VALUE,...",
                    help="fit tables generated by the model with these parameter values instead of the thesis's")
    ap.add_argument("--scatter", type=float, default=0.05,
                    help="--synthetic: log-normal scatter of the generated values (trial-to-trial, default 0.05)")
    ap.add_argument("--json", default=None, help=f"output JSON (default {JSON.relative_to(ROOT)}; quick and "
                                                 f"synthetic runs: out/calibration_quick.json; smoke: "
                                                 f"out/calibration_smoke.json)")
    ap.add_argument("--doc", default=None, help=f"output document (default {DOC.relative_to(ROOT)} for a full fit "
                                                f"against the thesis, else next to the JSON)")
    ap.add_argument("--render", action="store_true", help="only render the document from the JSON")
    ap.add_argument("--add-probe", action="store_true",
                    help="run the gear-play stability probe, add it to the JSON and render")
    ap.add_argument("--twin-cells", action="store_true",
                    help="run every cell of Tables 5-1 to 5-10 with the committed twin preset in the reduced ODE and "
                         "in the GGL DAE: which runs reach their end and the wall time per run (out/twin_cells.json)")
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    if a.cache is not None and a.no_cache:
        ap.error(f"--cache {a.cache} and --no-cache exclude each other: give one of them")
    if a.quick and a.smoke:
        ap.error("--quick and --smoke are two grids: give one of them")
    if a.twin_cells:
        return twin_cells_main(a)
    official = not (a.quick or a.smoke or a.synthetic)
    jpath = Path(a.json).resolve() if a.json else (JSON if official else ROOT / "out" / (
        "calibration_smoke.json" if a.smoke else "calibration_quick.json"))
    doc = Path(a.doc).resolve() if a.doc else (DOC if official else jpath.with_suffix(".md"))
    # another document in docs/ (the wide-bounds fit) gets docs/figures/<its stem>/
    figs = FIGS if doc == DOC else (FIGS.parent / doc.stem if doc.parent == DOC.parent
                                    else doc.parent / (doc.stem + "_figures"))
    if a.add_probe:
        data = json.loads(jpath.read_text())
        from fivebar.runcache import RunCache
        ev = K.Evaluator([], formulation=data["settings"]["formulation"], seed=data["settings"]["seed"],
                         serial=a.serial, progress=not a.no_progress, cache=None if a.no_cache else RunCache(a.cache))
        if a.serial:
            data["probe"] = K.stability_probe(ev)
        else:
            with K.local_client(a.workers, a.scheduler) as client:
                ev.client = client
                data["probe"] = K.stability_probe(ev)
        ev.progress.close()
        jpath.write_text(json.dumps(data, indent=1, sort_keys=True, default=_json_default) + "\n")
    elif not a.render:
        data = calibrate(a)
        jpath.parent.mkdir(parents=True, exist_ok=True)
        jpath.write_text(json.dumps(data, indent=1, sort_keys=True, default=_json_default) + "\n")
        print(f"[calibrate] wrote {jpath}")
        if official and jpath == JSON:
            for f in write_twin_ssv(data):
                print(f"[calibrate] wrote {f}")
    data = json.loads(jpath.read_text())
    text = render(data, doc, figs)
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text)
    print(f"[calibrate] wrote {doc} and the figures in {figs}")
    return 0


def twin_cells_main(a) -> int:
    from fivebar.runcache import RunCache
    out = Path(a.json).resolve() if a.json else ROOT / "out" / "twin_cells.json"
    pr = K.Progress(not a.no_progress, desc="twin cells")
    ev = K.Evaluator([], serial=a.serial, progress=pr, log=pr.write, cache=None if a.no_cache else RunCache(a.cache))
    t0 = time.perf_counter()
    if a.serial:
        res = K.twin_cells(ev)
    else:
        with K.local_client(a.workers, a.scheduler) as client:
            ev.client = client
            res = K.twin_cells(ev)
    pr.close()
    res.update(wall_s=time.perf_counter() - t0, workers=1 if a.serial else a.workers, provenance=K.provenance())
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1, sort_keys=True, default=_json_default) + "\n")
    for form in ("ode", "ggl"):
        r = res[form]
        print(f"[calibrate] twin, {form}: {r['completed']} of {res['runs']} runs to the end, "
              f"{len(r['stopped'])} stopped; {r['wall_s_per_run']:.3f} s wall per completed run "
              f"({r['wall_per_sim_s']:.4f} s per simulated s)")
    if "ode_then_ggl" in res:
        r, g = res["ode_then_ggl"], res["ggl_over_ode"]
        print(f"[calibrate] twin, reduced ODE and the GGL DAE where it stops: {r['completed']} of {res['runs']} "
              f"runs to the end ({r['rerun_with_ggl']} rerun), {r['wall_s']:.0f} s of run time against "
              f"{res['ggl']['wall_s']:.0f} s for the GGL DAE alone; GGL/ODE wall per run (median) "
              f"{g['median_wall_ratio']:.2f}, norms differ by {g['median_rel_norm_difference']:.2g} (median)")
    print(f"[calibrate] wrote {out}")
    return 0 if res["ggl"]["completed"] == res["runs"] else 1


def _json_default(o):
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if hasattr(o, "item"):
        return o.item()
    return str(o)


if __name__ == "__main__":
    sys.exit(main())
