"""Run one case (see cases.py) in this process, reusing the process's FMU instances
(FMUPool: instantiate once, fmi2Reset between runs). This is the Dask task.

The engine of a run: "fmu" (the ctypes loop over the FMU binaries, fivebar.loop; the default) or
"native" (the same loop in Rust over the same models, fivebar.native: the same signals bit for
bit), chosen by run_case's `engine` argument or the case's "engine" key. run_batch runs a list of
cases in one call (one Dask task for many short runs)."""

from __future__ import annotations

import os
import time
from pathlib import Path

from . import fmu

from .config import apply_param_args, base_params, merge, nominal_duration, settings_params
from .fmu import FMUError, pool
from .loop import H, ClosedLoop
from .metrics import steady_state_error, thesis_norms

_LOOPS: dict[str, ClosedLoop] = {}


def get_loop(controller: str) -> ClosedLoop:
    lp = _LOOPS.get(controller)
    if lp is None:
        lp = ClosedLoop(controller, pool())
        _LOOPS[controller] = lp
    return lp


def case_params(loop, c: dict) -> dict:
    p = base_params(loop, task=c["task"], radius=c.get("radius"), frequency=c.get("frequency"),
                    load_g=c.get("load", 0), formulation=c.get("formulation", "ggl"))
    p = merge(p, settings_params(loop, c.get("settings", {})))
    apply_param_args(loop, p, c.get("param", []))
    return p


ENGINES = ("fmu", "native")


def engine_of(c: dict, engine: str | None = None) -> str:
    """The engine of case `c`: `engine`, else c["engine"], else "fmu"."""
    e = engine or c.get("engine") or "fmu"
    if e not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {e!r}")
    return e


def run_case(c: dict, keep=False, h: float = H, engine: str | None = None) -> dict:
    """Returns {"id", "case", "norms" or "steady", "timing", "pid", "wall_s"} (and "result" if keep).
    engine: "fmu" or "native" (default: the case's "engine" key, else "fmu")."""
    if engine_of(c, engine) == "native":
        from . import native
        return native.run_case(c, keep=keep, h=h)
    t0 = time.perf_counter()
    d = c.get("fmu_dir")
    if d and fmu.FMU_DIR != Path(d) and Path(d).is_dir() and not os.environ.get("FIVEBAR_FMU_DIR"):
        # a Dask worker that imported this package from an uploaded zip: use the client's FMU
        # folder when it exists here (same machine or shared file system)
        fmu.FMU_DIR = Path(d)
    loop = get_loop(c["controller"])
    p = case_params(loop, c)
    dur = c.get("duration") or nominal_duration(c["task"], c.get("radius"), c.get("frequency"), loop, p["controller"])
    try:
        res = loop.run(p, duration=dur, h=h)
    except FMUError as e:
        # a run that fails (e.g. an unstable gain set drives the robot into a singularity) is a
        # result, reported in the tables, not the end of a sweep
        return {"id": c["id"], "case": c, "error": str(e), "pid": os.getpid(), "duration": 0.0,
                "timing": {"steps": 0}, "wall_s": time.perf_counter() - t0}
    out = {"id": c["id"], "case": c, "timing": res.timing, "pid": os.getpid(), "duration": res.meta["duration"]}
    out["norms"] = thesis_norms(res)
    if c.get("kind") == "setpoint":
        sw = c.get("settings", {}).get("switch_time", dur / 2)
        out["steady"] = {"D": steady_state_error(res, sw), "U": steady_state_error(res, res.meta["duration"] + h)}
    out["final_phi_norm"] = float(abs(res.col("plant.phi_norm")[-1]))
    out["wall_s"] = time.perf_counter() - t0
    if keep:
        out["result"] = res
    return out


def run_batch(cases: list[dict], keep=False, h: float = H, engine: str | None = None, threads: int | None = 1) -> list[dict]:
    """run_case of each case, in order. With the native engine (`engine`, or every case's "engine"
    key) all runs are one call of the engine on `threads` threads (1: the Dask worker's core);
    with the FMU engine they run one after the other."""
    if cases and all(engine_of(c, engine) == "native" for c in cases):
        from . import native
        return native.run_case_batch(cases, keep=keep, h=h, threads=threads)
    return [run_case(c, keep=keep, h=h, engine=engine) for c in cases]
