"""The native engine: the closed loop of fivebar.loop run in Rust, in this process, by the module
fivebar._native (crates native/ and native/python, built by scripts/build-native).

It is the same loop, not a model of it: the Rust master (native/src/lib.rs) creates FMI 2.0
instances of the very models the FMU binaries serve, through the FMU's own FMI layer (fmi2/), and
makes the calls of ClosedLoop.run in the same order (initialization of plant, controller, motor;
Gauss-Seidel or Jacobi at each communication point; doStep controller, motor, plant). The signals
are the FMU loop's bit for bit (python/tests/test_native.py); what goes is the cost of a ctypes
call and of the Python loop per FMI call. The FMU loop stays the reference (scripts/cosim.py runs
it); docs/python.md, "Native engine", and docs/performance.md have the details and the figures.

  from fivebar import native
  res = native.run("ABS", {"plant": {"formulation": 3}, "controller": {"task": 2}}, duration=5.0)
  res.col("plant.q1")                            # a fivebar.loop.Result, as ClosedLoop.run returns
  many = native.run_batch([{"controller": "PD", "params": p, "duration": 1.0} for p in sets])

  from fivebar.runner import run_case            # a case dict of fivebar.cases
  out = run_case(case, engine="native")          # or case["engine"] = "native"
  results, info = native.run_cases(cases)        # fivebar.dist.run_cases's signature: chunks of runs
                                                 # per Dask task (or serial), each chunk one call

Parameters are the FMUs' names ({role: {name: value}}, the names of each model's modelDescription),
looked up in the model's own variable table (fivebar._native.variables, the declaration the XML is
written from). A value out of range, a failed step, an unknown name raise NativeError (a
fivebar.fmu.FMUError) with the FMU's own message.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from . import manifest
from .fmu import FMU, FMUError, Var
from .loop import H, ORDERS, Result, check_interface

ENGINES = ("native", "fmu")


class NativeError(FMUError):
    """A run of the native engine failed: the FMU's message (a refused value names the variable,
    the value and its range), or an unknown name with the declared ones."""


def _module():
    try:
        from . import _native
    except ImportError as e:
        raise NativeError(f"the native engine fivebar._native is not built ({e}); build it with scripts/build-native "
                          f"(scripts/setup and scripts/test do)") from None
    return _native


def available() -> bool:
    """Whether fivebar._native is built and importable."""
    try:
        _module()
        return True
    except NativeError:
        return False


def default_threads() -> int:
    """The cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


class ModelTable:
    """The description half of fivebar.fmu.FMU (has, var, parameters, start_value, ...) read from
    the model's own variable table in fivebar._native: what fivebar.config maps the scripts'
    options and --param items through. The lookups are fivebar.fmu.FMU's."""

    has = FMU.has
    var = FMU.var
    start_value = FMU.start_value

    def __init__(self, name: str, role: str):
        self.name, self.role, self.fmi = name, role, 2
        rows = _module().variables(name)
        self.vars: dict[str, Var] = {
            r["name"]: Var(r["name"], r["vr"], r["type"], r["causality"], r["variability"], r["start"],
                           r["description"], r["unit"], r["min"], r["max"]) for r in rows}
        self.outputs = [r["name"] for r in rows if r["causality"] == "output"]
        self.inputs = [r["name"] for r in rows if r["causality"] == "input"]
        self.parameters = [r["name"] for r in rows if r["causality"] == "parameter"]

    def typed(self, name: str, value):
        """`value` converted as fivebar.fmu.FMU.set_value converts it for the variable's type (a
        float for a Real, an int for an Integer, ...). The range is the FMU's to check: its
        message is the error."""
        v = self.var(name)
        if v.type in ("Real", "Integer", "Enumeration"):
            try:
                fv = float(value)
            except (TypeError, ValueError):
                raise NativeError(f"{self.name}.{name} is {v.type}, got {value!r}") from None
            if v.type == "Real":
                return fv
            if not math.isfinite(fv) or fv != int(fv):
                raise NativeError(f"{self.name}.{name} is an Integer, got {value}")
            return int(fv)
        if v.type == "Boolean":
            if isinstance(value, str):
                value = value.strip().lower() in ("1", "true", "yes", "on")
            return bool(value)
        if v.type == "String":
            return str(value)
        raise NativeError(f"{self.name}.{name}: unsupported type {v.type}")


