"""Model selection of the twin (docs/model_selection.md): the calibrations of each candidate set of
mechanisms side by side, ranked by their held-out errors, the cross-validation (fit one circle
table, predict the others), and the equivalent lag L against f of the thesis, the uncalibrated
model and the twin (docs/figures/calibration/lag_vs_f.png).

Inputs are calibration JSONs (scripts/calibrate.py) and the reference rates of docs/mechanisms.json;
nothing here runs a simulation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import cases as C
from .calibration import CIRCLE_TABLE
from .mechanisms import TS, lag

TABLES = ("5-1", "5-3", "5-5", "5-7", "5-9")


def held_out_medians(data: dict) -> dict:
    """{table: median relative error} of a calibration JSON, and which table was fitted."""
    return {t: s["median_rel_error"] for t, s in data["stats"].items()}


def summary_row(name: str, data: dict) -> dict:
    fit = data["fit"]
    st = data["stats"]
    q = data["qualitative"]
    params = {p["key"]: p for p in fit["params"]}
    return {
        "name": name,
        "fit_table": data["settings"]["fit_table"],
        "params": [f"{k} = {p['value']:.3g} {p['unit']}{' (at bound)' if p['at_bound'] else ''}"
                   for k, p in params.items()] + [f"delay = {fit['delay']['value']} samples"],
        "rms_log_error": fit["rms_log_error"],
        "medians": {t: st[t]["median_rel_error"] for t in TABLES if t in st},
        "ordering": {t: st[t]["order_fraction"] for t in TABLES if t in st},
        "abs_better": q.get("ABS<BS@0.2/100,0.2Hz", {}).get("ours_adaptive_better"),
        "apd_better": q.get("APD<PD@0.2/100,0.2Hz", {}).get("ours_adaptive_better"),
        "outside_plausible": [k for k, p in params.items() if not p["plausible_ok"]],
    }


#: the issue's targets: median relative error of each held-out table and of the fitted one
TARGET_HELD, TARGET_FIT = 0.25, 0.20


def targets_met(row: dict) -> int:
    """How many tables meet their median target (held out ≤ 25 %, the fitted one ≤ 20 %)."""
    return sum(v <= (TARGET_FIT if t == row["fit_table"] else TARGET_HELD) for t, v in row["medians"].items())


def mean_held(row: dict) -> float:
    """The mean of the held-out tables' median relative errors."""
    return float(np.mean([v for t, v in row["medians"].items() if t != row["fit_table"]]))


def score(row: dict) -> tuple:
    """The selection criterion: most tables within their median target, then the lowest mean
    held-out median. (The mean alone is set by the worst table, the set point 5-1, whose error at
    rest no mechanism of the speed-proportional error touches.)"""
    return (-targets_met(row), mean_held(row))


def lags_of(data: dict, rates: dict, which: str = "predictions") -> dict:
    """{(law, f, r, load): [L1, L2]} (s) of the circle cells of a calibration JSON's predictions (or
    its baseline), and of the thesis, with N = one period of 0.8 ms samples."""
    ours, thesis = {}, {}
    for f, t in CIRCLE_TABLE.items():
        n = int(round(1.0 / f / TS))
        for cell in data[which].get(t, {}).values():
            r, load = cell["row"].split("/")
            w = rates.get(f"{f:g}/{float(r):g}")
            if w is None:
                continue
            key = (cell["law"], f, float(r), int(load))
            if cell["ours"] is not None:
                ours[key] = lag(cell["ours"], n, w)
            thesis[key] = lag(cell["thesis"], n, w)
    return {"ours": ours, "thesis": thesis}


