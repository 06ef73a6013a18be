"""The native engine's figures, measured side by side in one run and written into
docs/performance.md between the markers of this script (the rest of the file is kept):

* runs per second per core of each engine and plant formulation (20 s of ABS circle tracking, one
  run at a time in this process, median of --repeat);
* the native reduced-ODE loop's time per run against the Rust example core/examples/closed_loop.rs
  (the same 20 s, the same controller, motors and plant, its own master);
* the overhead of the Python boundary per run (Python wall time of a call minus the engine's own
  time for it), for one run, a run in a batch and a case with its norms;
* the chapter-5 grid (208 runs) on 2 Dask workers with each engine, and one evaluation of the
  calibration's fit table (its cells at the twin's values);
* the peak memory of a 1000-run batch of short runs, with every column and with the norms'
  columns only, against the bytes of the signals kept.

  FIVEBAR_ROOT=. .venv/bin/python bench/native.py [--repeat 3] [--quick] [--no-write]

The machine's 2 cores are shared: compare the figures within one run of this script.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

# this folder's bench/performance.py (the folder of the script run is on the import path)
from performance import cpu_model

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- BEGIN GENERATED (bench/native.py) -->", "<!-- END GENERATED (bench/native.py) -->"
FORMS = {"ggl": 1, "index1": 2, "ode": 3}


def median_time(f, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def readme_params(form):
    """The Rust example's run: ABS, circle r = 0.2 m, f = 0.2 Hz, no load, the FMUs' defaults
    (the chapter-5 interface: quantization, filter (5.1), backlash compensation, 15 V)."""
    return {"plant": {"formulation": FORMS[form], "load_mass": 0.0},
            "controller": {"task": 2, "circle_r": 0.2, "circle_f": 0.2}}


def engines_section(out, repeat, duration):
    from fivebar import native
    from fivebar.loop import ClosedLoop
    fl, nl = ClosedLoop("ABS"), native.NativeLoop("ABS")
    rows = {}
    for form in FORMS:
        p = readme_params(form)
        nl.run(p, duration=0.1)  # the first run builds the models' tables
        t_fmu = median_time(lambda: fl.run(p, duration=duration), repeat)
        t_nat = median_time(lambda: nl.run(p, duration=duration), repeat)
        a, b = fl.run(p, duration=1.0), nl.run(p, duration=1.0)
        same = a.columns == b.columns and (a.data.view("u8") == b.data.view("u8")).all()
        rows[form] = (t_fmu, t_nat, same)
    out.append(f"### Runs per second per core, {duration:g} s of ABS circle tracking per run\n")
    out.append(f"One run at a time in this process (one core), median of {repeat}; ABS on the circle r = 0.2 m, "
               "f = 0.2 Hz, no load, the FMUs' defaults (the Rust example's run). *fmu*: the ctypes master "
               "`fivebar.loop.ClosedLoop` over the FMU binaries; *native*: `fivebar.native`. \"Same signals\": "
               "the record of a 1 s run compared bit for bit.\n")
    out.append("| plant | fmu: wall per run | fmu: runs/s/core | native: wall per run | native: runs/s/core | speed-up | same signals |")
    out.append("|---|---|---|---|---|---|---|")
    for form, (tf, tn, same) in rows.items():
        out.append(f"| {form} | {tf:.3f} s | {1 / tf:.2f} | {tn:.3f} s | {1 / tn:.2f} | {tf / tn:.1f}× | "
                   f"{'yes' if same else 'NO'} |")
    out.append("")
    return rows


def callgrind_per_step(cmd_of) -> float:
    """Instructions per communication step of a run: the difference of two durations (0.2 s and
    0.6 s, 500 steps apart) under callgrind, so that start-up and initialization cancel."""
    counts = []
    for d in (0.2, 0.6):
        out = ROOT / "out" / f"callgrind.native.{os.getpid()}"
        p = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}"] + cmd_of(d), cwd=ROOT,
                           capture_output=True, text=True, check=True)
        counts.append(int(re.search(r"refs:\s+([\d,]+)", p.stderr).group(1).replace(",", "")))
        out.unlink(missing_ok=True)
    return (counts[1] - counts[0]) / 500


def rust_example_section(out, repeat, duration, rows):
    from fivebar import native
    exe = ROOT / "target" / "release" / "examples" / "closed_loop"
    nat = ROOT / "target" / "release" / "examples" / "native_loop"
    for pkg, ex in (("fivebar-core", "closed_loop"), ("fivebar-native", "native_loop")):
        subprocess.run(["cargo", "build", "--release", "-q", "-p", pkg, "--example", ex], cwd=ROOT, check=True)
    (ROOT / "out").mkdir(exist_ok=True)
    nl = native.NativeLoop("ABS")
    out.append(f"### The native loop against the Rust example, {duration:g} s per run\n")
    out.append(f"`target/release/examples/closed_loop --formulation F --duration {duration:g} --repeat {repeat}` "
               "(core/examples/closed_loop.rs: the same controller, motors and plant code called directly by its "
               "own master, no FMI layer) against the native engine on the same run: from Rust "
               "(native/examples/native_loop.rs, no Python) and from Python (`fivebar.native`), median of "
               f"{repeat} each, in this run. Instructions per communication step by callgrind (load-independent: "
               "the difference of a 0.6 s and a 0.2 s run). Target (reduced ODE): native ≤ 1.5× the example.\n")
    out.append("| plant | Rust example | native from Rust | native from Python | Python / example | instructions per step: example | native | native / example |")
    out.append("|---|---|---|---|---|---|---|---|")
    for form in FORMS:
        def wall(cmd):
            txt = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True).stdout
            return float(re.search(r": ([0-9.]+) s wall", txt).group(1))
        args = ["--formulation", form, "--duration", f"{duration:g}", "--repeat", str(repeat)]
        t_ex, t_nr = wall([str(exe)] + args), wall([str(nat)] + args)
        p = readme_params(form)
        t_nat = median_time(lambda: nl.run(p, duration=duration), repeat)
        i_ex = callgrind_per_step(lambda d: [str(exe), "--formulation", form, "--duration", str(d)])
        i_nat = callgrind_per_step(lambda d: [str(nat), "--formulation", form, "--duration", str(d)])
        out.append(f"| {form} | {t_ex:.3f} s | {t_nr:.3f} s | {t_nat:.3f} s | {t_nat / t_ex:.2f}× | "
                   f"{i_ex / 1e3:.1f} k | {i_nat / 1e3:.1f} k | {i_nat / i_ex:.2f}× |")
    out.append("")


def boundary_section(out, repeat):
    """Python wall of a call minus the engine's own init + loop time, per run."""
    from fivebar import cases as C
    from fivebar import native
    nl = native.NativeLoop("ABS")
    p = readme_params("ode")
    reps = max(20, 10 * repeat)

    def single(duration):
        over = []
        for _ in range(reps):
            t0 = time.perf_counter()
            r = nl.run(p, duration=duration)
            over.append(time.perf_counter() - t0 - r.timing["init_s"] - r.timing["loop_wall_s"])
        return statistics.median(over)

    def batch(n, duration):
        runs = [{"controller": "ABS", "params": p, "duration": duration} for _ in range(n)]
        t0 = time.perf_counter()
        rs = native.run_batch(runs, threads=1)
        wall = time.perf_counter() - t0
        return (wall - sum(r.timing["init_s"] + r.timing["loop_wall_s"] for r in rs)) / n

    def cases(n):
        c = C.case("b", "ABS", "circle", 0.2, 0.2, 0, settings=C.TRACKING_EXP, formulation="ode", duration=0.1)
        cs = [dict(c, id=f"b{i}") for i in range(n)]
        t0 = time.perf_counter()
        rs = native.run_case_batch(cs, threads=1)
        wall = time.perf_counter() - t0
        return (wall - sum(r["timing"]["init_s"] + r["timing"]["loop_wall_s"] for r in rs)) / n

    rows = [("`NativeLoop.run`, 1 step (0.8 ms)", single(0.0008)),
            ("`NativeLoop.run`, 0.1 s (125 steps)", single(0.1)),
            ("`NativeLoop.run`, 20 s (25,000 steps, 44 columns: the record's array)", single(20.0)),
            ("`run_batch` of 100 runs of 0.1 s, per run", batch(100, 0.1)),
            ("`run_case_batch` of 100 chapter-5 cases of 0.1 s, per run (parameter mapping, norms)", cases(100))]
    out.append("### The Python boundary per run\n")
    out.append("The Python wall time of the call minus the engine's own time for the run (its initialization "
               "and loop, measured in Rust): the job's construction from the parameter dict, the conversion "
               f"in and out, the Result (median of {reps} calls where single).\n")
    out.append("| call | overhead per run |")
    out.append("|---|---|")
    for name, x in rows:
        out.append(f"| {name} | {x * 1e6:.0f} µs |")
    out.append("")


