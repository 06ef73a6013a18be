"""Candidate mechanisms of the error that grows with speed (docs/mechanisms.md).

The thesis's circle errors are proportional to the joint rate: dividing a measured norm by
sqrt(N) RMS(q̇_d) (N samples of one period, q̇_d the reference joint rate) gives an equivalent lag
L, the lag for which e ≈ L q̇_d, and L is nearly flat (26-45 ms) over f = 0.05-0.2 Hz while the
joint speed varies 13 times. This module sweeps each candidate mechanism over a few physical values
on the ABS circles and reports how L responds to f, r and the load, next to the thesis's L.

Each candidate is a set of FMU parameters ("ROLE.NAME=VALUE", fivebar.config), all off by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import cases as C
from .calibration import CIRCLE_TABLE
from .thesis_tables import TABLES

TS = 0.8e-3          # the real sample period (the thesis's 0.8 ms)
G, KT, KE, R = 99.0, 0.02282, 0.02282, 0.640   # (5.2), section 5.1

FREQS = (0.05, 0.1, 0.2)
RADII = (0.05, 0.1, 0.15)   # r = 0.2 m passes near the singular set, where the reduced ODE stops
LOADS = (0, 261)
LAW = "ABS"
#: the radii of the reference rates (docs/model_selection.md's L of every circle table's cells)
RATE_RADII = (0.05, 0.1, 0.15, 0.2)


@dataclass(frozen=True)
class Candidate:
    key: str
    what: str
    source: str
    values: tuple   # ((label, [params]), ...)
    #: the real loop period: the communication step and the controller's Ts (s)
    h: float = TS


def _clock(rho: float) -> tuple:
    return (f"Ts/Ts_code = {rho:g}", [f"controller.Ts_code={TS / rho!r}"])


CANDIDATES = [
    Candidate("none", "the uncalibrated model", "docs/results_fmu.md", (("off", []),)),
    Candidate("clock", "the code's sample period Ts_code in (5.1) and the update law against the real loop period "
              "Ts = 0.8 ms, reference on the real clock (controller Ts_code)",
              "section 5.1: 'a sampling period of 0.8 millisecond was used'; section 6.2: the limits of the data "
              "acquisition system, 'reduce the sampling period ... by choosing DSP ... instead of DAQ'",
              tuple(_clock(r) for r in (0.45, 0.7, 1.3, 1.55))),
    Candidate("clock_1.24ms", "the other reading of the clock: the code assumes Ts_code = 0.8 ms (section 5.1) and "
              "the real loop runs at Ts = 1.24 ms (communication step and Ts 1.24 ms), reference on the real "
              "clock or on the code's clock k Ts_code (controller reference_on_code_clock)",
              "as clock", (("reference on the real clock", [f"controller.Ts_code={TS!r}", "controller.Ts=0.00124"]),
                           ("reference on the code's clock", [f"controller.Ts_code={TS!r}", "controller.Ts=0.00124",
                                                              "controller.reference_on_code_clock=1"])), h=1.24e-3),
    Candidate("measurement", "first-order low-pass of time constant tau_m on the measured angles before the "
              "quantization (controller measurement_tau)",
              "section 5.1: the encoders are read 'through two analog low pass filters'",
              tuple((f"tau_m = {t * 1e3:g} ms", [f"controller.measurement_tau={t!r}"]) for t in (1e-3, 3e-3, 1e-2))),
    Candidate("velocity_filter", "the velocity filter (5.1)'s time constant tau (controller tau; 0.1 s in the thesis)",
              "section 5.1: tau 'set to 0.1' (no unit)",
              tuple((f"tau = {t:g} s", [f"controller.tau={t!r}"]) for t in (0.3, 1.0))),
    Candidate("drive", "the real drive against the (5.2) the controller assumes: the motors' R, Ke, or a driver "
              "voltage gain k (Kt -> k Kt, Ke -> Ke / k in DCMotors; the controller keeps the nominal values)",
              "section 5.1: R = 0.640 Ohm, Kt = Ke = 0.02282; armature heating raises R by about 0.4 %/K",
              (("R x 1.5", [f"motor.R={1.5 * R!r}"]), ("Ke x 1.5", [f"motor.Ke={1.5 * KE!r}"]),
               ("driver gain 0.5", [f"motor.Kt={0.5 * KT!r}", f"motor.Ke={KE / 0.5!r}"]))),
    Candidate("viscous", "viscous friction at the actuated joints (ParallelRobot friction_viscous1, 2)",
              "gearmotor class: motor damping 1e-6-1e-5 N.m.s/rad times G^2 = 9801, plus gear churning: at most "
              "about 0.5 N.m.s/rad at the link",
              tuple((f"b = {b:g} N.m.s/rad", [f"plant.friction_viscous1={b!r}", f"plant.friction_viscous2={b!r}"])
                    for b in (0.5, 48.0))),
]


def cell_case(tag: str, f: float, r: float, load: int, param: list[str]) -> dict:
    return C.case(f"mech/{tag}/f{f:g}/r{r:g}/load{load}", LAW, "circle", r, f, load, settings=C.TRACKING_EXP,
                  formulation="ode", param=list(param))


def rms_rates_deg() -> dict:
    """RMS of the reference joint rates q̇_1d, q̇_2d (deg/s) over one period of each circle (f, r):
    a property of the reference alone, read from one run of the controller FMU per circle."""
    from .runner import run_case
    out = {}
    for f in FREQS:
        for r in RATE_RADII:
            c = cell_case("rates", f, r, 0, [])
            c["formulation"] = "ggl"   # r = 0.2 m passes near the singular set
            res = run_case(c, keep=True)["result"]
            out[(f, r)] = [float(np.sqrt(np.mean((res.col(f"controller.dq{j}d") * 180.0 / math.pi) ** 2)))
                           for j in (1, 2)]
    return out


def lag(norms_deg: list, samples: int, rms: list) -> list:
    """The equivalent lag L = ||e|| / (sqrt(N) RMS(q̇_d)) per joint (s)."""
    return [n / (math.sqrt(samples) * w) for n, w in zip(norms_deg, rms)]


def thesis_lags(rms: dict) -> dict:
    """The thesis's L per (f, r, load) from Tables 5-3, 5-5, 5-7 (ABS), N = one period of 0.8 ms samples."""
    out = {}
    i = C.LAWS.index(LAW)
    for f in FREQS:
        n = int(round(1.0 / f / TS))
        for r in RADII:
            for load in LOADS:
                row = TABLES[CIRCLE_TABLE[f]].get(f"{r:g}/{load}")
                if row:
                    out[(f, r, load)] = lag([row[i], row[4 + i]], n, rms[(f, r)])
    return out


