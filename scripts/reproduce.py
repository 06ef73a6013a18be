#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Thesis reproduction through the FMUs (fmpy closed loop, runs distributed with Dask):
chapter 3 set point (Table 3-1), chapter 4 circle Cases 1-3 (Table 4-1), line and square,
chapter 5 virtual experiment (Tables 5-1 .. 5-10). Writes docs/results_fmu.md, each table
cell "ours (thesis)", with the figures of a few runs in docs/figures/fmu/.

  .venv/bin/python scripts/reproduce.py                  # everything, 2 local Dask workers
  .venv/bin/python scripts/reproduce.py --scheduler tcp://host:8786
  .venv/bin/python scripts/reproduce.py --only ch3,ch4 --serial
  .venv/bin/python scripts/reproduce.py --engine fmu     # the ctypes loop over the FMU binaries

--engine native (the default) runs the same closed loop over the same models in Rust (fivebar.native:
the FMU loop's signals bit for bit, python/tests/test_native.py), many runs per Dask task.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import platform
import subprocess
import sys
from pathlib import Path

from fivebar import cases as C
from fivebar import tables as T
from fivebar.native import engine_arg, run_cases_with
from fivebar.fmu import ROOT

OUT = ROOT / "docs" / "results_fmu.md"
FIG = ROOT / "docs" / "figures" / "fmu"


def git_rev():
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True).stdout.strip()
    except Exception:
        return "?"


def figures(engine="native"):
    """Figures of two representative runs (re-run here with the signals kept)."""
    from fivebar.plots import all_figures
    from fivebar.runner import run_case
    FIG.mkdir(parents=True, exist_ok=True)
    made = []
    for c, stem, title in [
        (C.case("f1", "ABS", "circle", 0.2, 0.2, 100, settings=C.TRACKING_EXP), "ch5_ABS_circle_r0.2_f0.2_100g",
         "ABS, circle r = 0.2 m, f = 0.2 Hz, 100 g (chapter 5, Case 4)"),
        (C.case("f2", "ABS", "square", load=100, settings=C.TRACKING_EXP), "ch5_ABS_square_100g",
         "ABS, square, 100 g (chapter 5)"),
        (C.chapter5_setpoint()[1], "ch5_ABS_setpoint_100g", "ABS, set point 1 -> 2 -> 1, 100 g (chapter 5)"),
    ]:
        r = run_case(c, keep=True, engine=engine)
        r["result"].meta["title"] = title
        made += all_figures(r["result"], FIG, stem)
    return made


