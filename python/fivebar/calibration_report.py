"""docs/calibration.md and its figures from the calibration's JSON (scripts/calibrate.py), rendered
deterministically: the same JSON gives the same text."""

from __future__ import annotations

import math
from pathlib import Path

from . import calibration as K
from . import cases as C

TABLE_WHAT = {
    "5-5": "circle, f = 0.1 Hz (fit)",
    "5-1": "set point, absolute error at the end of each move",
    "5-3": "circle, f = 0.05 Hz",
    "5-7": "circle, f = 0.2 Hz",
    "5-9": "line and square",
}
TARGET_MEDIAN = 0.25
TARGET_ORDER = 0.80


def _g(x, nd=4):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{x:.{nd}g}"


def _pct(x, nd=1):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    return f"{100 * x:.{nd}f} %"


def identified(p: dict, which: str) -> bool:
    """Whether the data identify fitted parameter p by its interval `which` ("jacobian" or
    "bootstrap"): the JSON's flag (fivebar.calibration.log_interval), or for a JSON written before
    the flag, the same rule applied to the interval it stores."""
    ok = p.get(f"identified_{which}")
    if ok is not None:
        return bool(ok)
    ci = p.get(f"ci_{which}")
    if not ci or ci[0] is None or ci[1] is None or not (ci[0] > 0 and math.isfinite(ci[1])):
        return False
    return K.log_interval(math.log(ci[0]), math.log(ci[1]), tuple(p["bounds"]))[1]


def _interval(p: dict, which: str) -> str:
    if not identified(p, which):
        return "unbounded"
    lo, hi = p[f"ci_{which}"]
    return f"{_g(lo, 3)} – {_g(hi, 3)}"


