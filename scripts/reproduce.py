#!/usr/bin/env python3
"""Thesis reproduction through the FMUs (fmpy closed loop, runs distributed with Dask):
chapter 3 set point (Table 3-1), chapter 4 circle Cases 1-3 (Table 4-1), line and square,
chapter 5 virtual experiment (Tables 5-1 .. 5-10). Writes docs/results_fmu.md, each table
cell "ours (thesis)", with the figures of a few runs in docs/figures/fmu/.

  .venv/bin/python scripts/reproduce.py                  # everything, 2 local Dask workers
  .venv/bin/python scripts/reproduce.py --scheduler tcp://host:8786
  .venv/bin/python scripts/reproduce.py --only ch3,ch4 --serial
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import platform
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from fivebar import cases as C  # noqa: E402
from fivebar import tables as T  # noqa: E402
from fivebar.dist import run_cases  # noqa: E402
from fivebar.fmu import ROOT  # noqa: E402

OUT = ROOT / "docs" / "results_fmu.md"
FIG = ROOT / "docs" / "figures" / "fmu"


def git_rev():
    try:
        return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True).stdout.strip()
    except Exception:
        return "?"


def figures():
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
        r = run_case(c, keep=True)
        r["result"].meta["title"] = title
        made += all_figures(r["result"], FIG, stem)
    return made


def honest(stats: dict, res: dict) -> str:
    wo, wt = stats["wins_ours"], stats["wins_thesis"]
    g = stats["load261_over_load0_median"]
    return f"""
**What agrees and what does not.** Across the {stats['n_ratios']} circle cells with a thesis value, our
average norm divided by the thesis's has median {stats['ratio_median']:.3f} (range {stats['ratio_min']:.3f} to
{stats['ratio_max']:.3f}). In our runs ABS beats BS in {wo['ABS<BS'][0]} of {wo['ABS<BS'][1]} circle cells and
APD beats PD in {wo['APD<PD'][0]} of {wo['APD<PD'][1]}; in the thesis's tables the counts are
{wt['ABS<BS'][0]} of {wt['ABS<BS'][1]} and {wt['APD<PD'][0]} of {wt['APD<PD'][1]}. Going from no load to 261 g multiplies our
average norm by (median over radius and frequency) ABS {g['ABS']:.3f}, BS {g['BS']:.3f}, APD {g['APD']:.3f},
PD {g['PD']:.3f}.

Why they differ: the virtual experiment has the thesis's sampling (0.8 ms), velocity filter (5.1), encoder
quantization, voltage conversion (5.2) with the 15 V limit and the backlash voltage compensation, but its
plant has no backlash and no friction (the thesis names both as the reason for its errors, sections 5.1,
6.1 and 6.2), and its load is a point mass at the end effector. The compensation of section 5.1 adds
+0.05/+0.35 V and -0.65 V to the commanded voltage; on a plant without the dead zone it compensates for, it
is a disturbance of its own (switch it off with --param controller.backlash_compensation=0 to see the
difference). The thesis's numbers are "the best readings after many trials" (section 6.2) of a physical
robot; ours are one deterministic run per cell. The trends the thesis draws (errors grow with radius,
frequency and load) are checked by the numbers above, not assumed.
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
        cases += C.chapter5_grid()
    results, info = run_cases(cases, scheduler=a.scheduler, workers=a.workers, serial=a.serial, desc="thesis runs")
    res = {r["id"]: r for r in results}
    sim = sum(r["duration"] for r in results)
    steps = sum(r["timing"]["steps"] for r in results)
    print(f"[reproduce] {len(results)} runs, {sim:.0f} s simulated, {steps} steps, {info['wall_s']:.1f} s wall on "
          f"{info['scheduler']}")
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps({"info": info, "results": results}, indent=1, default=str))
    figs = [] if a.no_figures else figures()

    md = []
    md.append("# Thesis reproduction through the FMUs (fmpy closed loop on Dask)\n")
    md.append(f"Generated by `scripts/reproduce.py` (commit {git_rev()}, {dt.datetime.utcnow():%Y-%m-%d %H:%M} UTC, "
              f"{platform.node() or 'this machine'}): {len(results)} closed-loop runs of the FMUs "
              f"(controller -> DCMotors -> ParallelRobot, GGL DAE plant, 0.8 ms communication step), "
              f"{sim:.0f} s simulated in {info['wall_s']:.0f} s wall on {info['scheduler']}. "
              "Every cell is **ours (thesis)**; the thesis's numbers are copied from its tables "
              "(checked against thesis.md by scripts/tests/test_thesis_tables.py). Norms are the thesis's: "
              "the 2-norm of the sampled joint-error sequence q_d - q in degrees over one run "
              "(circle: one period 1/f; line 6 s; square 8 s), and the average of q1 and q2. "
              "The Rust reproduction of the same tables is in docs/results.md.\n")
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
        md.append(honest(T.grid_stats(res), res))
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
