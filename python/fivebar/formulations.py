"""The closed loop with the plant's three formulations (GGL index-2 DAE, index-1 DAE, reduced
ODE) and, fourth, the reduced ODE through Model Exchange integrated by fmpy's CVode
(fivebar.me.MeFMU, at the plant's rtol): max |dq| between them and their constraint residuals.
The command line is scripts/dae_vs_ode.py, whose documentation explains CHECK_SETTINGS."""

from __future__ import annotations

import time

import numpy as np

from .config import FORMULATIONS, apply_param_args, base_params, nominal_duration
from .loop import H, ClosedLoop
from .me import MeFMU

CHECK_SETTINGS = ("controller.counts_per_rev=0", "robot.rtol=1e-10", "robot.atol=1e-12")
NAMES = {"ggl": "GGL index-2 DAE", "index1": "index-1 DAE", "ode": "reduced ODE", "me": "ODE, ME (CVode)"}
#: the runs: the three formulations of the co-simulation plant, then the Model Exchange plant
RUNS = (*FORMULATIONS, "me")


def compare(controller="ABS", task="circle", radius=None, frequency=None, load=0.0, duration=None,
            params=None, h=H, progress=False, keep_quantization=False, record_locals=False):
    loop = ClosedLoop(controller)
    params = list(params or [])
    if not keep_quantization:
        params = list(CHECK_SETTINGS) + params
    runs = {}
    me_plant = None
    for form in RUNS:
        run_loop = loop
        if form == "me":
            me_plant = MeFMU(loop.plant.name, "plant", fmi=loop.plant.fmi)
            run_loop = ClosedLoop.from_fmus(me_plant, loop.motor, loop.ctrl, loop.controller_key)
        p = base_params(run_loop, task=task, radius=radius, frequency=frequency, load_g=load,
                        formulation="ode" if form == "me" else form)
        apply_param_args(run_loop, p, params)
        dur = duration if duration is not None else nominal_duration(task, radius, frequency, run_loop)
        t0 = time.perf_counter()
        try:
            res = run_loop.run(p, duration=dur, h=h, progress=progress, record_locals=record_locals)
        finally:
            if me_plant is not None and form == "me":
                me_plant.free()
        res.timing["total_s"] = time.perf_counter() - t0
        runs[form] = res
    qcols = [f"plant.q{i}" for i in range(1, 5)]
    diffs = {}
    forms = list(RUNS)
    for i, a in enumerate(forms):
        for b in forms[i + 1:]:
            diffs[f"{a}-{b}"] = {c.split(".")[1]: float(np.max(np.abs(runs[a].col(c) - runs[b].col(c))))
                                 for c in qcols}
    report = {
        "controller": controller, "task": task, "radius": radius, "frequency": frequency, "load_g": load,
        "duration": runs["ggl"].meta["duration"], "steps": runs["ggl"].timing["steps"],
        "max_abs_dq_rad": diffs,
        "phi_norm_max": {f: float(np.max(np.abs(r.col("plant.phi_norm")))) for f, r in runs.items()},
        "phi_norm_final": {f: float(abs(r.col("plant.phi_norm")[-1])) for f, r in runs.items()},
        "wall_s": {f: r.timing["total_s"] for f, r in runs.items()},
        "loop_s": {f: r.timing["loop_wall_s"] for f, r in runs.items()},
        "plant_doStep_s": {f: r.timing["doStep_plant_s"] for f, r in runs.items()},
    }
    report["ggl_vs_ode_max"] = max(diffs["ggl-ode"].values())
    report["ode_vs_me_max"] = max(diffs["ode-me"].values())
    report["quantization"] = bool(keep_quantization)
    report["params"] = params
    return report, runs