def summarize(lags: dict) -> dict:
    """Median L per f (ms; both joints, every radius, no load), flatness L(0.2 Hz)/L(0.05 Hz), and
    the load factors L(261 g)/L(0 g) per joint (median over f and r)."""
    per_f = {}
    for f in FREQS:
        xs = [x for (ff, r, load), v in lags.items() if ff == f and load == 0 for x in v]
        per_f[f] = float(np.median(xs)) * 1e3 if xs else None
    load_factor = []
    for j in range(2):
        xs = [lags[(f, r, 261)][j] / lags[(f, r, 0)][j] for f in FREQS for r in RADII
              if (f, r, 261) in lags and (f, r, 0) in lags]
        load_factor.append(float(np.median(xs)) if xs else None)
    flat = per_f[0.2] / per_f[0.05] if per_f[0.2] and per_f[0.05] else None
    return {"L_ms": {f"{f:g}": v for f, v in per_f.items()}, "flatness": flat, "load_factor": load_factor}


def fidelity(lags: dict, thesis: dict) -> float | None:
    """RMS of ln(L_ours / L_thesis) over the cells and joints both have (a fit-free distance)."""
    xs = [math.log(a / b) for k, v in lags.items() if k in thesis for a, b in zip(v, thesis[k]) if a > 0 and b > 0]
    return float(math.sqrt(np.mean(np.square(xs)))) if xs else None