def figures(data: dict, figs: Path, rel_to: Path) -> list[str]:
    """Predicted-vs-measured scatter per table (calibrated and uncalibrated); returns the markdown
    image links relative to the document's folder."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figs.mkdir(parents=True, exist_ok=True)
    marks = {"ABS": "o", "BS": "s", "APD": "^", "PD": "D"}
    links = []
    for t, cells in data["predictions"].items():
        fig, ax = plt.subplots(figsize=(5.2, 5.0), dpi=110)
        allv = []
        for law in C.LAWS:
            xs, ys, bx, by = [], [], [], []
            for cid, v in sorted(cells.items()):
                if v["law"] != law:
                    continue
                b = data["baseline"][t][cid]
                for j in (0, 1):
                    if v["ours"] is not None:
                        xs.append(v["thesis"][j])
                        ys.append(v["ours"][j])
                    if b["ours"] is not None:
                        bx.append(b["thesis"][j])
                        by.append(b["ours"][j])
            if bx:
                ax.scatter(bx, by, marker=marks[law], s=14, facecolors="none", edgecolors="0.65", linewidths=0.7)
            if xs:
                ax.scatter(xs, ys, marker=marks[law], s=18, label=f"{law} calibrated")
            allv += [x for x in xs + ys + bx + by if x > 0]
        if allv:
            lo, hi = min(allv) / 1.5, max(allv) * 1.5
            ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
            ax.plot([lo, hi], [0.75 * lo, 0.75 * hi], "k:", lw=0.6)
            ax.plot([lo, hi], [1.25 * lo, 1.25 * hi], "k:", lw=0.6)
            ax.set_xlim(lo, hi)
            ax.set_ylim(lo, hi)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("thesis, measured (deg)")
        ax.set_ylabel("virtual robot (deg)")
        ax.set_title(f"Table {t}: {TABLE_WHAT.get(t, '')}\n(grey: uncalibrated; dotted: ±25 %)", fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
        fig.tight_layout()
        f = figs / f"calibration_{t}.png"
        fig.savefig(f, metadata={"Software": None})
        plt.close(fig)
        links.append(f"![Table {t}]({Path(_relpath(f, rel_to))})")
    return links


def _relpath(f: Path, base: Path) -> str:
    import os
    return os.path.relpath(f, base)


def _lag(w, data: dict, figs: Path, rel_to: Path) -> None:
    """The equivalent lag L = ||e|| / (sqrt(N) RMS(q̇_d)) of the thesis, the uncalibrated model and
    the calibrated one against f, per joint and load (the reference rates of docs/mechanisms.json)."""
    import json
    import os
    from . import selection
    from .fmu import ROOT
    path = ROOT / "docs" / "mechanisms.json"
    if not path.exists():
        return
    rates = json.loads(path.read_text())["rms_rates_deg_s"]
    fig = figs / "lag_vs_f.png"
    selection.lag_figure(data, rates, fig)
    w("## The error against the joint rate\n")
    w("The equivalent lag L = ||e|| / (sqrt(N) RMS(q̇_d)) of each ABS circle cell (N samples of 0.8 ms in one "
      "period, q̇_d the reference joint rate): the lag for which the error would be e ≈ L q̇_d. The thesis's L is "
      "nearly flat in f, an error proportional to the joint rate; docs/mechanisms.md finds the mechanism. Median "
      "over the radii r = 0.05 ... 0.2 m:\n")
    for line in selection.lag_table(data, rates):
        w(line)
    w(f"\n![L against f]({os.path.relpath(fig, rel_to)})\n")


def render(data: dict, doc: Path, figs: Path) -> str:
    links = figures(data, figs, doc.parent)
    fit, pv, tm, s = data["fit"], data["provenance"], data["timing"], data["settings"]
    stats, bstats = data["stats"], data["baseline_stats"]
    held = s["held_out"]
    L = []
    w = L.append
    title = "Calibrated virtual robot: friction, play, delay and noise identified from the thesis's experiments"
    if data.get("synthetic"):
        title = "Calibration against synthetic tables (recovery of known parameters)"
    src = f"{doc.parent.name}/{doc.stem}.json"
    opts = "" if (doc.parent.name, doc.stem) == ("docs", "calibration") else f" --json {src} --doc {doc.parent.name}/{doc.name}"
    if data["settings"].get("bounds") == "wide" and not data.get("synthetic"):
        title += " (wide bounds: what the data ask for; the twin is the plausible fit of calibration.md)"
    w(f"# {title}\n")
    w(f"Generated by `scripts/calibrate.py` (commit {pv['commit']}, {pv['date']}, {pv['machine']}) from "
      f"`{src}`; `scripts/calibrate.py --render{opts}` regenerates this page and the figures from the "
      f"JSON alone. {'Quick mode (reduced grid and optimizer budget). ' if s['quick'] else ''}"
      f"Norms are the thesis's: the 2-norm of the sampled joint-error sequence in degrees over one run "
      f"(docs/results_fmu.md), of the angle the encoders measure: the thesis's encoders are in the motors, so with "
      f"play it is the plant's motor_angle, not the link angle (fivebar.metrics).\n")

    # -- summary
    med_held = [stats[t]["median_rel_error"] for t in held if t in stats]
    ordf = [stats[t]["order_fraction"] for t in held if t in stats and math.isfinite(stats[t]["order_fraction"] or float("nan"))]
    met_med = [t for t in held if t in stats and stats[t]["median_rel_error"] <= TARGET_MEDIAN]
    met_ord = [t for t in held if t in stats and (stats[t]["order_fraction"] or 0) >= TARGET_ORDER]
    w("## Summary\n")
    w(f"* Fitted: {', '.join(p['key'] for p in fit['params'])} and the computation delay "
      f"({fit['n_params']} global parameters, no per-cell parameters) to the {fit['n_residuals']} per-joint norms "
      f"of Table {s['fit_table']} ({TABLE_WHAT.get(s['fit_table'])}, laws {', '.join(s.get('fit_laws', s['laws']))}). "
      f"RMS of ln(ours/thesis) at the optimum: {fit['rms_log_error']:.3f} "
      f"(uncalibrated: {_rms_log(data['baseline'][s['fit_table']]):.3f})"
      + ("; fit bounds: the plausible ranges of the data sheets" if s.get("bounds") == "plausible" else "") + ".")
    w(f"* Held-out tables {', '.join(held)}, predicted without refitting: median relative error "
      + ", ".join(f"{t} {_pct(stats[t]['median_rel_error'])}" for t in held if t in stats)
      + f" (target ≤ {_pct(TARGET_MEDIAN, 0)}: met by {len(met_med)} of {len(med_held)}); ordering of "
      "neighbouring radii and loads reproduced in "
      + ", ".join(f"{t} {_pct(stats[t]['order_fraction'], 0)}" for t in held if t in stats)
      + f" of the pairs (target ≥ {_pct(TARGET_ORDER, 0)}: met by {len(met_ord)} of {len(ordf)}).")
    q = data["qualitative"]
    for k in ("ABS<BS@0.2/100,0.2Hz", "APD<PD@0.2/100,0.2Hz"):
        if k in q:
            a, b = k.split("@")[0].split("<")
            o, t = q[k]["ours"], q[k]["thesis"]
            by_dae = [x for x in (a, b) if data["predictions"].get("5-7", {}).get(f"5-7/{x}/0.2/100", {})
                      .get("formulation") == "ggl"]
            w(f"* {a} vs {b} at r = 0.2 m, f = 0.2 Hz, 100 g (average norm"
              + (f"; {' and '.join(by_dae)} by the GGL DAE, the reduced ODE stops near the singular set" if by_dae else "")
              + f"): ours {o[0]:.3f} vs {o[1]:.3f} deg "
              f"({'adaptive better' if q[k]['ours_adaptive_better'] else 'adaptive not better'}), thesis "
              f"{t[0]:.3f} vs {t[1]:.3f} deg ({'adaptive better' if q[k]['thesis_adaptive_better'] else 'adaptive not better'}).")
        else:
            a, b = k.split("@")[0].split("<")
            why = [f for f in data.get("failures") or [] if f.startswith(f"5-7/{a}/0.2/100 ") or f.startswith(f"5-7/{b}/0.2/100 ")]
            ode = s.get("formulation") == "ode" and s.get("bounds") == "plausible"
            w(f"* {a} vs {b} at r = 0.2 m, f = 0.2 Hz, 100 g: not evaluated, the calibrated loop fails in this cell"
              + (f": {why[0][:400]}" if why else "")
              + (" (the reduced ODE of the fit stops where a run nears the singular set; the DAE passes through it: "
                 f"`scripts/cosim.py --twin --formulation ggl --controller {a} --task circle --radius 0.2 "
                 "--frequency 0.2 --load 100`)" if ode else "") + ".")
    gr = q.get("load_growth", {})
    if gr:
        w("* The average norm grows from one load to the next in "
          + ", ".join(f"{v['ours']} of {v['pairs']} pairs (thesis {v['thesis']}) in Table {t}" for t, v in gr.items()) + ".")
    w(f"* Calibration wall time: {tm['fit_wall_s'] / 60:.1f} min for the fit ({tm['runs_fit']} closed-loop runs, "
      f"{tm['sim_s_fit']:.0f} s simulated, {s['workers']} {'process' if s['workers'] == 1 else 'Dask worker processes'} "
      f"on {pv['machine']}); {tm['total_wall_s'] / 60:.1f} min with the predictions, the uncalibrated baseline and "
      f"the GGL check ({tm['runs_total']} runs)"
      + (f"; {data['cache']['hits']} of them came from the run cache (requests for runs computed before, by an earlier "
         f"session or earlier in this one), {data['cache']['misses']} were computed in this session"
         if (data.get("cache") or {}).get("hits") else "") + ".")
    w("")
    if data.get("synthetic"):
        _synthetic(w, data)
    # -- verdict
    w("## What the fit says\n")
    w(_verdict(data))
    if data["settings"].get("bounds") == "plausible":
        w("\nThe same fit without the plausible bounds (what the data ask for, to the physical limits): "
          "`scripts/calibrate.py --bounds wide --json docs/calibration_wide.json --doc docs/calibration_wide.md`, "
          "[calibration_wide.md](calibration_wide.md).")
    w("")
    _lag(w, data, figs, doc.parent)
    if data.get("probe"):
        _probe(w, data["probe"], s.get("sensors", "link side"))
    # -- parameters
    w("## Fitted parameters\n")
    w("| parameter | FMU variable | value | 95 % interval (Jacobian) | 95 % interval (cell bootstrap) | fit bounds | "
      "plausible range | in it |")
    w("|---|---|---|---|---|---|---|---|")
    for p in fit["params"]:
        w(f"| {p['key']} | {p['role']}.{p['var']} | {_g(p['value'])} {p['unit']}{' (at bound)' if p['at_bound'] else ''} | "
          f"{_interval(p, 'jacobian')} | {_interval(p, 'bootstrap')} | {_g(p['bounds'][0], 2)} – "
          f"{_g(p['bounds'][1], 2)} | {_g(p['plausible'][0], 2)} – {_g(p['plausible'][1], 2)} | "
          f"{'yes' if p['plausible_ok'] else '**no**'} |")
    d = fit["delay"]
    lo, hi = K.DELAY_PLAUSIBLE
    w(f"| delay | controller.computation_delay | {d['value']} samples ({0.8 * d['value']:.1f} ms) | "
      f"{{{', '.join(str(x) for x in d['ci'])}}} (profile) | — | {min(int(k) for k in d['profile'])} – "
      f"{max(int(k) for k in d['profile'])} | {lo} – {hi} | {'yes' if lo <= d['value'] <= hi else '**no**'} |")
    w("")
    w("Delay profile (cost ½Σr² at the continuous optimum for each delay): "
      + ", ".join(f"d = {k}: {_g(v, 5)}" for k, v in sorted(d["profile"].items(), key=lambda kv: int(kv[0])))
      + f". The delay's interval is the set of delays within the χ²(1) 95 % threshold of the best.\n")
    nun = fit["n_unidentified"]
    unident = f"; {nun} direction(s) not determined by the data" if nun else ""
    w(f"Singular values of the Jacobian (in ln-parameter units): {', '.join(_g(v, 3) for v in fit['singular_values'])}"
      f"{unident}. "
      f"Residual variance s² = {_g(fit['s2'], 3)} (of ln(ours/thesis)). The Jacobian interval is exp(ln p ± 1.96 σ) "
      f"with σ² from s² (JᵀJ)⁻¹; the bootstrap resamples the fit table's cells {s['n_boot']} times (one "
      f"Gauss-Newton step from the optimum per resample), so it also sees how unevenly the cells pull. An interval "
      f"wider in ln p than the parameter's fit bounds, or one along a direction the Jacobian does not determine, "
      f"is reported as unbounded: the data do not identify that parameter within its bounds"
      + (f" ({', '.join(un)})" if (un := [p['key'] for p in fit['params'] if not identified(p, 'jacobian')]) else "")
      + ".\n")
    w("Sources of the plausible ranges:\n")
    seen = set()
    for p in fit["params"]:
        if p["source"] not in seen:
            seen.add(p["source"])
            w(f"* {p['key'].rstrip('12')}: {p['source']}.")
    w(f"* delay: {d['source']}.")
    w("")
    # -- per table
    w("## Fit and predictions per table\n")
    w("Relative error |ours/thesis − 1| over the per-joint values of the table; ratio = ours/thesis; ordering = "
      "neighbouring radii (same load) and loads (same radius, trajectory or move) whose difference has the thesis's "
      "sign, per law and joint. Uncalibrated = the same loop with none of the fitted effects (docs/results_fmu.md's "
      "virtual experiment on the same plant formulation).\n")
    w("| table | what | values | median rel. error | worst rel. error | median ratio | ordering | uncalibrated: median "
      "rel. error / median ratio / ordering |")
    w("|---|---|---|---|---|---|---|---|")
    for t in [s["fit_table"]] + held:
        if t not in stats:
            continue
        x, b = stats[t], bstats[t]
        failed = ", ".join(([f"{x['failed']} failed"] if x["failed"] else [])
                           + ([f"{x['dae']} by the DAE"] if x.get("dae") else []))
        failed = f" ({failed})" if failed else ""
        what = TABLE_WHAT.get(t, "")
        fl = s.get("fit_laws", s["laws"])
        if t == s["fit_table"] and list(fl) != list(s["laws"]):
            what += f"; fitted: {', '.join(fl)}, the other laws predicted"
        w(f"| {t} | {what} | {x['n']}{failed} | "
          f"{_pct(x['median_rel_error'])} | {_pct(x['worst_rel_error'])} | {_g(x['median_ratio'], 3)} | "
          f"{x['order_agree']}/{x['order_pairs']} ({_pct(x['order_fraction'], 0)}) | {_pct(b['median_rel_error'])} / "
          f"{_g(b['median_ratio'], 3)} / {b['order_agree']}/{b['order_pairs']} |")
    w("")
    fc = data["formulation_check"]
    w(f"Plant formulation: the fit runs the reduced ODE (formulation 3, ARKODE explicit Runge-Kutta), about 8 times "
      f"cheaper per step than the GGL DAE (docs/performance.md). At the optimum, the GGL DAE gives the same norms to a "
      f"median relative difference of {_g(fc['median_rel'], 2)} (largest {_g(fc['max_rel'], 2)}) over {fc['values']} "
      f"values of {fc['cells']} cells of Table {s['fit_table']} (r = 0.05 and 0.2 m, 0 and 261 g, ABS and PD), "
      f"against the fit's residual scatter s = {math.sqrt(fit['s2']):.2f} in ln(ours/thesis). The difference comes from the encoder "
      f"quantization, which turns last-bit differences between the integrators into one-count differences of a "
      f"measurement, and the play's limit cycle, which grows them. "
      + ("Where the reduced ODE stops near the singular set (the r = 0.2 m circles), the fit's runs too are run "
         "again with the GGL DAE (`--ggl-where-ode-stops`)." if s.get("ggl_where_ode_stops") else
         "Where the reduced ODE stops near the singular set (the r = 0.2 m circles), a run of the fit counts as "
         "failed (a factor-20 error per value); the predictions run such cells with the GGL DAE († below; "
         "`--ggl-where-ode-stops` does it in the fit too).")
      + "\n")
    # -- per-table values
    w("## The cells\n")
    for t in [s["fit_table"]] + held:
        cells = data["predictions"].get(t)
        if not cells:
            continue
        dae = any(v.get("formulation") == "ggl" for v in cells.values())
        w(f"Table {t} ({TABLE_WHAT.get(t, '')}): calibrated / uncalibrated (thesis), q1 and q2"
          + ("; † the calibrated run fails in the reduced ODE (it stops near the singular set) and the value is the "
             "GGL DAE's" if dae else "") + ".\n")
        w("| row | law | q1 | q2 |")
        w("|---|---|---|---|")
        for cid, v in cells.items():
            b = data["baseline"][t][cid]
            cols = []
            for j in (0, 1):
                o = "failed" if v["ours"] is None else f"{v['ours'][j]:.3f}" + ("†" if v.get("formulation") == "ggl" else "")
                ob = "failed" if b["ours"] is None else f"{b['ours'][j]:.3f}"
                cols.append(f"{o} / {ob} ({v['thesis'][j]:.3f})")
            w(f"| {v['row']} | {v['law']} | {cols[0]} | {cols[1]} |")
        w("")
    # -- twin
    tw = data["twin"]
    w("## The twin: the calibrated robot as a preset\n")
    ode = tw["formulation"] != "ggl"
    w(f"`scripts/cosim.py --twin` runs the README loop (ABS, circle r = 0.15 m, f = 0.1 Hz, 100 g) as the calibrated "
      f"robot; `--twin` with other options runs any task with it. The preset is these start values on top of the "
      f"chapter-5 virtual experiment ({tw['settings']}), plant formulation `{tw['formulation']}`"
      + (" (where the reduced ODE stops near the singular set, `--twin` runs the cell again with the GGL DAE and "
         "says so, as the predictions above do: † cells)" if ode else "")
      + f", Gauss-Seidel order "
      f"and the direct motor (output_mode 1) as in the calibration. The same values are the SSP parameter set "
      f"`ssp/parameters/twin.*.ssv` (`scripts/ssp.py run --case twin`"
      + ("; its plant is the GGL DAE, which an SSP master can run through every cell" if ode else "")
      + "; in libcosim's Jacobi master the torque "
      f"reaches the plant one step later than in the calibration). Python: `fivebar.twin.preset_param_args()`.\n")
    w("| FMU | variable | start value |")
    w("|---|---|---|")
    names = {"plant": "ParallelRobot", "motor": "DCMotors", "controller": "controller (all four laws)"}
    for role in ("plant", "motor", "controller"):
        for k, v in sorted(tw["values"].get(role, {}).items()):
            w(f"| {names[role]} | {k} | {v!r} |")
    w("")
    # -- figures
    w("## Figures\n")
    w("Predicted vs measured, one point per law, cell and joint; calibrated in colour, uncalibrated in grey.\n")
    for ln in links:
        w(ln + "\n")
    # -- optimizer trace
    w("## Optimizer\n")
    w(f"Screening: the documented start point and {s['n_screen']} scrambled Sobol points (seed {s['seed']}) of the "
      f"ln-parameter box, at each delay {_delays_screened(fit)}; costs {_screen_costs(fit)}. "
      f"least_squares (trf, forward-difference Jacobian with step {s['fd_step']} in ln p, its columns run as one "
      f"parallel batch, at most {s['max_nfev']} evaluations per start) from the best {s['n_starts']}:\n")
    w("| start | delay | cost at start → at end | f / J evaluations | status |")
    w("|---|---|---|---|---|")
    for i, r in enumerate(fit["starts"]):
        c0 = next((x["cost"] for x in fit["screening"]
                   if x["x"] == r["start"] and x.get("delay", 1) == r["delay"]), None)
        w(f"| {i + 1} | {r['delay']} | {_g(c0, 4)} → {_g(r['cost'], 4)} | {r['nfev']} / {r['njev']} | {r['message']} |")
    w("")
    if data.get("failures"):
        w("Runs that failed during the fit (an unstable parameter set drives the robot into a singularity; such a run "
          f"counts as a factor-20 error per value): {len(data['failures'])}, e.g. {data['failures'][0][:300]}\n")
    return "\n".join(L).rstrip() + "\n"


def _delays_screened(fit: dict) -> str:
    return ", ".join(str(d) for d in sorted({x.get("delay", 1) for x in fit["screening"]}))


def _screen_costs(fit: dict) -> str:
    """The screening costs, grouped by delay."""
    by = {}
    for x in fit["screening"]:
        by.setdefault(x.get("delay", 1), []).append(_g(x["cost"], 4))
    return "; ".join(f"d = {d}: {', '.join(c)}" for d, c in sorted(by.items()))


def _rms_log(cells: dict) -> float:
    r = []
    for v in cells.values():
        if v["ours"] is None:
            r += [math.log(20.0)] * 2
            continue
        r += [math.log(o / m) for o, m in zip(v["ours"], v["thesis"]) if o > 0]
    return math.sqrt(sum(x * x for x in r) / len(r)) if r else float("nan")


def _probe(w, probe, sensors):
    w("## Gear play in this loop: stability and load\n")
    w("The ABS loop with play in both gears (ParallelRobot `backlash1`, `backlash2`), measured: the README cell and "
      "the r = 0.05 m circle without and with the heaviest load, f = 0.1 Hz, for several contact dampings "
      "(`gear_damping`; the FMU's default is 2 N.m.s/rad) and Coulomb frictions.\n")
    w("| cell | play (rad) | gear_damping (N.m.s/rad) | friction_coulomb1,2 (N.m) | norms q1, q2 (deg) |")
    w("|---|---|---|---|---|")
    for o in probe:
        res = (f"{o['norms'][0]:.3f}, {o['norms'][1]:.3f}" if "norms" in o
               else f"failed at t = {_g(o.get('failed_at'), 4)} s")
        w(f"| {o['row']} | {_g(o['play'], 3)} | {_g(o['damping'], 3)} | {_g(o['coulomb'], 3)} | {res} |")
    w("")
    fails = [o for o in probe if "norms" not in o and o["play"] > 0]
    ok = [o for o in probe if "norms" in o and o["play"] > 0]
    if not fails:
        w("Every probed loop with play runs (the loop reads the encoders and the motors' back EMF at the motor side, "
          "fivebar.loop.SENSORS, as on the real robot, whose encoders count the motor shafts: 1000 pulses per motor "
          "revolution, section 5.1).\n")
    if fails and sensors == "motor side":
        dmax = max(o["damping"] for o in fails)
        w(f"With play and a contact damping of at most {_g(dmax, 3)} N.m.s/rad the loop does not survive one period, "
          "although it reads the motor side.\n")
    if fails and sensors != "motor side":
        dmax = max(o["damping"] for o in fails)
        w(f"With play and a contact damping of at most {_g(dmax, 3)} N.m.s/rad the loop does not survive one period "
          "(the robot is thrown out of its workspace). The controller measures the link angles (the plant's q1, q2), "
          "so the play sits between the actuator and the sensor, and the motor side has no damping of its own: "
          "DCMotors computes (5.2) with the link rate it is wired to, so the back-EMF damping G² Kt Ke / R = 8.0 "
          "N.m.s/rad acts on the link, not on the motor inertia. Only a contact damping of the size of that "
          "electrical damping keeps the loop stable; this is why the contact damping is a fitted parameter, and why "
          "its value is no gear's. The real robot's encoders count the motor shafts (1000 pulses per motor revolution, "
          "section 5.1), which puts its play outside the measured loop; a motor-side measurement (the plant's "
          "motor_angle locals as outputs wired to the controller) and the motor's back-EMF at the motor rate "
          "are what this loop lacks to carry play faithfully.\n")
    if ok:
        by = {}
        for o in ok:
            by.setdefault((o["play"], o["damping"], o["coulomb"]), {})[o["row"]] = o["norms"]
        for (pl, dm, fc), rows in sorted(by.items()):
            if "0.05/0" in rows and "0.05/261" in rows:
                a, b = rows["0.05/0"], rows["0.05/261"]
                w(f"* play {_g(pl, 3)} rad, damping {_g(dm, 3)}, friction {_g(fc, 3)} N.m: r = 0.05 m norms "
                  f"{a[0]:.2f}/{a[1]:.2f} deg at 0 g, {b[0]:.2f}/{b[1]:.2f} deg at 261 g.")
        # how much the play itself moves the norms: cells probed at two plays, same damping and friction
        pairs = []
        for (pl, dm, fc), rows in by.items():
            for (pl2, dm2, fc2), rows2 in by.items():
                if (dm2, fc2) == (dm, fc) and pl2 > pl:
                    for row in set(rows) & set(rows2):
                        for a, b in zip(rows[row], rows2[row]):
                            pairs.append((pl, pl2, abs(b / a - 1.0)))
        if pairs:
            lo, hi = min(p[0] for p in pairs), max(p[1] for p in pairs)
            ch = max(p[2] for p in pairs)
            w(f"\nBetween the probed plays ({_g(lo, 3)} – {_g(hi, 3)} rad), at the same damping and friction, the "
              f"norms differ by at most {_pct(ch)}"
              + (": with the encoders at the motor side the play lies outside the measured loop, and the error they "
                 "see is set by the friction and the load, not by the play. A fit to the encoders' errors therefore "
                 "determines the play poorly (its interval below)." if sensors == "motor side" and ch < 0.1 else ".")
              + "\n")


def _synthetic(w, data):
    sy = data["synthetic"]
    w("## Recovery of known parameters\n")
    w(f"The \"measured\" tables are the model's own with the parameters below and delay {sy['delay']}, noise seed "
      f"{sy['seed']} (the fit uses another noise realisation), each value scattered by a log-normal factor of "
      f"σ = {sy.get('scatter', 0)}.\n")
    w("| parameter | true | fitted | 95 % interval (Jacobian) | inside |")
    w("|---|---|---|---|---|")
    for p in data["fit"]["params"]:
        t = sy["truth"][p["key"]]
        if identified(p, "jacobian"):
            lo, hi = p["ci_jacobian"]
            inside = "yes" if lo <= t <= hi else "no"
        else:
            inside = "— (not identified)"
        w(f"| {p['key']} | {_g(t)} | {_g(p['value'])} | {_interval(p, 'jacobian')} | {inside} |")
    w(f"| delay | {sy['delay']} | {data['fit']['delay']['value']} | {data['fit']['delay']['ci']} | "
      f"{'yes' if sy['delay'] in data['fit']['delay']['ci'] else 'no'} |")
    w("")


def _implausible(p: dict) -> str:
    lo, hi = p["plausible"]
    return f"{p['key']} = {_g(p['value'], 3)} {p['unit']} (plausible {_g(lo, 2)} – {_g(hi, 2)})"


def _at_bounds(fit: dict, s: dict) -> str:
    """The parameters the optimum pushes to a bound of the fit: at an upper bound of the plausible
    ranges, the data ask for more of that effect than a real drive train has; at a lower bound,
    for none of it."""
    def up(p):
        return p["value"] >= math.sqrt(p["bounds"][0] * p["bounds"][1])
    at = [p for p in fit["params"] if p.get("at_bound")]
    if not at:
        return ""
    where = "plausible ranges" if s.get("bounds") == "plausible" else "fit bounds"
    hi = [p for p in at if up(p)]
    lo = [p for p in at if not up(p)]
    text = lambda ps: ", ".join(f"{p['key']} = {_g(p['value'], 3)} {p['unit']}" for p in ps)
    out = []
    if hi:
        out.append(f"The optimum sits at the upper end of the {where} for {text(hi)}: the data ask for more of "
                   + ("these effects" if len(hi) > 1 else "this effect") + " than the bounds allow. ")
    if lo:
        out.append(f"It sits at the lower end for {text(lo)}: the data do not ask for "
                   + ("these effects" if len(lo) > 1 else "this effect") + ". ")
    return "".join(out)


def _verdict(data: dict) -> str:
    """The honest paragraph: targets met or not, which parameters sit outside their plausible
    range, and what the pattern of the remaining error says is missing."""
    fit, stats, s = data["fit"], data["stats"], data["settings"]
    held = [t for t in s["held_out"] if t in stats]
    out = []
    ok_med = all(stats[t]["median_rel_error"] <= TARGET_MEDIAN for t in held)
    ok_ord = all((stats[t]["order_fraction"] or 0) >= TARGET_ORDER for t in held if stats[t]["order_pairs"])
    implaus = [p for p in fit["params"] if not p["plausible_ok"]]
    if ok_med and ok_ord and not implaus:
        out.append("The targets are met with physically plausible parameters: every held-out table is predicted to a "
                   f"median relative error ≤ {_pct(TARGET_MEDIAN, 0)} and its ordering in ≥ {_pct(TARGET_ORDER, 0)} of "
                   "the neighbouring pairs.")
    else:
        miss = [t for t in held if stats[t]["median_rel_error"] > TARGET_MEDIAN]
        out.append("**The thesis's numbers are not reached"
                   + (" with physically plausible parameters" if implaus else "")
                   + ".** "
                   + (f"Held-out tables above the {_pct(TARGET_MEDIAN, 0)} median target: "
                      + ", ".join(f"{t} ({_pct(stats[t]['median_rel_error'])}, median ratio ours/thesis "
                                  f"{_g(stats[t]['median_ratio'], 3)})" for t in miss) + ". " if miss else "")
                   + ("The best fit needs " + ", ".join(_implausible(p) for p in implaus) + ". " if implaus else "")
                   + _at_bounds(fit, s))
    # the ratio ours/thesis per circle frequency: a trend says the missing effect scales with speed
    circ = [(t, f) for t, f in (("5-3", 0.05), (s["fit_table"], 0.1), ("5-7", 0.2)) if t in stats]
    if len(circ) >= 2:
        rs = [stats[t]["median_ratio"] for t, _ in circ]
        out.append("Median ratio ours/thesis on the circles by frequency: "
                   + ", ".join(f"f = {f:g} Hz {_g(r, 3)}" for (_, f), r in zip(circ, rs)) + ". ")
        if rs[-1] < 0.8 * rs[0]:
            out.append("The model falls further behind at higher speed: the missing error grows faster with the "
                       "joint rates than friction, play and delay make it grow.")
        elif rs[-1] > 1.25 * rs[0]:
            out.append("The model overshoots at higher speed: its error grows faster with the joint rates than the "
                       "thesis's.")
        else:
            out.append("The ratio is about the same at every speed: the fitted effects scale with speed as the "
                       "thesis's errors do.")
    if "5-9" in stats:
        out.append(f" Line and square (Table 5-9): median ratio {_g(stats['5-9']['median_ratio'], 3)}; these paths have "
                   "corners and long constant-speed segments, so their errors are dominated by what happens at the "
                   "direction changes.")
    if "5-1" in stats:
        out.append(f" Set point (Table 5-1): median ratio {_g(stats['5-1']['median_ratio'], 3)}; a steady-state error at "
                   "rest is set by static friction and play against the integral-free laws, the effects the fit can "
                   "only see through the circles.")
    return "".join(out)


def write_twin_ssv(data: dict) -> list[Path]:
    """ssp/parameters/twin.*.ssv from the committed preset (docs/calibration.json, fivebar.twin)."""
    from .ssp import SSP_SRC, generate_parameter_sets
    return generate_parameter_sets(SSP_SRC / "parameters", only=["twin"])
