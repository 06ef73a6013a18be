"""Markdown tables in the thesis's layouts, each cell "ours (thesis)"."""

from __future__ import annotations

import math

from .cases import FREQS, LAWS, LOADS, RADII
from .thesis_tables import TABLES


def _f(x, nd=4):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return f"{x:.{nd}f}"


FAILED = "failed"


def _cell(ours, thesis, nd=4):
    t = "—" if thesis is None else _f(thesis, nd)
    o = ours if isinstance(ours, str) else _f(ours, nd)
    return f"{o} ({t})"


def _ok(r):
    return r is not None and "error" not in r


def _fmt_sci(x):
    return "—" if x is None else f"{x:.3e}"


def failures(res: dict) -> list[str]:
    return [f"{k}: {r['error']}" for k, r in sorted(res.items()) if "error" in r]


def table_3_1(res: dict) -> str:
    """res[id] for ch3/{ABS,APD}/case{n}: steady errors (q_d - q, degrees, signed)."""
    lines = ["| Movement | Case | q1 ABS | q1 APD | q2 ABS | q2 APD |", "|---|---|---|---|---|---|"]
    for mv in ("D", "U"):
        for n in (1, 2, 3):
            th = TABLES["3-1"][(mv, n)]
            vals = []
            for j in (0, 1):
                for law in ("ABS", "APD"):
                    r = res.get(f"ch3/{law}/case{n}")
                    vals.append(FAILED if (r is not None and "error" in r) else (None if r is None else r["steady"][mv][j]))
            cells = [_cell(vals[i], th[i], 3) for i in range(4)]
            lines.append(f"| {mv} | {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_4_1(res: dict) -> str:
    lines = ["| Case | q1 ABS | q1 APD | q2 ABS | q2 APD |", "|---|---|---|---|---|"]
    for n in (1, 2, 3):
        th = TABLES["4-1"][n]
        a = res.get(f"ch4/ABS/circle/case{n}")
        p = res.get(f"ch4/APD/circle/case{n}")
        def g(r, k):
            return None if not _ok(r) else r["norms"][k]
        cells = [f"{_fmt_sci(g(a, 'norm_q1_deg'))} / RMS {_fmt_sci(g(a, 'rms_q1_deg'))} ({_fmt_sci(th[0])})",
                 f"{_fmt_sci(g(p, 'norm_q1_deg'))} / RMS {_fmt_sci(g(p, 'rms_q1_deg'))} ({_fmt_sci(th[1])})",
                 f"{_fmt_sci(g(a, 'norm_q2_deg'))} / RMS {_fmt_sci(g(a, 'rms_q2_deg'))} ({_fmt_sci(th[2])})",
                 f"{_fmt_sci(g(p, 'norm_q2_deg'))} / RMS {_fmt_sci(g(p, 'rms_q2_deg'))} ({_fmt_sci(th[3])})"]
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def table_ch4_paths(res: dict) -> str:
    lines = ["| Trajectory | law | norm q1 (deg) | norm q2 (deg) | average | RMS q1 | RMS q2 | max abs q1 | max abs q2 |",
             "|---|---|---|---|---|---|---|---|---|"]
    for task in ("line", "square"):
        for law in ("ABS", "APD"):
            r = res.get(f"ch4/{law}/{task}")
            if r is None:
                continue
            if "error" in r:
                lines.append(f"| {task} | {law} | failed: {r['error'][:120]} |" + " |" * 7)
                continue
            n = r["norms"]
            lines.append(f"| {task} | {law} | {_f(n['norm_q1_deg'])} | {_f(n['norm_q2_deg'])} | {_f(n['norm_avg_deg'])} | "
                         f"{_f(n['rms_q1_deg'])} | {_f(n['rms_q2_deg'])} | {_f(n['max_abs_q1_deg'])} | {_f(n['max_abs_q2_deg'])} |")
    return "\n".join(lines)


def table_5_1(res: dict) -> tuple[str, str]:
    hdr = "| Movement / load (g) | " + " | ".join(f"q1 {l}" for l in LAWS) + " | " + " | ".join(f"q2 {l}" for l in LAWS) + " |"
    t1 = [hdr, "|" + "---|" * 9]
    t2 = ["| Movement / load (g) | " + " | ".join(LAWS) + " |", "|" + "---|" * 5]
    for load in (0, 100):
        for mv, name in (("D", "Downward"), ("U", "Upward")):
            key = f"{name}/{load}"
            th1 = TABLES["5-1"][key]
            th2 = TABLES["5-2"][key]
            q1, q2, av = [], [], []
            for law in LAWS:
                r = res.get(f"ch5/setpoint/{law}/load{load}")
                if not _ok(r):
                    q1.append(None), q2.append(None), av.append(None)
                    continue
                e1, e2 = r["steady"][mv]
                q1.append(abs(e1)), q2.append(abs(e2)), av.append(0.5 * (abs(e1) + abs(e2)))
            t1.append(f"| {key} | " + " | ".join(_cell(q1[i], th1[i]) for i in range(4)) + " | "
                      + " | ".join(_cell(q2[i], th1[4 + i]) for i in range(4)) + " |")
            t2.append(f"| {key} | " + " | ".join(_cell(av[i], th2[i]) for i in range(4)) + " |")
    return "\n".join(t1), "\n".join(t2)


CIRCLE_TABLES = {0.05: ("5-3", "5-4"), 0.1: ("5-5", "5-6"), 0.2: ("5-7", "5-8")}


def table_circle(res: dict, f: float) -> tuple[str, str]:
    tn, ta = CIRCLE_TABLES[f]
    hdr = "| r (m) / load (g) | " + " | ".join(f"q1 {l}" for l in LAWS) + " | " + " | ".join(f"q2 {l}" for l in LAWS) + " |"
    t1 = [hdr, "|" + "---|" * 9]
    t2 = ["| r (m) / load (g) | " + " | ".join(LAWS) + " |", "|" + "---|" * 5]
    for r_ in RADII:
        for load in LOADS:
            key = f"{r_:g}/{load}"
            th1 = TABLES[tn].get(key)
            th2 = TABLES[ta].get(key)
            q1, q2, av = [], [], []
            for law in LAWS:
                x = res.get(f"ch5/circle/{law}/f{f:g}/r{r_:g}/load{load}")
                n = x["norms"] if _ok(x) else None
                q1.append(n and n["norm_q1_deg"]), q2.append(n and n["norm_q2_deg"]), av.append(n and n["norm_avg_deg"])
            t1.append(f"| {key} | " + " | ".join(_cell(q1[i], th1 and th1[i]) for i in range(4)) + " | "
                      + " | ".join(_cell(q2[i], th1 and th1[4 + i]) for i in range(4)) + " |")
            t2.append(f"| {key} | " + " | ".join(_cell(av[i], th2 and th2[i]) for i in range(4)) + " |")
    return "\n".join(t1), "\n".join(t2)


def table_5_9(res: dict) -> tuple[str, str]:
    hdr = "| Traj. / load (g) | " + " | ".join(f"q1 {l}" for l in LAWS) + " | " + " | ".join(f"q2 {l}" for l in LAWS) + " |"
    t1 = [hdr, "|" + "---|" * 9]
    t2 = ["| Traj. / load (g) | " + " | ".join(LAWS) + " |", "|" + "---|" * 5]
    for task, name in (("line", "Line"), ("square", "Square")):
        for load in (0, 100):
            key = f"{name}/{load}"
            th1, th2 = TABLES["5-9"][key], TABLES["5-10"][key]
            q1, q2, av = [], [], []
            for law in LAWS:
                x = res.get(f"ch5/{task}/{law}/load{load}")
                n = x["norms"] if _ok(x) else None
                q1.append(n and n["norm_q1_deg"]), q2.append(n and n["norm_q2_deg"]), av.append(n and n["norm_avg_deg"])
            t1.append(f"| {key} | " + " | ".join(_cell(q1[i], th1[i]) for i in range(4)) + " | "
                      + " | ".join(_cell(q2[i], th1[4 + i]) for i in range(4)) + " |")
            t2.append(f"| {key} | " + " | ".join(_cell(av[i], th2[i]) for i in range(4)) + " |")
    return "\n".join(t1), "\n".join(t2)


def grid_stats(res: dict) -> dict:
    """Aggregates used by the honest paragraph: ratio ours/thesis of the average norms,
    how often the adaptive law beats its non-adaptive peer (here and in the thesis)."""
    ratios = []
    wins_ours = {"ABS<BS": [0, 0], "APD<PD": [0, 0]}
    wins_thesis = {"ABS<BS": [0, 0], "APD<PD": [0, 0]}
    load_growth = {law: [] for law in LAWS}
    for f in FREQS:
        _, ta = CIRCLE_TABLES[f]
        for r_ in RADII:
            for load in LOADS:
                key = f"{r_:g}/{load}"
                ours = {}
                for law in LAWS:
                    x = res.get(f"ch5/circle/{law}/f{f:g}/r{r_:g}/load{load}")
                    if _ok(x):
                        ours[law] = x["norms"]["norm_avg_deg"]
                th = TABLES[ta].get(key)
                for i, law in enumerate(LAWS):
                    if th and law in ours:
                        ratios.append(ours[law] / th[i])
                for pair, (a, b) in (("ABS<BS", ("ABS", "BS")), ("APD<PD", ("APD", "PD"))):
                    if a in ours and b in ours:
                        wins_ours[pair][1] += 1
                        wins_ours[pair][0] += ours[a] < ours[b]
                    if th:
                        wins_thesis[pair][1] += 1
                        wins_thesis[pair][0] += th[LAWS.index(a)] < th[LAWS.index(b)]
                if load == 261:
                    for law in LAWS:
                        x0 = res.get(f"ch5/circle/{law}/f{f:g}/r{r_:g}/load0")
                        if _ok(x0) and law in ours:
                            load_growth[law].append(ours[law] / x0["norms"]["norm_avg_deg"])
    import statistics as st
    return {
        "ratio_median": st.median(ratios) if ratios else float("nan"),
        "ratio_min": min(ratios) if ratios else float("nan"),
        "ratio_max": max(ratios) if ratios else float("nan"),
        "n_ratios": len(ratios),
        "wins_ours": wins_ours, "wins_thesis": wins_thesis,
        "load261_over_load0_median": {law: (st.median(v) if v else float("nan")) for law, v in load_growth.items()},
    }


def parse_rust_results(path) -> dict:
    """The 'ours' numbers of the Rust reproduction (docs/results.md, reproduce_ch5 section):
    {"5-3": {"0.05/0": [8 values]}, ...}; {} when the file or the section is absent."""
    import re
    from pathlib import Path
    p = Path(path)
    if not p.is_file():
        return {}
    out, cur = {}, None
    for line in p.read_text().splitlines():
        m = re.match(r"^\*\*Table (\d-\d+)\b", line)
        if m:
            cur = m.group(1)
            out[cur] = {}
            continue
        if cur and line.startswith("| ") and not line.startswith("| row"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            try:
                out[cur][cells[0]] = [float(c.split(" ")[0]) for c in cells[1:]]
            except ValueError:
                pass
        elif cur and line.startswith("<!--"):
            cur = None
    return {k: v for k, v in out.items() if v}


def compare_with_rust(res: dict, rust: dict) -> dict:
    """Relative differences ours (FMUs, IDA GGL plant) vs the Rust reproduction (RK4 reduced
    plant) over the circle, line and square average norms both have."""
    import statistics as st
    rel = []
    for f, (_, ta) in CIRCLE_TABLES.items():
        for key, vals in rust.get(ta, {}).items():
            r_, load = key.split("/")
            for i, law in enumerate(LAWS):
                x = res.get(f"ch5/circle/{law}/f{f:g}/r{float(r_):g}/load{int(float(load))}")
                if _ok(x) and i < len(vals) and vals[i] > 0:
                    rel.append(abs(x["norms"]["norm_avg_deg"] / vals[i] - 1.0))
    for key, vals in rust.get("5-10", {}).items():
        task, load = key.split("/")
        for i, law in enumerate(LAWS):
            x = res.get(f"ch5/{task.lower()}/{law}/load{int(float(load))}")
            if _ok(x) and i < len(vals) and vals[i] > 0:
                rel.append(abs(x["norms"]["norm_avg_deg"] / vals[i] - 1.0))
    if not rel:
        return {}
    return {"n": len(rel), "median": st.median(rel), "max": max(rel)}


def adaptive_margins(res: dict) -> dict:
    """Median relative difference (adaptive - non-adaptive)/non-adaptive of the circle average
    norms, overall and for 261 g at f = 0.2 Hz; how often the norm grows with r, f and load."""
    import statistics as st
    m = {"ABS-BS": [], "APD-PD": [], "ABS-BS@261g,0.2Hz": [], "APD-PD@261g,0.2Hz": []}
    grow = {"radius": [0, 0], "frequency": [0, 0], "load": [0, 0]}

    def avg(law, f, r_, load):
        x = res.get(f"ch5/circle/{law}/f{f:g}/r{r_:g}/load{load}")
        return x["norms"]["norm_avg_deg"] if _ok(x) else None

    for f in FREQS:
        for r_ in RADII:
            for load in LOADS:
                for a, b in (("ABS", "BS"), ("APD", "PD")):
                    va, vb = avg(a, f, r_, load), avg(b, f, r_, load)
                    if va is not None and vb is not None:
                        m[f"{a}-{b}"].append((va - vb) / vb)
                        if load == 261 and f == 0.2:
                            m[f"{a}-{b}@261g,0.2Hz"].append((va - vb) / vb)
    for law in LAWS:
        for f in FREQS:
            for load in LOADS:
                for r0, r1 in zip(RADII, RADII[1:]):
                    a, b = avg(law, f, r0, load), avg(law, f, r1, load)
                    if a is not None and b is not None:
                        grow["radius"][1] += 1
                        grow["radius"][0] += b > a
        for r_ in RADII:
            for load in LOADS:
                for f0, f1 in zip(FREQS, FREQS[1:]):
                    a, b = avg(law, f0, r_, load), avg(law, f1, r_, load)
                    if a is not None and b is not None:
                        grow["frequency"][1] += 1
                        grow["frequency"][0] += b > a
            for f in FREQS:
                for l0, l1 in zip(LOADS, LOADS[1:]):
                    a, b = avg(law, f, r_, l0), avg(law, f, r_, l1)
                    if a is not None and b is not None:
                        grow["load"][1] += 1
                        grow["load"][0] += b > a
    return {"median": {k: (st.median(v) if v else float("nan")) for k, v in m.items()}, "grow": grow}


def thesis_growth() -> dict:
    """The same growth counts in the thesis's average tables."""
    grow = {"radius": [0, 0], "frequency": [0, 0], "load": [0, 0]}
    tabs = {f: TABLES[CIRCLE_TABLES[f][1]] for f in FREQS}
    for i, _law in enumerate(LAWS):
        for f in FREQS:
            for load in LOADS:
                for r0, r1 in zip(RADII, RADII[1:]):
                    a, b = tabs[f].get(f"{r0:g}/{load}"), tabs[f].get(f"{r1:g}/{load}")
                    if a and b:
                        grow["radius"][1] += 1
                        grow["radius"][0] += b[i] > a[i]
        for r_ in RADII:
            for load in LOADS:
                for f0, f1 in zip(FREQS, FREQS[1:]):
                    a, b = tabs[f0].get(f"{r_:g}/{load}"), tabs[f1].get(f"{r_:g}/{load}")
                    if a and b:
                        grow["frequency"][1] += 1
                        grow["frequency"][0] += b[i] > a[i]
            for f in FREQS:
                for l0, l1 in zip(LOADS, LOADS[1:]):
                    a, b = tabs[f].get(f"{r_:g}/{l0}"), tabs[f].get(f"{r_:g}/{l1}")
                    if a and b:
                        grow["load"][1] += 1
                        grow["load"][0] += b[i] > a[i]
    return grow