def sweep(run_cases, log=print) -> dict:
    """Runs every candidate value on the grid through `run_cases` (fivebar.dist.run_cases, or a
    function of the same shape) and returns the JSON of docs/mechanisms.json."""
    rms = rms_rates_deg()
    thesis = thesis_lags(rms)
    jobs = []
    for cand in CANDIDATES:
        for label, param in cand.values:
            for f in FREQS:
                for r in RADII:
                    for load in LOADS:
                        c = cell_case(f"{cand.key}/{label}", f, r, load, param)
                        if cand.h != TS:
                            c["h"] = cand.h
                        jobs.append((cand.key, label, (f, r, load), c))
    log(f"[mechanisms] {len(jobs)} runs ({sum(len(c.values) for c in CANDIDATES)} candidate values x "
        f"{len(FREQS) * len(RADII) * len(LOADS)} circles, {LAW}, reduced ODE)")
    # the candidates at another loop period run here (run_cases steps every case at 0.8 ms)
    from .runner import run_case
    h_of = {c.key: c.h for c in CANDIDATES}
    main = [j for j in jobs if h_of[j[0]] == TS]
    other = [j for j in jobs if h_of[j[0]] != TS]
    done = dict(zip([id(j) for j in main], run_cases([j[3] for j in main])))
    for j in other:
        done[id(j)] = run_case(j[3], h=h_of[j[0]])
    results = [done[id(j)] for j in jobs]
    by = {}
    for (key, label, cell, _), res in zip(jobs, results):
        entry = by.setdefault((key, label), {"lags": {}, "failed": []})
        if "error" in res:
            entry["failed"].append({"cell": list(cell), "error": res["error"][:300]})
            continue
        n = res["norms"]
        entry["lags"][cell] = lag([n["norm_q1_deg"], n["norm_q2_deg"]], n["samples"], rms[cell[:2]])
    out = {"law": LAW, "grid": {"f": FREQS, "r": RADII, "loads": LOADS}, "ts": TS,
           "thesis": {"summary": summarize(thesis), "lags": _ser(thesis)},
           "rms_rates_deg_s": {f"{f:g}/{r:g}": v for (f, r), v in rms.items()}, "candidates": []}
    for cand in CANDIDATES:
        vals = []
        for label, param in cand.values:
            e = by[(cand.key, label)]
            complete = not e["failed"]
            vals.append({"label": label, "param": param, "failed": e["failed"], "lags": _ser(e["lags"]),
                         "summary": summarize(e["lags"]) if complete else None,
                         "fidelity": fidelity(e["lags"], thesis) if complete else None})
        out["candidates"].append({"key": cand.key, "what": cand.what, "source": cand.source, "values": vals})
    return out


def _ser(lags: dict) -> dict:
    return {f"{f:g}/{r:g}/{load}": [float(x) for x in v] for (f, r, load), v in lags.items()}


def _des(lags: dict) -> dict:
    out = {}
    for k, v in lags.items():
        f, r, load = k.split("/")
        out[(float(f), float(r), int(load))] = v
    return out


def kept(value: dict, thesis_summary: dict) -> bool:
    """A candidate value reproduces the thesis's behaviour: flat L (L(0.2 Hz)/L(0.05 Hz) within 0.75-1.33)
    of the thesis's size (median L within 0.6-1.6 of the thesis's at every f)."""
    s = value.get("summary")
    if not s or s["flatness"] is None:
        return False
    if not 0.75 <= s["flatness"] <= 1.33:
        return False
    return all(0.6 <= s["L_ms"][f] / thesis_summary["L_ms"][f] <= 1.6 for f in thesis_summary["L_ms"])


def _value(data: dict, key: str, label: str) -> dict | None:
    for cand in data["candidates"]:
        if cand["key"] == key:
            for v in cand["values"]:
                if v["label"] == label:
                    return v
    return None