class NativeLoop:
    """fivebar.loop.ClosedLoop's interface (run, by_role, plant, motor, ctrl, controller_key) over
    the native engine, for the workspace's models of fmus.toml (law key ABS, BS, APD, PD)."""

    def __init__(self, controller: str):
        m = manifest.load()
        if controller not in m.controllers:
            raise ValueError(f"controller must be one of {list(m.controllers)} (fmus.toml), got {controller!r}")
        self.controller_key = controller
        self.plant = ModelTable(m.plant, "plant")
        self.motor = ModelTable(m.motor, "motor")
        self.ctrl = ModelTable(m.controllers[controller], "controller")
        self.by_role = {"plant": self.plant, "motor": self.motor, "controller": self.ctrl}
        for role, f in self.by_role.items():
            check_interface(f, role)

    def job(self, params: dict | None = None, duration: float = 20.0, h: float = H, tolerance: float | None = None,
            start_on_reference: bool = True, record_locals: bool = False, start_on_trajectory: bool = False,
            order: str = "gauss-seidel", keep: list[str] | None = None, profile: bool = False) -> dict:
        """The job dict of fivebar._native for ClosedLoop.run's arguments; keep: the record's
        columns to store ("plant.q1", ...; None: all)."""
        params = params or {}
        if order not in ORDERS:
            raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
        for role in params:
            if role not in self.by_role:
                raise ValueError(f"unknown role {role}")
        if int(round(duration / h)) < 1:
            raise ValueError("duration shorter than one step")
        typed = {r: {k: self.by_role[r].typed(k, v) for k, v in vals.items()} for r, vals in params.items()}
        return {"plant": self.plant.name, "motor": self.motor.name, "controller": self.ctrl.name, "params": typed,
                "duration": float(duration), "h": float(h), "tolerance": tolerance,
                "start_on_reference": bool(start_on_reference), "start_on_trajectory": bool(start_on_trajectory),
                "record_locals": bool(record_locals), "order": order, "keep": keep, "profile": bool(profile),
                # for the Result (not read by the engine)
                "_meta": {"controller": self.controller_key, "order": order,
                          "params": {r: dict(v) for r, v in params.items()}}}

    def run(self, params: dict | None = None, duration: float = 20.0, h: float = H, progress: bool = False,
            tolerance: float | None = None, start_on_reference: bool = True, record_locals: bool = False,
            start_on_trajectory: bool = False, order: str = "gauss-seidel", keep: list[str] | None = None,
            profile: bool = False) -> Result:
        """ClosedLoop.run natively (the same arguments and Result; `progress` is accepted and
        ignored: a run takes milliseconds). keep: store only these columns; profile: time the
        FMI calls (Result.timing's doStep_* and getset_s)."""
        job = self.job(params, duration, h, tolerance, start_on_reference, record_locals, start_on_trajectory,
                       order, keep, profile)
        return result_of(job, _module().run(_engine_job(job)))


def _engine_job(job: dict) -> dict:
    return {k: v for k, v in job.items() if not k.startswith("_")}


def result_of(job: dict, r: dict) -> Result:
    """The fivebar.loop.Result of an engine result dict (NativeError for a failed run)."""
    if "error" in r:
        raise NativeError(r["error"])
    n, h = r["steps"], job["h"]
    meta = dict(job["_meta"], h=h, duration=n * h, fmi=2, engine="native")
    return Result(np.arange(n) * h, list(r["columns"]), r["data"], dict(r["timing"]), meta)


_LOOPS: dict[str, NativeLoop] = {}


def get_loop(controller: str) -> NativeLoop:
    lp = _LOOPS.get(controller)
    if lp is None:
        lp = _LOOPS[controller] = NativeLoop(controller)
    return lp