def grid_section(out, quick):
    from fivebar import calibration as K
    from fivebar import native, twin
    from fivebar.cases import chapter5_grid
    from fivebar.dist import run_cases as fmu_run_cases
    grid = chapter5_grid()
    if quick:
        grid = grid[::13]
    res = {}
    for engine in ("fmu", "native"):
        f = fmu_run_cases if engine == "fmu" else native.run_cases
        t0 = time.perf_counter()
        r, info = f(grid, workers=2, progress=False)
        res[engine] = (time.perf_counter() - t0, info, r)
    same = all(a["norms"] == b["norms"] for a, b in zip(res["fmu"][2], res["native"][2]))
    # the same grid with the reduced ODE plant (the calibration's formulation), natively
    t0 = time.perf_counter()
    r, info = native.run_cases([dict(c, formulation="ode") for c in grid], workers=2, progress=False)
    res["native, reduced ODE plant"] = (time.perf_counter() - t0, info, r)
    out.append(f"### Chapter-5 grid ({len(grid)} runs) on 2 Dask workers\n")
    out.append("`scripts/sweep.py --engine fmu|native` (`fivebar.dist.run_cases` and `fivebar.native.run_cases`): "
               "a LocalCluster of 2 worker processes, wall time including the cluster's start. The native "
               "engine sends the runs in chunks (about four tasks per worker, each one call of the engine). The "
               "grid's plant is the GGL DAE; the last row runs it with the reduced ODE. Target: ≤ 10 s.\n")
    out.append("| engine | wall | cluster start | tasks | same norms |")
    out.append("|---|---|---|---|---|")
    for engine, (wall, info, _) in res.items():
        tasks = info.get("chunks", len(grid))
        out.append(f"| {engine} | {wall:.1f} s | {info.get('startup_s', 0):.1f} s | {tasks} | "
                   f"{('yes' if same else 'NO') if engine in ('fmu', 'native') else '(another plant)'} |")
    out.append("")
    # one evaluation of the calibration (its fit table's cells at the twin's values)
    settings = json.loads((ROOT / "docs" / "calibration.json").read_text())["settings"]
    cells = K.table_cells(settings["fit_table"], laws=settings["fit_laws"])
    if quick:
        cells = cells[::8]
    base = twin.preset_param_args()
    cases = [dict(K.case_for(c, {}, 1, settings["seed"], settings["formulation"], base), id=c.id) for c in cells]
    ev = {}
    for engine in ("fmu", "native"):
        f = fmu_run_cases if engine == "fmu" else native.run_cases
        # as the fit does: one client for all evaluations; the first evaluation also starts the
        # workers' engines (imports, FMU extraction or the models' tables)
        with K.local_client(2) as client:
            walls = []
            for _ in range(2):
                t0 = time.perf_counter()
                r, info = f(cases, progress=False, client=client)
                walls.append(time.perf_counter() - t0)
        ev[engine] = (walls, r)
    same = all(a.get("norms") == b.get("norms") and ("error" in a) == ("error" in b)
               for a, b in zip(ev["fmu"][1], ev["native"][1]))
    sim = sum(r["duration"] for r in ev["fmu"][1])
    timing = json.loads((ROOT / "docs" / "calibration.json").read_text())["timing"]
    out.append(f"### One evaluation of the calibration: table {settings['fit_table']}, laws "
               f"{', '.join(settings['fit_laws'])} ({len(cases)} runs, {sim:.0f} s simulated) at the twin's values\n")
    out.append("The runs of one objective evaluation of `scripts/calibrate.py` (its cells through "
               f"`fivebar.calibration.case_for`, formulation {settings['formulation']}) on one 2-worker LocalCluster "
               "per engine kept open, as the fit keeps it (`fivebar.calibration.local_client`): the first "
               "evaluation, and the second with the workers warm. The committed fit made "
               f"{timing['runs_fit']} runs in {timing['fit_wall_s'] / 60:.1f} min with the FMU engine; the last "
               "column is the warm evaluation's time per run times that count.\n")
    out.append("| engine | first evaluation | warm evaluation | per run (warm) | the fit's runs at that rate | same norms |")
    out.append("|---|---|---|---|---|---|")
    for engine, (walls, r) in ev.items():
        per = walls[1] / len(cases)
        out.append(f"| {engine} | {walls[0]:.1f} s | {walls[1]:.1f} s | {per * 1e3:.0f} ms | "
                   f"{per * timing['runs_fit'] / 60:.1f} min | {'yes' if same else 'NO'} |")
    out.append("")