def reading(data: dict) -> list[str]:
    """What the sweep says, with its numbers."""
    th = data["thesis"]["summary"]
    out = []
    kept_by = [(c["key"], v["label"]) for c in data["candidates"] for v in c["values"] if kept(v, th)]
    out.append("* Kept by the behaviour (flat L of the thesis's size): "
               + ", ".join(f"{k} ({lab})" for k, lab in kept_by) + ".")
    b = G * G * KT * KE / R
    out.append(
        "* **The clock.** The law's velocity feedback and the back-EMF term of the voltage (5.2) act on the "
        "estimate v = (Ts/Ts_code) q̇ of (5.1), so a tracking robot sees a velocity error (1 - Ts/Ts_code) q̇ "
        "that the position loop balances: quasi-statically e ≈ |1 - Ts/Ts_code| (c3 + G²KtKe/R)/(c1 c3 + 1) q̇ "
        f"for the backstepping laws and (kv + G²KtKe/R)/kp q̇ for PD, with c = (20, 20, 80, 80), kp = 1600, kv = 80 and "
        f"G²KtKe/R = {b:.2f} N.m.s/rad: L ≈ |1 - Ts/Ts_code| x {1e3 * (80 + b) / 1601:.0f} ms, flat in f and r. "
        "The two branches (loop slower or faster than the code assumes) give the same |L|: the norms cannot tell "
        "them apart; the calibration fits both.")
    for label in ("reference on the real clock", "reference on the code's clock"):
        v = _value(data, "clock_1.24ms", label)
        if v and v["summary"]:
            sm = v["summary"]["L_ms"]
            out.append(f"* Real loop 1.24 ms, code 0.8 ms, {label}: L = {sm['0.05']:.1f} / {sm['0.1']:.1f} / "
                       f"{sm['0.2']:.1f} ms (per sqrt(N) of the 1.24 ms samples).")
    out.append("  With the reference on the code's clock the whole controller runs consistently in the code's "
               "time (the trajectory is only slower in real time), and the error stays small: the mismatch matters "
               "when the reference follows the real time and (5.1) divides by a constant period.")
    v = _value(data, "viscous", "b = 48 N.m.s/rad")
    if v:
        out.append(
            "* **Viscous friction** of 48 N.m.s/rad gives the same flat L (the error balances the same "
            "velocity-proportional torque), but it is 96 times the plausible bound of 0.5 N.m.s/rad: at the motor "
            f"shaft 48/G² = {48 / G ** 2:.2e} N.m.s/rad, a drag at 1000 rpm of {48 / G ** 2 * 104.72:.2f} N.m, "
            f"the motor's whole stall torque Kt x 15 V / R = {KT * 15 / R:.2f} N.m. Rejected as physics; at its "
            "plausible bound it does not move L.")
    out.append("* **The measurement low-pass** adds a lag inside the loop: at 1 ms it hardly moves L, at 3 ms it raises "
               "L mostly at low f (L still grows with f), at 10 ms the loop goes unstable near the singular set.")
    out.append("* **A slower velocity filter** (τ = 0.3 or 1 s) makes L grow with f (its lag is a phase, the error "
               "follows q̈, not q̇); **a drive mismatch** (R, Ke, driver gain) scales the loop gain and the back-EMF "
               "compensation error together and gives L that falls with f, like friction.")
    out.append(f"* **The load** raises the thesis's L by {th['load_factor'][0]:.2f} (q1) and {th['load_factor'][1]:.2f} "
               "(q2). No single candidate reproduces it (the clock: about 1.0): the load effect comes from the "
               "mechanisms the calibration fits together (friction, play, delay) and is reported there.")
    return out


