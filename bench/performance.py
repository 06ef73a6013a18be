"""Regenerates docs/performance.md: every figure measured on this machine, median of
several runs, by one command (`scripts/bench`).

Sections: criterion benchmarks (controller sample, one 0.8 ms plant step per formulation), the
Rust closed loop (20 s simulated), the fmpy closed loop through the three FMUs with its time
breakdown, the pure-Python peer (numpy + scipy) and our speed-up over it, the plant's cost per
simulated second against the communication step, and the Dask sweep (wall time against runs
and workers). Everything between the GENERATED markers of docs/performance.md is rewritten; the
rest of the file (hand-written analysis) is kept.
"""
from __future__ import annotations

import argparse
import csv
import io
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- BEGIN GENERATED (bench/performance.py) -->", "<!-- END GENERATED -->"
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))


def sh(cmd, timeout=3600, **kw):
    print(f"[bench] $ {' '.join(map(str, cmd))}", flush=True)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=timeout, **kw)
    if p.returncode != 0:
        raise RuntimeError(f"{cmd[0]} failed ({p.returncode}):\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}")
    return p.stdout, time.perf_counter() - t0


def fmt_time(ns: float) -> str:
    if ns < 1e3:
        return f"{ns:.0f} ns"
    if ns < 1e6:
        return f"{ns / 1e3:.2f} µs"
    return f"{ns / 1e6:.2f} ms"


def criterion_section(out: list[str]):
    sh(["cargo", "bench", "-q", "-p", "fivebar-core", "--bench", "plant_step", "--bench", "controller"], timeout=3600)
    rows = []
    for est in sorted((TARGET / "criterion").glob("**/new/estimates.json")):
        bench_id = str(est.parent.parent.relative_to(TARGET / "criterion"))
        data = json.loads(est.read_text())
        med = data["median"]
        rows.append((bench_id, med["point_estimate"], med["confidence_interval"]["lower_bound"],
                     med["confidence_interval"]["upper_bound"]))
    out.append("## Criterion benchmarks (median, 95 % confidence interval)\n")
    out.append("`cargo bench -p fivebar-core --bench plant_step --bench controller`\n")
    out.append("| benchmark | median | 95 % CI |")
    out.append("|---|---|---|")
    for bench_id, m, lo, hi in rows:
        out.append(f"| `{bench_id}` | {fmt_time(m)} | {fmt_time(lo)} - {fmt_time(hi)} |")
    out.append("")
    out.append("Targets: ABS tracking sample ≤ 1 µs, PD ≤ 0.3 µs; one 0.8 ms plant step GGL ≤ 10 µs, "
               "index-1 ≤ 10 µs, reduced ODE ≤ 5 µs.\n")


def callgrind_ir(cmd) -> int:
    """Instructions executed by `cmd` under valgrind's callgrind (load-independent)."""
    # A fixed hash seed makes the Python drivers' own instruction count reproducible.
    p = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", *map(str, cmd)],
                       cwd=ROOT, capture_output=True, text=True, timeout=1800,
                       env=dict(os.environ, PYTHONHASHSEED="0"))
    m = re.search(r"Collected : ([0-9]+)", p.stderr)
    if p.returncode != 0 or not m:
        raise RuntimeError(f"callgrind of {cmd} failed ({p.returncode}): {p.stderr[-1500:]}")
    return int(m.group(1))


def instructions_section(out: list[str]):
    sh(["cargo", "build", "--release", "-q", "-p", "fivebar-core", "--example", "step_cost",
        "--example", "controller_sample_count"])
    ex = TARGET / "release" / "examples"
    out.append("## Instructions per plant step and per controller sample (callgrind, load-independent)\n")
    out.append("Wall-clock figures depend on the CPU and on the load of the (shared) machine; instruction counts "
               "do not. Each figure is the difference of two runs of different length divided by the difference "
               "in steps, so the set-up cancels: `valgrind --tool=callgrind` on `core/examples/step_cost.rs` "
               "(restore + one 0.8 ms step, the states of the criterion benchmark; 3000 - 1000 steps) and "
               "`core/examples/controller_sample_count.rs` (12000 - 2000 samples).\n")
    out.append("| workload | instructions |")
    out.append("|---|---|")
    for form in ("ggl", "index1", "ode"):
        for which in ("moderate", "fast"):
            a = callgrind_ir([ex / "step_cost", "--formulation", form, "--steps", 1000, "--state", which])
            b = callgrind_ir([ex / "step_cost", "--formulation", form, "--steps", 3000, "--state", which])
            out.append(f"| plant step 0.8 ms, {form}, {which} | {(b - a) / 2000:,.0f} |")
    for law in ("ABS", "BS", "APD", "PD"):
        a = callgrind_ir([ex / "controller_sample_count", "--law", law, "--samples", 2000])
        b = callgrind_ir([ex / "controller_sample_count", "--law", law, "--samples", 12000])
        out.append(f"| controller sample, {law} tracking | {(b - a) / 10000:,.0f} |")
    out.append("")


