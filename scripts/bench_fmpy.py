#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Benchmark of the fmpy closed loop: 20 s simulated = 25,000 communication steps of
0.8 ms through the three FMUs (ABS, circle r = 0.2 m, f = 0.2 Hz, the chapter-5 interface),
median of --repeat runs, with the breakdown of the loop's wall time: inside each FMU's doStep,
inside the seven get/set calls per step, and in Python. Also the same loop written with fmpy's
list-based FMU2Slave.getReal/setReal/doStep (what a straightforward master does), to show what
the ctypes fast path saves.

  .venv/bin/python scripts/bench_fmpy.py [--repeat 5] [--duration 20] [--json out/bench_fmpy.json]
"""

from __future__ import annotations

import argparse
import json
import statistics as st
import sys
import time
from pathlib import Path

from fivebar.config import base_params
from fivebar.loop import H, ClosedLoop, time_breakdown_text


def plain_fmpy_loop(loop: ClosedLoop, params: dict, duration: float) -> float:
    """The same order with fmpy's high-level calls (lists in, lists out); returns the loop wall time."""
    pl, ct, mo = loop.plant, loop.ctrl, loop.motor
    for f in (pl, mo, ct):
        f.reset()
    pl.initialize(params.get("plant", {}), 0.0, duration)
    y = pl.slave.getReal([pl.var("q1").vr, pl.var("q2").vr])
    ct.initialize(params.get("controller", {}), 0.0, duration)
    mo.initialize(params.get("motor", {}), 0.0, duration)
    vp = [pl.var(n).vr for n in ("q1", "q2", "dq1", "dq2")]
    vci = [ct.var(n).vr for n in ("q1", "q2")]
    vco = [ct.var(n).vr for n in ("Va1", "Va2", "q1d", "q2d")]
    vmi = [mo.var(n).vr for n in ("Va1", "Va2", "w1", "w2")]
    vmo = [mo.var(n).vr for n in ("tau1", "tau2")]
    vpi = [pl.var(n).vr for n in ("tau1", "tau2")]
    n = int(round(duration / H))
    t0 = time.perf_counter()
    for k in range(n):
        t = k * H
        y = pl.slave.getReal(vp)
        ct.slave.setReal(vci, y[:2])
        c = ct.slave.getReal(vco)
        mo.slave.setReal(vmi, [c[0], c[1], y[2], y[3]])
        tau = mo.slave.getReal(vmo)
        pl.slave.setReal(vpi, tau)
        ct.slave.doStep(t, H)
        mo.slave.doStep(t, H)
        pl.slave.doStep(t, H)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--json", default="out/bench_fmpy.json")
    a = ap.parse_args(argv)
    loop = ClosedLoop("ABS")
    report = {"duration_s": a.duration, "steps": int(round(a.duration / H)), "repeat": a.repeat, "formulations": {}}
    for form in ("ggl", "index1", "ode"):
        p = base_params(loop, task="circle", radius=0.2, frequency=0.2, load_g=0, formulation=form)
        runs = [loop.run(p, duration=a.duration).timing for _ in range(a.repeat)]
        med = {k: st.median([r[k] for r in runs]) for k in runs[0] if isinstance(runs[0][k], (int, float))}
        report["formulations"][form] = {"median": med, "loop_wall_s_all": [r["loop_wall_s"] for r in runs]}
        print(f"[bench] fmpy closed loop, {a.duration:g} s simulated, plant {form}, median of {a.repeat}:")
        print(time_breakdown_text(med))
    p = base_params(loop, task="circle", radius=0.2, frequency=0.2, load_g=0, formulation="ggl")
    plain = [plain_fmpy_loop(loop, p, a.duration) for _ in range(max(1, a.repeat // 2))]
    report["plain_fmpy_api_loop_wall_s"] = st.median(plain)
    fast = report["formulations"]["ggl"]["median"]["loop_wall_s"]
    print(f"[bench] the same loop with fmpy's list-based getReal/setReal/doStep: {st.median(plain):.3f} s "
          f"(the ctypes fast path: {fast:.3f} s, {st.median(plain) / fast:.2f}x faster)")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(report, indent=1))
        print(f"[bench] wrote {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