def lag_figure(data: dict, rates: dict, path: Path, law: str = "ABS") -> None:
    """L against f for the thesis, the uncalibrated model and the twin: per joint (columns) and load
    (rows: 0 and 261 g), the median over the radii."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    twin = lags_of(data, rates, "predictions")
    base = lags_of(data, rates, "baseline")
    freqs = sorted(CIRCLE_TABLE)
    radii = sorted({k[2] for k in twin["thesis"]})
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, sharey=True)
    for i, load in enumerate((0, 261)):
        for j in range(2):
            ax = axes[i][j]
            for label, src, style in (("thesis", twin["thesis"], "k-o"), ("uncalibrated", base["ours"], "--s"),
                                      ("twin", twin["ours"], "-^")):
                ys = []
                for f in freqs:
                    xs = [src[(law, f, r, load)][j] for r in radii if (law, f, r, load) in src]
                    ys.append(np.median(xs) * 1e3 if xs else np.nan)
                ax.plot(freqs, ys, style, label=label)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xticks(freqs)
            ax.set_xticklabels([f"{f:g}" for f in freqs])
            ax.set_title(f"{law}, q{j + 1}, {load} g")
            ax.grid(True, which="both", alpha=0.3)
            if j == 0:
                ax.set_ylabel("equivalent lag L (ms)")
            if i == 1:
                ax.set_xlabel("f (Hz)")
    axes[0][1].legend()
    fig.suptitle("L = ||e|| / (sqrt(N) RMS(dq_d)): median over r = 0.05 ... 0.2 m")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def lag_table(data: dict, rates: dict) -> list[str]:
    """Median L (ms) per f, joint and load of the thesis, the uncalibrated model and the twin (ABS)."""
    twin = lags_of(data, rates, "predictions")
    base = lags_of(data, rates, "baseline")
    out = ["| load | joint | thesis L at 0.05 / 0.1 / 0.2 Hz (ms) | uncalibrated | twin |", "|---|---|---|---|---|"]
    for load in (0, 100, 161, 261):
        for j in range(2):
            cells = []
            for src in (twin["thesis"], base["ours"], twin["ours"]):
                v = []
                for f in sorted(CIRCLE_TABLE):
                    xs = [x[j] for k, x in src.items() if k[0] == "ABS" and k[1] == f and k[3] == load]
                    v.append(f"{np.median(xs) * 1e3:.1f}" if xs else "—")
                cells.append(" / ".join(v))
            out.append(f"| {load} g | q{j + 1} | " + " | ".join(cells) + " |")
    return out


def reading(rows: list[dict], selected: str) -> list[str]:
    """What the comparison says, with its numbers."""
    by = {r["name"]: r for r in rows}
    sel = by[selected]
    out = []
    for r in sorted(rows, key=score):
        if r["name"] == selected:
            continue
        at = sum("(at bound)" in x for x in r["params"])
        out.append(
            f"* **{r['name']}** against the selected set: mean held-out median {100 * mean_held(r):.1f} % against "
            f"{100 * mean_held(sel):.1f} %, {targets_met(r)} of 5 targets met against {targets_met(sel)}; "
            f"{at} of its {len(r['params']) - 1} fitted parameters sit at a bound of the plausible box.")
    out.append(
        "* The mean held-out median alone is set by the set point (Table 5-1): its error at rest comes from "
        "static friction and play against the integral-free laws, which the circles determine poorly, and no "
        "mechanism of the speed-proportional error acts at rest. A set whose friction goes to its lower bound "
        "(it lets the clock make all of the circles' error) predicts the set point better and the circles worse; "
        "the selected set does the reverse. Its clock sits inside the plausible range with a narrow interval "
        "(docs/calibration.md), and the thesis's own section 6.2 names the DAQ as what limits the loop period, "
        "the slower-than-assumed reading.")
    out.append(
        "* What is still missing: the growth of the error with the load (the thesis's L rises by 1.2 (q1) and 1.5 "
        "(q2) from 0 to 261 g; the twin's by about 1.0-1.1, docs/mechanisms.md), the set point's small errors "
        "at rest, and ABS better than BS at r = 0.2 m, f = 0.2 Hz, 100 g. A friction that grows with the "
        "transmitted torque (a gearhead's efficiency below 1, which the drive-train model does not have) is the "
        "candidate that would act on all three: it raises the error with the payload's gravity and inertia "
        "torques and adds nothing at rest without load.")
    return out


def paths_paragraph(data: dict) -> list[str]:
    """The honest account of Table 5-9 from the twin's predictions."""
    cells = data["predictions"].get("5-9", {})
    ratio = {}
    for c in cells.values():
        if c["ours"] is None:
            continue
        path = c["row"].split("/")[0]
        ratio.setdefault(path, []).extend(o / t for o, t in zip(c["ours"], c["thesis"]))
    parts = [f"{p.lower()} {np.median(v):.2f} (range {min(v):.2f}-{max(v):.2f})" for p, v in sorted(ratio.items())]
    return [
        f"The twin's norms on the line and the square are a nearly constant fraction of the thesis's: median ratio "
        f"ours/thesis {', '.join(parts)}, over all four laws and both loads. The circles, fitted and held out, are "
        "reproduced to 10-20 % by the same parameters, so a constant factor on these two paths points at how the "
        "paths were run rather than at the robot's dynamics.",
        "",
        "* **Known** (sections 4.2 and 5.3): the end points (-0.312, 0.7) → (0.288, 0.7) of the line, the square's "
        "corners, the speed 0.1 m/s, and that the paths keep 35 cm and 25 cm from the singular set.",
        "* **Not known:** how long each run was and how many samples its norm sums (we use one traversal: 6 s for "
        "the line, 8 s for the square); whether the reference starts and stops with a velocity step (ours) or a "
        "smooth profile; whether the square's corners are taken at speed (ours) or with a stop; and whether the "
        "robot started on the path. A norm sums e² over the samples, so a run k times as long at the same error "
        "gives sqrt(k) times the norm: the ratio of about 0.4 corresponds to runs about 5-6 times ours, for "
        "example a few traversals back and forth, or to larger errors at the corners than ours.",
        "* Because these choices change the norm by a factor and the thesis does not state them, Table 5-9 cannot "
        "test the twin's dynamics well; its held-out error is reported and counted in the selection like the "
        "others.",
    ]