def fmu_step_section(out: list[str]):
    """Instructions per communication step of each FMU (set inputs, get outputs, doStep)."""
    from fivebar import manifest
    sh([str(ROOT / "scripts" / "build-fmus")])
    py, drv = str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "bench" / "fmu_step.py")
    out.append("## Instructions per FMU communication step (FMI 2.0 and FMI 3.0 CS, callgrind, load-independent)\n")
    out.append("`bench/fmu_step.py` drives one FMU of `target/fmu` through ctypes with the call pattern of the "
               "closed loop (fmi2SetReal of the inputs, fmi2GetReal of the outputs, fmi2DoStep of 0.8 ms); "
               "the figure is the difference of 2500 and 500 steps over 2000, so set-up cancels. It includes "
               "the ctypes calls (the same for every build of the FMUs). The FMI 3.0 column runs the same pattern "
               "through fmi3SetFloat64, fmi3GetFloat64 and fmi3DoStep on `target/fmu/fmi3`.\n")
    out.append("| FMU | FMI 2.0 instructions per step | FMI 3.0 instructions per step |")
    out.append("|---|---|---|")
    fmu_dir = ROOT / "target" / "fmu"

    def per_step(path: Path) -> str:
        a = callgrind_ir([py, drv, path, 500])
        b = callgrind_ir([py, drv, path, 2500])
        return f"{(b - a) / 2000:,.0f}"

    for name in manifest.load().names():
        fmi3 = fmu_dir / "fmi3" / f"{name}.fmu"
        out.append(f"| {name} | {per_step(fmu_dir / f'{name}.fmu')} | {per_step(fmi3) if fmi3.exists() else 'n/a'} |")
    out.append("")