def honest(res: dict) -> str:
    stats = T.grid_stats(res)
    marg = T.adaptive_margins(res)
    tg = T.thesis_growth()
    rust = T.compare_with_rust(res, T.parse_rust_results(ROOT / "docs" / "results.md"))
    wo, wt = stats["wins_ours"], stats["wins_thesis"]
    g, gm = marg["grow"], marg["median"]
    lg = stats["load261_over_load0_median"]
    pct = lambda x: f"{100 * x:+.2f} %"  # noqa: E731

    def nav(i):
        x = res.get(i)
        return x["norms"]["norm_avg_deg"] if x and "error" not in x else None
    base = {law: nav(f"ch5/circle/{law}/f0.2/r0.2/load261") for law in ("ABS", "BS")}
    tau = {law: nav(f"ch5s/{law}/tau0.01") for law in ("ABS", "BS")}
    nq = {law: nav(f"ch5s/{law}/noquant") for law in ("ABS", "BS")}
    hard = {law: nav(f"ch5/circle/{law}/f0.2/r0.2/load261") for law in C.LAWS}
    d0 = {law: nav(f"ch5s/{law}/delay0") for law in C.LAWS}
    if all(v is not None for v in list(hard.values()) + list(d0.values())):
        rel = lambda a, b: (a - b) / b  # noqa: E731
        timing = ("* **Timing.** Chapter 5 runs with the one-sample computation delay (`computation_delay` = 1, "
                  "the FMUs' default: the voltage computed from the measurement at t_k is applied from t_k+1; "
                  "docs/control.md section 8a). On the hardest circle (r = 0.2 m, f = 0.2 Hz, 261 g) the average "
                  "norms with the delay / with zero delay are "
                  + ", ".join(f"{law} {hard[law]:.4f} / {d0[law]:.4f}" for law in C.LAWS)
                  + f" deg (the delay changes them by {pct(min(rel(hard[x], d0[x]) for x in C.LAWS))} to "
                  f"{pct(max(rel(hard[x], d0[x]) for x in C.LAWS))}). Adaptive vs non-adaptive there: ABS vs BS "
                  f"{pct(rel(hard['ABS'], hard['BS']))} with the delay, {pct(rel(d0['ABS'], d0['BS']))} without; "
                  f"APD vs PD {pct(rel(hard['APD'], hard['PD']))} and {pct(rel(d0['APD'], d0['PD']))}. The tables "
                  "before this timing model (zero delay, the velocity filter started at 0) are in the git history "
                  "of this file.")
    else:
        timing = "* **Timing.** (the zero-delay sensitivity runs are missing)"
    def dev(pairs):
        d = [abs(o / t - 1.0) for o, t in pairs if o is not None and t]
        return (100 * min(d), 100 * max(d)) if d else (float("nan"), float("nan"))
    th31 = T.TABLES["3-1"]

    def ss(law, n, mv, j):
        x = res.get(f"ch3/{law}/case{n}")
        return x["steady"][mv][j] if x and "error" not in x else None
    col = {"ABS": (0, 2), "APD": (1, 3)}
    abs13 = dev([(ss("ABS", n, "D", j), th31[("D", n)][col["ABS"][j]]) for n in (1, 3) for j in (0, 1)])
    up = dev([(ss(law, n, "U", j), th31[("U", n)][col[law][j]]) for law in ("ABS", "APD") for n in (1, 2, 3)
              for j in (0, 1)])
    apd_d = dev([(ss("APD", n, "D", j), th31[("D", n)][col["APD"][j]]) for n in (1, 2, 3) for j in (0, 1)])
    ch3_failed = [k for k, r in res.items() if k.startswith("ch3/") and "error" in r]
    if all(v is not None for v in list(base.values()) + list(tau.values()) + list(nq.values())):
        sens = (f"What dominates the error in the sampled loop is the lag of the velocity filter (5.1): on the "
                f"hardest circle (r = 0.2 m, f = 0.2 Hz, 261 g) the ABS average norm is {base['ABS']:.3f} deg with "
                f"τ = 0.1 s and {tau['ABS']:.3f} deg with τ = 0.01 s (BS {base['BS']:.3f} and {tau['BS']:.3f}), while "
                f"switching the quantization off changes it to {nq['ABS']:.3f} deg. No parameter estimate removes "
                f"a filter lag, and with the high tracking gains (c = 20, 20, 80, 80) a 261 g point load is a small "
                f"disturbance: even with τ = 0.01 s ABS and BS differ by "
                f"{pct((tau['ABS'] - tau['BS']) / tau['BS'])}. The real robot's friction and backlash, which the "
                "thesis names, are what the adaptive laws there had to absorb.")
    else:
        sens = "(the sensitivity runs are missing)"
    rust_txt = (f"The Rust reproduction (docs/results.md, `reproduce_ch5`: core's closed loop without FMI, "
                f"its plant as stated there) agrees with these numbers to a median relative difference of "
                f"{rust['median']:.1e} (largest {rust['max']:.1e}) over the {rust['n']} circle, line and square "
                "averages both have; differences at this level come from the encoder quantization, which turns "
                "any last-bit difference (another integrator, another build of the sines) into a one-count "
                "difference of a measurement. "
                if rust else "")
    return f"""
### What agrees, what does not, and why

{rust_txt}Against the thesis's experiments the picture is mixed:

* **Size.** Our circle norms are {stats['ratio_median']:.2f} of the thesis's (median over {stats['n_ratios']}
  cells; range {stats['ratio_min']:.2f} to {stats['ratio_max']:.2f}); line and square are smaller still. The
  virtual experiment has the thesis's sampling (0.8 ms), velocity filter (5.1), encoder quantization,
  voltage conversion (5.2) with the 15 V limit and the backlash voltage compensation acting on a motor
  with the matching voltage dead zone, but no friction, no real gear backlash (play), no motor
  dynamics beyond (5.2), no sensor noise and a point-mass load: the effects the thesis itself names as
  the source of its errors (sections 5.1, 6.1, 6.2). Its numbers are "the best readings after many
  trials" (section 6.2) of a physical robot; ours are one deterministic run per cell.
* **Trends.** The error grows with the radius in {g['radius'][0]} of {g['radius'][1]} neighbouring pairs (thesis
  {tg['radius'][0]} of {tg['radius'][1]}), with the load in {g['load'][0]} of {g['load'][1]} (thesis {tg['load'][0]} of {tg['load'][1]}) and with the
  frequency in {g['frequency'][0]} of {g['frequency'][1]} (thesis {tg['frequency'][0]} of {tg['frequency'][1]}): one period at a higher frequency has
  fewer samples, so the 2-norm over a run can fall while the per-sample error rises. From 0 to 261 g
  our average norm grows by a factor (median over radius and frequency) ABS {lg['ABS']:.2f}, BS {lg['BS']:.2f},
  APD {lg['APD']:.2f}, PD {lg['PD']:.2f}.
* **Adaptive vs non-adaptive.** Here the adaptive laws are ahead of their non-adaptive peers by
  almost nothing: median relative difference of the average norm ABS vs BS {pct(gm['ABS-BS'])}, APD vs PD
  {pct(gm['APD-PD'])} (at 261 g and 0.2 Hz: {pct(gm['ABS-BS@261g,0.2Hz'])} and {pct(gm['APD-PD@261g,0.2Hz'])}); ABS is below BS in
  {wo['ABS<BS'][0]} of {wo['ABS<BS'][1]} circle cells and APD below PD in {wo['APD<PD'][0]} of {wo['APD<PD'][1]} (the thesis: {wt['ABS<BS'][0]} of {wt['ABS<BS'][1]} and
  {wt['APD<PD'][0]} of {wt['APD<PD'][1]}). The thesis's finding that adaptation pays at high speed with a load is
  **not** reproduced. {sens}
{timing}
* **Chapter 3.** With the idealised interface the set-point quasi-equilibria reproduce Table 3-1 for
  ABS Cases 1 and 3 downward within {abs13[0]:.1f}-{abs13[1]:.1f} % and the upward moves (that run) within
  {up[1]:.1f} %; the APD downward errors differ by {apd_d[0]:.0f}-{apd_d[1]:.0f} % (the thesis prints identical APD values
  for Cases 1 and 2, and for q1 and q2 in Case 3). Failed: {', '.join(ch3_failed) or 'none'}. ABS Case 2
  (c1 = c2 = 30, c3 = c4 = 1), sampled at 0.8 ms without a voltage limit, is unstable: when we looked,
  the voltages reached the 1e6 V cap and the link rates 1e4 rad/s within 30 ms before IDA failed to
  converge (the plant's message is below). The Rust ideal continuous-time loop still oscillates at
  10 s with these gains (docs/control.md).
* **Chapter 4.** Table 4-1's values (1e-3 "degree") are below anything a 2-norm over 6250 samples can
  give; they are of the size of our per-sample RMS error in radians (docs/control.md says the same for
  the Rust ideal loop). The ordering agrees: Case 3 (smaller gains) is about 3.6 times worse than
  Cases 1 and 2, which are equal to 1-2 %.
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--serial", action="store_true")
    ap.add_argument("--only", default="ch3,ch4,ch5sp,ch5")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--json", default=str(ROOT / "out" / "reproduce.json"))
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--from-json", default=None, help="rebuild the markdown from a previous run's JSON")
    engine_arg(ap)
    a = ap.parse_args(argv)
    parts = set(a.only.split(","))
    cases = []
    if "ch3" in parts:
        cases += C.chapter3()
    if "ch4" in parts:
        cases += C.chapter4()
    if "ch5sp" in parts:
        cases += C.chapter5_setpoint()
    if "ch5" in parts:
        cases += C.chapter5_grid() + C.chapter5_sensitivity()
    if a.from_json:
        d = json.loads(Path(a.from_json).read_text())
        results, info = d["results"], d["info"]
        ids = {c["id"] for c in cases}
        results = [r for r in results if r["id"] in ids]
    else:
        results, info = run_cases_with(a.engine, cases, scheduler=a.scheduler, workers=a.workers, serial=a.serial,
                                       desc="thesis runs")
    res = {r["id"]: r for r in results}
    sim = sum(r["duration"] for r in results)
    steps = sum(r["timing"]["steps"] for r in results)
    print(f"[reproduce] {len(results)} runs, {sim:.0f} s simulated, {steps} steps, {info['wall_s']:.1f} s wall on "
          f"{info['scheduler']}")
    if not a.from_json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"info": info, "results": results}, indent=1, default=str))
    figs = sorted(FIG.glob("*.png")) if a.no_figures else figures(a.engine)  # --no-figures keeps the existing ones

    md = []
    md.append("# Thesis reproduction through the FMUs (fmpy closed loop on Dask)\n")
    md.append(f"Generated by `scripts/reproduce.py` (commit {git_rev()}, {dt.datetime.utcnow():%Y-%m-%d %H:%M} UTC, "
              f"{platform.node() or 'this machine'}): {len(results)} closed-loop runs of the FMUs "
              f"(controller -> DCMotors -> ParallelRobot, GGL DAE plant, 0.8 ms communication step), "
              f"{sim:.0f} s simulated in {info['wall_s']:.0f} s wall on {info['scheduler']} "
              f"({'the native engine: the same loop over the same models in Rust, the FMU loop bit for bit' if info.get('engine') == 'native' else 'the ctypes loop over the FMU binaries'}). "
              "Every cell is **ours (thesis)**; the thesis's numbers are copied from its tables "
              "(checked against thesis.md by python/tests/test_thesis_tables.py). Norms are the thesis's: "
              "the 2-norm of the sampled joint-error sequence q_d - q in degrees over one run "
              "(circle: one period 1/f; line 6 s; square 8 s), and the average of q1 and q2. "
              "The Rust reproduction of the same tables is in docs/results.md. "
              "**Timing mode:** chapter 5 in the FMUs' default mode (controller `computation_delay` = 1, "
              "velocity filter (5.1) started from the reference's rate, DCMotors `output_mode` = 1 (direct), "
              "Gauss-Seidel order, docs/control.md section 8a); chapters 3 and 4 with `computation_delay` = 0, "
              "as the thesis's continuous-time simulations (with tau = 0 a delay destabilises the chapter-4 "
              "gains).\n")
    if "ch3" in parts:
        md.append("## Chapter 3: set point, Configuration 1 -> 2 -> 1 (Table 3-1)\n")
        md.append("Steady-state error q_d - q (degrees, signed) at the end of the downward (D, t = 5 s) and upward "
                  "(U, t = 10 s) movements, mean over the last 50 ms. The thesis simulates a continuous-time "
                  "controller with exact states and torque input; through the FMUs the controller is the sampled "
                  "chapter-5 one (0.8 ms, zero-order hold, voltage output through (5.2)) with "
                  "quantization, backlash compensation and saturation switched off and the velocity filter (5.1) "
                  "reduced to the backward difference (τ = 0), the closest sampled version of exact states; "
                  "Θ(0) and γ of section 3.2.\n")
        md.append(T.table_3_1(res) + "\n")
    if "ch4" in parts:
        md.append("## Chapter 4: circle r = 0.2 m, f = 0.2 Hz, Cases 1-3 (Table 4-1)\n")
        md.append("Our 2-norm / our RMS (thesis). The thesis's \"average 2-norm\" values (order 1e-3 degree) are far "
                  "below a 2-norm over 6250 samples of any error our sampled loop produces; the RMS column is "
                  "given to show the per-sample size. Same idealised interface as chapter 3.\n")
        md.append(T.table_4_1(res) + "\n")
        md.append("### Line and square (sections 4.2.2, 4.2.3, Case 1 gains; the thesis gives figures only)\n")
        md.append(T.table_ch4_paths(res) + "\n")
    if "ch5sp" in parts:
        t1, t2 = T.table_5_1(res)
        md.append("## Chapter 5: set point experiment (Tables 5-1, 5-2)\n")
        md.append("|q_d - q| at the end of each movement (degrees), section 5.2 gains, 0 and 100 g.\n")
        md.append("Table 5-1\n\n" + t1 + "\n\nTable 5-2 (average of q1 and q2)\n\n" + t2 + "\n")
    if "ch5" in parts:
        md.append("## Chapter 5: circle tracking (Tables 5-3 .. 5-8)\n")
        md.append("Section 5.3 gains (c = 20, 20, 80, 80; kp = 1600, kv = 80; γ; Θ(0) of 5.3), loads 0, 100, 161, "
                  "261 g. The thesis has no rows 0.2/161 and 0.2/261 at f = 0.2 Hz (—).\n")
        for f, (tn, ta) in T.CIRCLE_TABLES.items():
            t1, t2 = T.table_circle(res, f)
            md.append(f"### f = {f:g} Hz: Table {tn}\n\n{t1}\n\nTable {ta} (average)\n\n{t2}\n")
        t1, t2 = T.table_5_9(res)
        md.append("## Chapter 5: line and square (Tables 5-9, 5-10)\n\nTable 5-9\n\n" + t1 + "\n\nTable 5-10\n\n"
                  + t2 + "\n")
        md.append(honest(res))
    fails = T.failures(res)
    if fails:
        md.append("## Runs that failed\n")
        md.append("A failed run is a result: the FMU reported why (the cells show \"failed\" or —).\n")
        md.extend(f"* {f}" for f in fails)
        md.append("")
    md.append("\nThe thesis's own tables have three averages that are not the mean of their two joint columns "
              "(5-2 Upward/0 APD, 5-4 0.2/161 APD, 5-10 Line/0 ABS); they are shown as printed.\n")
    if figs:
        md.append("## Figures\n")
        for f in figs:
            md.append(f"![{f.stem}](figures/fmu/{f.name})\n")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text("\n".join(md))
    print(f"[reproduce] wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