def run(controller: str = "ABS", params: dict | None = None, **kw) -> Result:
    """One run of the law `controller` (NativeLoop.run's keywords)."""
    return get_loop(controller).run(params, **kw)


def run_batch(runs: list[dict], threads: int | None = None, errors: str = "raise") -> list:
    """Many runs in one call on `threads` threads (default: the cores of this process), with the
    interpreter released. runs: dicts {"controller": law key, "params": {...}, and NativeLoop.run's
    keywords}. Result i is what run(**runs[i]) gives, bit for bit, whatever the thread count.
    errors: "raise" (the first failed run's NativeError, naming its index) or "return" (a
    NativeError in its place)."""
    if errors not in ("raise", "return"):
        raise ValueError(f"errors must be 'raise' or 'return', got {errors!r}")
    jobs = []
    for r in runs:
        kw = dict(r)
        lp = get_loop(kw.pop("controller", "ABS"))
        kw.pop("progress", None)
        jobs.append(lp.job(kw.pop("params", None), **kw))
    out = _module().run_batch([_engine_job(j) for j in jobs], int(threads or default_threads()))
    res = []
    for i, (j, r) in enumerate(zip(jobs, out)):
        try:
            res.append(result_of(j, r))
        except NativeError as e:
            if errors == "raise":
                raise NativeError(f"run {i}: {e}") from None
            res.append(e)
    return res


# -- cases (fivebar.cases) ------------------------------------------------------------------------

def norm_columns(loop: NativeLoop) -> list[str]:
    """The columns fivebar.runner.run_case's norms read (fivebar.metrics: q_d and the encoder
    angle, and the constraint residual's norm)."""
    q = "motor_angle" if loop.plant.has("motor_angle1") else "q"
    return ["controller.q1d", "controller.q2d", f"plant.{q}1", f"plant.{q}2", "plant.phi_norm"]


def run_case(c: dict, keep=False, h: float = H) -> dict:
    """fivebar.runner.run_case natively: the same dict ({"id", "case", "norms" or "steady",
    "timing", "pid", "wall_s", ...}, "result" with keep)."""
    return run_case_batch([c], keep=keep, h=h, threads=1)[0]


def run_case_batch(cases: list[dict], keep=False, h: float = H, threads: int | None = 1) -> list[dict]:
    """run_case of every case in one call of the engine (`threads` threads; 1 inside a Dask task,
    whose worker is one core). Without keep only the columns of the norms are stored (about 40 B
    per step and run)."""
    from .config import nominal_duration
    from .metrics import steady_state_error, thesis_norms
    from .runner import case_params

    t0 = time.perf_counter()
    jobs, prep = [], []
    for c in cases:
        loop = get_loop(c["controller"])
        p = case_params(loop, c)
        dur = c.get("duration") or nominal_duration(c["task"], c.get("radius"), c.get("frequency"), loop,
                                                    p["controller"])
        jobs.append(loop.job(p, duration=dur, h=h, keep=None if keep else norm_columns(loop)))
        prep.append(dur)
    t_prep = time.perf_counter() - t0
    raw = _module().run_batch([_engine_job(j) for j in jobs], int(threads or default_threads()))
    pid = os.getpid()
    outs = []
    for c, j, r, dur in zip(cases, jobs, raw, prep):
        t1 = time.perf_counter()
        if "error" in r:
            # a failed run is a result (fivebar.runner.run_case)
            outs.append({"id": c["id"], "case": c, "error": r["error"], "pid": pid, "duration": 0.0,
                         "timing": {"steps": 0}, "wall_s": t_prep / len(cases)})
            continue
        res = result_of(j, r)
        out = {"id": c["id"], "case": c, "timing": res.timing, "pid": pid, "duration": res.meta["duration"]}
        out["norms"] = thesis_norms(res)
        if c.get("kind") == "setpoint":
            sw = c.get("settings", {}).get("switch_time", dur / 2)
            out["steady"] = {"D": steady_state_error(res, sw), "U": steady_state_error(res, res.meta["duration"] + h)}
        out["final_phi_norm"] = float(abs(res.col("plant.phi_norm")[-1]))
        # this run's share: its engine time, its preparation and its norms
        out["wall_s"] = (res.timing["init_s"] + res.timing["loop_wall_s"] + t_prep / len(cases)
                         + time.perf_counter() - t1)
        if keep:
            out["result"] = res
        outs.append(out)
    return outs