def cpu_model(unknown: str | None = None) -> str:
    """The processor's model name (/proc/cpuinfo), else the platform's processor name, else
    `unknown` (default: the machine type)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or (platform.machine() if unknown is None else unknown)


def rust_loop_section(out: list[str], repeat: int):
    out.append("## Rust closed loop, 20 s simulated (25,000 samples of 0.8 ms)\n")
    out.append("ABS on the circle r = 0.2 m, f = 0.2 Hz, chapter-5 interface (quantization, filter (5.1), "
               "backlash compensation, 15 V), DC motors (5.2); `cargo run --release -p fivebar-core --example "
               f"closed_loop -- --formulation F --duration 20 --repeat {repeat}`. Target (GGL): ≤ 0.3 s.\n")
    out.append("| plant | wall (median) | µs per sample | solver steps / sample | residuals / sample | Jacobians / sample |")
    out.append("|---|---|---|---|---|---|")
    for form in ("ggl", "index1", "ode"):
        txt, _ = sh(["cargo", "run", "--release", "-q", "-p", "fivebar-core", "--example", "closed_loop", "--",
                     "--formulation", form, "--duration", "20", "--repeat", str(repeat)])
        m = re.search(r": ([0-9.]+) s wall .*?, ([0-9.]+) us per sample", txt)
        s = re.search(r"plant per sample: ([0-9.]+) solver steps, ([0-9.]+) residual/rhs evaluations, ([0-9.]+) Jacobians", txt)
        out.append(f"| {form} | {float(m.group(1)):.3f} s | {float(m.group(2)):.1f} | {s.group(1)} | {s.group(2)} | {s.group(3)} |")
    out.append("")


def fmpy_section(out: list[str], repeat: int) -> float | None:
    js = ROOT / "out" / "bench_fmpy.json"
    txt, _ = sh([PY, "scripts/bench_fmpy.py", "--repeat", str(repeat), "--duration", "20", "--json", str(js)])
    out.append("## fmpy closed loop through the three FMUs, 20 s simulated\n")
    out.append(f"`.venv/bin/python scripts/bench_fmpy.py --repeat {repeat} --duration 20` "
               "(controller → DCMotors → ParallelRobot, 25,000 communication steps). Target: ≤ 1.5 s.\n")
    out.append("```")
    out.append(txt.strip())
    out.append("```\n")
    try:
        rep = json.loads(js.read_text())
        wall = find_number(rep, ("loop", "wall", "median"))
        return wall
    except Exception:  # noqa: BLE001 - the printed text above is the record
        m = re.search(r"loop wall time ([0-9.]+) s", txt)
        return float(m.group(1)) if m else None


def find_number(obj, keys):
    """First float in a nested JSON whose key path contains all of `keys` (loosely)."""
    best = None

    def walk(o, path):
        nonlocal best
        if isinstance(o, dict):
            for k, v in o.items():
                walk(v, path + [str(k).lower()])
        elif isinstance(o, (int, float)) and best is None:
            p = "/".join(path)
            if all(k in p for k in keys):
                best = float(o)
    walk(obj, [])
    return best


def peer_section(out: list[str], fmpy_wall: float | None, duration: float):
    from fivebar import peer as python_peer
    t0 = time.perf_counter()
    rows = python_peer.run(duration=duration)
    wall = time.perf_counter() - t0
    per20 = wall * 20.0 / duration
    out.append("## Peer: pure Python (numpy + scipy `solve_ivp`), the same closed loop\n")
    out.append("`bench/python_peer.py` (`fivebar.peer`): reduced ODE by RK45 over each 0.8 ms hold interval (rtol 1e-8, "
               "atol 1e-10), the same chapter-5 ABS controller and motors, written independently from the "
               "thesis (it agrees with the Rust GGL loop to 2e-10 rad at tight tolerances: "
               "`python/tests/test_python_peer.py`).\n")
    out.append(f"* {len(rows)} samples ({duration:g} s simulated) in {wall:.2f} s wall: "
               f"{wall / len(rows) * 1e6:.0f} µs per sample, {per20:.1f} s per 20 s simulated.")
    if fmpy_wall:
        out.append(f"* Our fmpy FMU loop: {fmpy_wall:.3f} s per 20 s → **speed-up {per20 / fmpy_wall:.0f}×** "
                   "over the pure-Python peer.")
    out.append("")


def plant_cost_section(out: list[str], repeat: int):
    txt, _ = sh(["cargo", "run", "--release", "-q", "-p", "fivebar-core", "--example", "plant_cost", "--",
                 "--duration", "2", "--repeat", str(repeat)])
    out.append("## Plant cost per simulated second against the communication step\n")
    out.append("The motor-driven scenario (Va = (2 sin πt, 2 cos πt) V through (5.2), torque held per step), 2 s, "
               f"median of {repeat}; `cargo run --release -p fivebar-core --example plant_cost`. Each "
               "communication point re-initialises the integrator (the held torque jumps there).\n")
    out.append("| plant | h | wall per simulated s | µs per step | solver steps / s | residuals / s | Jacobians / s |")
    out.append("|---|---|---|---|---|---|---|")
    for r in csv.DictReader(io.StringIO(txt)):
        h = float(r["h_ms"])
        wall = float(r["wall_s_per_sim_s"])
        out.append(f"| {r['formulation']} | {h:g} ms | {wall * 1e3:.1f} ms | {wall * h * 1e3:.1f} | "
                   f"{r['steps_per_sim_s']} | {r['residuals_per_sim_s']} | {r['jacobians_per_sim_s']} |")
    out.append("")


def sweep_section(out: list[str], quick: bool):
    out.append("## Dask sweep (chapter-5 grid)\n")
    out.append("`.venv/bin/python scripts/sweep.py --workers W [--limit N]` on a dask.distributed LocalCluster; "
               "each worker reuses its FMU instances (fmi2Reset). Target: full grid (192 circle runs + line + "
               "square) with 2 workers ≤ 5 min.\n")
    out.append("| runs | workers | wall |")
    out.append("|---|---|---|")
    cases = [(8, 1), (8, 2)] if quick else [(8, 1), (8, 2), (32, 1), (32, 2), (None, 2)]
    for limit, workers in cases:
        cmd = [PY, "scripts/sweep.py", "--workers", str(workers), "--no-progress", "--quiet",
               "--json", str(ROOT / "out" / f"sweep_{limit}_{workers}.json")]
        if limit:
            cmd += ["--limit", str(limit)]
        _, wall = sh(cmd, timeout=3600)
        out.append(f"| {limit or 'full grid'} | {workers} | {wall:.1f} s |")
    out.append("")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="fewer repeats, short peer run, small sweep")
    ap.add_argument("--only", default="criterion,instructions,fmu,rust,fmpy,peer,plant,sweep")
    a = ap.parse_args()
    repeat = 2 if a.quick else a.repeat
    only = set(a.only.split(","))
    out = [BEGIN, "",
           f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on {platform.node()} "
           f"({os.cpu_count()} cores, {cpu_model()}), by `scripts/bench`.", ""]
    fmpy_wall = None
    steps = [("criterion", lambda: criterion_section(out)),
             ("instructions", lambda: instructions_section(out)),
             ("fmu", lambda: fmu_step_section(out)),
             ("rust", lambda: rust_loop_section(out, repeat)),
             ("fmpy", None),
             ("peer", None),
             ("plant", lambda: plant_cost_section(out, repeat)),
             ("sweep", lambda: sweep_section(out, a.quick))]
    for name, fn in steps:
        if name not in only:
            continue
        try:
            if name == "fmpy":
                fmpy_wall = fmpy_section(out, repeat)
            elif name == "peer":
                peer_section(out, fmpy_wall, 2.0 if a.quick else 20.0)
            else:
                fn()
        except Exception as e:  # noqa: BLE001 - a failed figure is reported, not hidden
            out.append(f"**{name}: measurement failed**: `{str(e).splitlines()[0][:300]}`\n")
            print(f"[bench] {name} failed: {e}", file=sys.stderr)
    out.append(END)
    text = "\n".join(out)
    old = DOC.read_text() if DOC.exists() else "# Performance\n\n"
    if BEGIN in old and END in old:
        new = old[:old.index(BEGIN)] + text + old[old.index(END) + len(END):]
    else:
        new = old.rstrip() + "\n\n" + text + "\n"
    DOC.write_text(new)
    print(f"[bench] wrote {DOC}")


if __name__ == "__main__":
    main()