MEMORY_CHILD = r"""
import json, sys, time
from fivebar import native
from fivebar.native import NativeLoop, norm_columns


def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024


keep = sys.argv[1] == "norms"
lp = NativeLoop("ABS")
p = {"plant": {"formulation": 3}, "controller": {"task": 2, "circle_r": 0.2, "circle_f": 0.2}}
native.run("ABS", p, duration=0.1)
runs = [dict(controller="ABS", params=p, duration=float(sys.argv[2]), keep=norm_columns(lp) if keep else None)
        for _ in range(int(sys.argv[3]))]
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # the peak resident set (VmHWM) starts again from the current one
rss0 = status("VmRSS")
t0 = time.perf_counter()
rs = native.run_batch(runs, threads=2)
wall = time.perf_counter() - t0
print(json.dumps({"rss0": rss0, "rss1": status("VmHWM"), "kept": sum(r.data.nbytes for r in rs),
                  "cols": rs[0].data.shape[1], "steps": rs[0].data.shape[0], "wall": wall}))
"""


def memory_section(out, n=1000, duration=0.4):
    rows = []
    for what in ("all", "norms"):
        txt = subprocess.run([PY, "-c", MEMORY_CHILD, what, str(duration), str(n)], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout
        rows.append((what, json.loads(txt.strip().splitlines()[-1])))
    out.append(f"### Peak memory of a batch of {n} runs of {duration:g} s\n")
    out.append(f"`fivebar.native.run_batch` of {n} runs (reduced ODE, 2 threads) in a fresh process: the "
               "resident set before the batch and its peak during it (VmRSS, and VmHWM after resetting it "
               "through /proc/self/clear_refs) against the bytes of the records it returns. The records are float64 arrays that own the engine's buffers; the loop keeps one "
               "row of every column per thread while it runs; there are no per-step Python objects.\n")
    out.append("| columns kept | steps × columns per run | records returned | RSS before | peak RSS during | growth | growth / records | wall |")
    out.append("|---|---|---|---|---|---|---|---|")
    mb = 1 / 2 ** 20
    for what, d in rows:
        g = d["rss1"] - d["rss0"]
        out.append(f"| {'all' if what == 'all' else 'the norms' + chr(39) + ' 5'} | {d['steps']} × {d['cols']} | "
                   f"{d['kept'] * mb:.1f} MiB | {d['rss0'] * mb:.0f} MiB | {d['rss1'] * mb:.0f} MiB | {g * mb:.1f} MiB | "
                   f"{g / d['kept']:.2f} | {d['wall']:.2f} s |")
    out.append("")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="short runs, a sample of the grid (a smoke test)")
    ap.add_argument("--no-write", action="store_true", help="print the section, do not write the document")
    a = ap.parse_args()
    duration = 2.0 if a.quick else 20.0
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    out = [BEGIN, ""]
    out.append(f"Measured by `bench/native.py` (commit {rev}, {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC, "
               f"{os.cpu_count()} cores of an {cpu_model(unknown='?')}, shared with other work: compare within a table).\n")
    rows = engines_section(out, a.repeat, duration)
    rust_example_section(out, a.repeat, duration, rows)
    boundary_section(out, a.repeat)
    grid_section(out, a.quick)
    memory_section(out, n=100 if a.quick else 1000)
    out.append(END)
    text = "\n".join(out)
    print(text)
    if not a.no_write:
        doc = DOC.read_text()
        if BEGIN in doc:
            i, j = doc.index(BEGIN), doc.index(END) + len(END)
            doc = doc[:i] + text + doc[j:]
        else:
            doc = doc.rstrip("\n") + "\n\n## Native engine\n\n" + text + "\n"
        DOC.write_text(doc)
        print(f"[bench] wrote {DOC}", file=sys.stderr)


if __name__ == "__main__":
    main()