def _chunk_task(chunk: list[dict]) -> list[dict]:
    """One Dask task: a chunk of cases through the engine."""
    return run_case_batch(chunk, threads=1)


def chunks_of(cases: list[dict], chunk: int | None, workers: int) -> list[list[dict]]:
    """The cases in consecutive chunks of `chunk` runs (default: about four chunks per worker, so
    that a slow chunk does not leave a worker idle at the end)."""
    if not cases:
        return []
    size = chunk or max(1, math.ceil(len(cases) / (4 * max(1, workers))))
    return [cases[i:i + size] for i in range(0, len(cases), size)]


def run_cases(cases, scheduler=None, workers=2, serial=False, progress=True, desc="runs", client=None,
              chunk: int | None = None, threads: int | None = None):
    """fivebar.dist.run_cases with the native engine: (results in the order of cases, info). On
    Dask (a LocalCluster of `workers` processes, an existing scheduler, or an open client) the
    cases go in chunks of `chunk` runs, one Dask task per chunk, each one call of the engine on
    the worker's core; serially, all in one call on `threads` threads (default: this process's
    cores). The progress bar counts runs as their chunks finish."""
    from .dist import _bar, dask_client

    cases = list(cases)
    t0 = time.perf_counter()
    if serial:
        bar = _bar(len(cases), desc) if progress else None
        results = []
        for ch in chunks_of(cases, chunk or len(cases), 1):
            results += run_case_batch(ch, threads=threads or default_threads())
            if bar:
                bar.update(len(ch))
        if bar:
            bar.close()
        return results, {"wall_s": time.perf_counter() - t0, "workers": 1, "engine": "native",
                         "scheduler": "serial (this process)", "pids": [os.getpid()],
                         "threads": threads or default_threads()}
    from dask.distributed import as_completed

    with dask_client(scheduler, workers, client) as (client, where):
        t_start = time.perf_counter() - t0
        nw = len(client.scheduler_info().get("workers", {})) or workers
        parts = chunks_of(cases, chunk, nw)
        futs = client.map(_chunk_task, parts, pure=False)
        index = {f.key: i for i, f in enumerate(futs)}
        done: list = [None] * len(parts)
        bar = _bar(len(cases), desc) if progress else None
        for fut in as_completed(futs):
            i = index[fut.key]
            done[i] = fut.result()
            if bar:
                bar.update(len(parts[i]))
        if bar:
            bar.close()
        nworkers = len(client.scheduler_info().get("workers", {}))
    results = [r for part in done for r in part]
    info = {"wall_s": time.perf_counter() - t0, "startup_s": t_start, "workers": nworkers, "engine": "native",
            "chunks": len(parts), "chunk": len(parts[0]) if parts else 0,
            "scheduler": where, "pids": sorted({r["pid"] for r in results})}
    return results, info


def engine_arg(ap, default: str = "native") -> None:
    """The scripts' --engine option."""
    ap.add_argument("--engine", choices=ENGINES, default=default,
                    help=f"native: the Rust closed loop in this process (fivebar.native, the FMU loop's signals bit for "
                         f"bit, docs/python.md); fmu: the ctypes loop over the FMU binaries (default {default})")


def run_cases_with(engine: str, cases, **kw):
    """fivebar.dist.run_cases (engine "fmu") or run_cases above (engine "native")."""
    if engine == "native":
        return run_cases(cases, **kw)
    if engine != "fmu":
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    from .dist import run_cases as fmu_run_cases
    return fmu_run_cases(cases, **kw)


if __name__ == "__main__":  # pragma: no cover - a quick check of the build
    print(run("ABS", {"controller": {"task": 2}}, duration=1.0).timing, file=sys.stderr)