def render(data: dict, fig_dir) -> str:
    """docs/mechanisms.md from the JSON, and the figure of L against f."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from pathlib import Path
    fig_dir = Path(fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    th = data["thesis"]["summary"]
    lines = [
        "# The error that grows with speed: candidate mechanisms",
        "",
        "Generated by `scripts/mechanisms.py` from `docs/mechanisms.json`. Each candidate is a set of FMU "
        "parameters, off by default; the sweep runs it on the ABS circles f = 0.05, 0.1, 0.2 Hz, r = 0.05, 0.1, "
        "0.15 m, 0 and 261 g (reduced ODE, the chapter-5 settings `cases.TRACKING_EXP`) and divides each norm by "
        "sqrt(N) RMS(q̇_d): the equivalent lag L for which e ≈ L q̇_d.",
        "",
        f"The thesis (Tables 5-3, 5-5, 5-7, ABS): median L at 0 g = {th['L_ms']['0.05']:.1f}, {th['L_ms']['0.1']:.1f}, "
        f"{th['L_ms']['0.2']:.1f} ms at f = 0.05, 0.1, 0.2 Hz (flatness L(0.2)/L(0.05) = {th['flatness']:.2f}); "
        f"261 g raises L by the factors {th['load_factor'][0]:.2f} (q1) and {th['load_factor'][1]:.2f} (q2).",
        "",
        "Kept: flat (L(0.2)/L(0.05) within 0.75-1.33) and of the thesis's size (median L within 0.6-1.6 of the "
        "thesis's at each f). Fidelity: RMS of ln(L ours / L thesis) over all 18 cells and both joints, without "
        "any fitting.",
        "",
        "| candidate | value | L at 0.05 / 0.1 / 0.2 Hz (ms) | flatness | load factor q1, q2 | fidelity | kept |",
        "|---|---|---|---|---|---|---|",
        f"| thesis | — | {th['L_ms']['0.05']:.1f} / {th['L_ms']['0.1']:.1f} / {th['L_ms']['0.2']:.1f} | "
        f"{th['flatness']:.2f} | {th['load_factor'][0]:.2f}, {th['load_factor'][1]:.2f} | 0 | — |",
    ]
    best = {}
    for cand in data["candidates"]:
        for v in cand["values"]:
            s = v["summary"]
            if s is None:
                lines.append(f"| {cand['key']} | {v['label']} | runs fail ({len(v['failed'])} of 18: "
                             f"{v['failed'][0]['error'][:80]}…) | — | — | — | no |")
                continue
            k = kept(v, th)
            lines.append(f"| {cand['key']} | {v['label']} | {s['L_ms']['0.05']:.1f} / {s['L_ms']['0.1']:.1f} / "
                         f"{s['L_ms']['0.2']:.1f} | {s['flatness']:.2f} | {s['load_factor'][0]:.2f}, "
                         f"{s['load_factor'][1]:.2f} | {v['fidelity']:.2f} | {'**yes**' if k else 'no'} |")
            if cand["key"] not in best or v["fidelity"] < best[cand["key"]][1]["fidelity"]:
                best[cand["key"]] = (cand, v)
    lines += ["", "## Reading", ""] + reading(data) + ["", "What each candidate is, and the source of its range:", ""]
    for cand in data["candidates"]:
        lines.append(f"* **{cand['key']}**: {cand['what']}. Source: {cand['source']}.")
    # the figure: L against f, no load, joint 1 and 2, per candidate's closest value
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    f = [float(x) for x in data["grid"]["f"]]
    thl = _des(data["thesis"]["lags"])
    for j, ax in enumerate(axes):
        for r in data["grid"]["r"]:
            ax.plot(f, [thl[(ff, r, 0)][j] * 1e3 for ff in f], "k-o", lw=2 if r == data["grid"]["r"][-1] else 1,
                    label="thesis" if r == data["grid"]["r"][0] else None)
        for key, (cand, v) in best.items():
            lg = _des(v["lags"])
            med = [np.median([lg[(ff, r, 0)][j] for r in data["grid"]["r"]]) * 1e3 for ff in f]
            ax.plot(f, med, "--s", label=f"{key}: {v['label']}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(f)
        ax.set_xticklabels([f"{x:g}" for x in f])
        ax.set_xlabel("f (Hz)")
        ax.set_title(f"q{j + 1}, no load (thesis: one line per radius)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("equivalent lag L (ms)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(fig_dir / "mechanisms_L.png", dpi=110)
    plt.close(fig)
    lines += ["", "![L against f](figures/calibration/mechanisms_L.png)", "",
              "The figure shows, per candidate, the value closest to the thesis (lowest fidelity), median over the "
              "radii, against the thesis's L of each radius."]
    return "\n".join(lines) + "\n"