def render(runs: dict, selected: str, cv: dict, rates: dict, fig_dir: Path) -> str:
    """The page: runs = {name: calibration JSON} of the candidate sets fitted to 5-5, selected = the
    name of the twin, cv = {fit table: calibration JSON} of the selected set."""
    rows = [summary_row(n, d) for n, d in runs.items()]
    lines = [
        "# Model selection of the twin",
        "",
        "Generated by `scripts/select_twin.py` from the calibration JSONs named below. Each candidate set of "
        "mechanisms is fitted to Table 5-5 (circle, f = 0.1 Hz, laws ABS and PD) with the same optimizer and "
        "predicts the other tables without refitting. The selection criterion: the number of tables whose "
        "median relative error |ours/thesis - 1| meets the issue's target (held out 5-1, 5-3, 5-7, 5-9: ≤ 25 %; "
        "the fitted 5-5: ≤ 20 %), then the mean of the held-out medians; rows below in that order. The candidates come from the sweep of "
        "[mechanisms.md](mechanisms.md).",
        "",
        "| candidate set | fitted parameters | RMS ln error (fit) | 5-5 (fit) | 5-1 | 5-3 | 5-7 | 5-9 | targets met | mean held-out | ordering 5-3 / 5-7 | ABS < BS, APD < PD at 0.2 m, 0.2 Hz, 100 g | outside plausible |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(rows, key=score):
        m, o = r["medians"], r["ordering"]
        lines.append(
            f"| {r['name']}{' (**selected**)' if r['name'] == selected else ''} | {'; '.join(r['params'])} | "
            f"{r['rms_log_error']:.3f} | " + " | ".join(f"{100 * m[t]:.1f} %" for t in ("5-5", "5-1", "5-3", "5-7", "5-9"))
            + f" | {targets_met(r)} of 5 | {100 * mean_held(r):.1f} % | {100 * o['5-3']:.0f} % / {100 * o['5-7']:.0f} % | {'yes' if r['abs_better'] else 'no'}, "
            f"{'yes' if r['apd_better'] else 'no'} | {', '.join(r['outside_plausible']) or 'none'} |")
    lines += ["", "## Reading", ""] + reading(rows, selected)
    if cv:
        lines += ["", "## Cross-validation of the selected set", "",
                  "The selected set fitted to each circle table alone, predicting all the others "
                  "(median relative error; the fitted table in bold).", "",
                  "| fitted to | " + " | ".join(TABLES) + " | fitted values |", "|---|" + "---|" * (len(TABLES) + 1)]
        for t, d in sorted(cv.items()):
            m = held_out_medians(d)
            vals = "; ".join(f"{p['key']} = {p['value']:.3g}" for p in d["fit"]["params"])
            lines.append(f"| {t} | " + " | ".join((f"**{100 * m[x]:.1f} %**" if x == t else f"{100 * m[x]:.1f} %")
                                                   if x in m else "—" for x in TABLES) + f" | {vals} |")
    twin = runs[selected]
    lines += ["", "## Line and square (Table 5-9): what is known and what is not", ""] + paths_paragraph(twin)
    lag_figure(twin, rates, fig_dir / "lag_vs_f.png")
    lines += ["", "## The equivalent lag of the twin", "",
              "L = ||e|| / (sqrt(N) RMS(q̇_d)) per cell (ABS; median over the radii r = 0.05 … 0.2 m):", ""]
    lines += lag_table(twin, rates)
    lines += ["", "![L against f](figures/calibration/lag_vs_f.png)", ""]
    return "\n".join(lines) + "\n"


def laws() -> list[str]:
    return list(C.LAWS)
