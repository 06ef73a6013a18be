"""The closed loop as an SSP 1.0 package: build target/fmu/ClosedLoop.ssp from
ssp/SystemStructure.ssd, the parameter sets of the thesis's cases and the FMUs,
and run it in libcosim (libcosimpy), in Ecos (ecospy) or through fmpy's FMU2Slave with our own
Jacobi master (run_fmpy; fmpy's simulate_ssp starts every connection at 0).

  .venv/bin/python scripts/ssp.py build                 # parameter sets + ClosedLoop.ssp
  .venv/bin/python scripts/ssp.py run --engine libcosim --case readme --duration 10
  .venv/bin/python scripts/ssp.py run --engine ecos --law BS --case ch5_square_100g --duration 2
  .venv/bin/python scripts/ssp.py run --engine fmpy --law PD --case readme --duration 2
  .venv/bin/python scripts/ssp.py list

Package layout: SystemStructure.ssd (AdaptiveBackstepping), ClosedLoop_{BS,APD,PD}.ssd
(the other laws), resources/*.fmu, parameters/<case>.{controller_<LAW>,motor,robot}.ssv.
The parameter sets are written from the case definitions (python/fivebar/cases.py) with the
parameter names that the FMUs declare; for a tracking case the robot's start values q1, q2 are
q_d(0) read from the controller FMU. Every set is named after its case (name="<case>", the same
in the case's three files), and each SSD binds to each component one set, the README case's:
libcosim applies each component's first binding, Ecos the sets of the name it is given
(init(parameter_set="readme")), so both apply the whole case. See docs/python.md for what runs
where.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from . import cases as C
from .fmu import CONTROLLERS, FMU_DIR, MOTOR, PLANT, ROOT, fmu_path

SSP_SRC = ROOT / "ssp"
SSP_OUT = FMU_DIR / "ClosedLoop.ssp"
LAW_SSD = {"ABS": "SystemStructure.ssd", "BS": "ClosedLoop_BS.ssd", "APD": "ClosedLoop_APD.ssd", "PD": "ClosedLoop_PD.ssd"}
COMPONENT_ROLE = {"controller": "controller", "motor": "motor", "robot": "plant"}
# the signals the runners record, per SSD component
SIGNALS = {"robot": ("q1", "q2", "dq1", "dq2", "phi_norm"), "controller": ("q1d", "q2d", "Va1", "Va2"),
           "motor": ("tau1", "tau2")}


def ssp_cases() -> dict:
    """Parameter sets shipped in the package: name -> case (law-independent settings are
    given for both gain families; each law's file keeps the ones its FMU declares).

    Every set is master-independent (cases.MASTER_INDEPENDENT: computation_delay = 1, motor
    output_mode = 2) except ch4_circle_case1, the idealised chapter-4 simulation (tau = 0, no
    voltage limit), which diverges with any computation delay and so keeps the thesis's zero
    delay and the direct motor: it is correct only in a Gauss-Seidel master; and twin, the calibrated
    robot of docs/calibration.md (fivebar.twin), which keeps the calibration's direct motor.

    The twin set's plant is the GGL DAE, not the calibration's reduced ODE: the reduced ODE stops
    near the singular set (the r = 0.2 m circles pass close to it), and an SSP master cannot repeat
    such a run with another formulation as scripts/cosim.py --twin does, while the GGL DAE runs
    every cell of Tables 5-1 to 5-10 (its cost: docs/performance.md, "The twin's formulation")."""
    both_exp = dict(C.TRACKING_EXP, **C.MASTER_INDEPENDENT)
    out = {
        "readme": C.case("readme", "ABS", "circle", 0.15, 0.1, 100, settings=both_exp),
        "ch5_circle_case1_100g": C.case("c1", "ABS", "circle", 0.05, 0.05, 100, settings=both_exp),
        "ch5_circle_case2_100g": C.case("c2", "ABS", "circle", 0.2, 0.05, 100, settings=both_exp),
        "ch5_circle_case3_100g": C.case("c3", "ABS", "circle", 0.05, 0.2, 100, settings=both_exp),
        "ch5_circle_case4_100g": C.case("c4", "ABS", "circle", 0.2, 0.2, 100, settings=both_exp),
        "ch5_line_100g": C.case("l", "ABS", "line", load=100, settings=both_exp),
        "ch5_square_100g": C.case("s", "ABS", "square", load=100, settings=both_exp),
        "ch5_setpoint_100g": C.case("sp", "ABS", "setpoint", load=100,
                                    settings=dict(C.SET_POINT_EXP, switch_time=C.SWITCH, **C.MASTER_INDEPENDENT)),
        "ch3_setpoint_case1": C.case("ch3", "ABS", "setpoint",
                                     settings=dict(C.SIM_INTERFACE, theta0=C.THETA0_SIM, gamma=C.GAMMA,
                                                   gamma_pd=C.GAMMA_PD, switch_time=C.SWITCH,
                                                   c=[3, 3, 10, 10], kp=[31, 31], kv=[10, 10],
                                                   **C.MASTER_INDEPENDENT)),
        "ch4_circle_case1": C.case("ch4", "ABS", "circle", 0.2, 0.2,
                                   settings=dict(C.SIM_INTERFACE, theta0=C.THETA0_SIM, gamma=C.GAMMA,
                                                 c=[20, 20, 80, 80], kp=[1600, 1600], kv=[80, 80],
                                                 motor_output_mode=1)),
    }
    # the calibrated robot (docs/calibration.md): the calibration's own loop, Gauss-Seidel with the
    # direct motor, so not master-independent (in libcosim the torque lags one more step)
    from .twin import twin_case
    tw = twin_case()
    if tw is not None:
        out["twin"] = dict(tw, formulation="ggl")
    return out


def _ssv(name: str, values: dict, fmu) -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
             f'version="1.0" name={quoteattr(name)}>', "  <ssv:Parameters>"]
    for k, v in values.items():
        t = fmu.var(k).type
        if t == "Real":
            val = repr(float(v))
            el = f'<ssv:Real value="{val}"/>'
        elif t in ("Integer", "Enumeration"):
            el = f'<ssv:Integer value="{int(float(v))}"/>'
        elif t == "Boolean":
            b = v if isinstance(v, bool) else str(v).strip().lower() in ("1", "true", "yes", "on", "1.0")
            el = f'<ssv:Boolean value="{"true" if b else "false"}"/>'
        else:
            el = f"<ssv:String value={quoteattr(str(v))}/>"
        lines.append(f"    <ssv:Parameter name={quoteattr(k)}>{el}</ssv:Parameter>")
    lines += ["  </ssv:Parameters>", "</ssv:ParameterSet>", ""]
    return "\n".join(lines)


def generate_parameter_sets(outdir: Path, only: list[str] | None = None) -> list[Path]:
    """The parameter sets of ssp_cases() (or of the names in `only`) into outdir: per case
    <case>.controller_<LAW>.ssv (each law), <case>.motor.ssv and <case>.robot.ssv, all named
    <case>, so that a master applying one named set (Ecos) reaches the three components."""
    from fivebar.runner import case_params, get_loop
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for name, case in ssp_cases().items():
        if only is not None and name not in only:
            continue
        for law in CONTROLLERS:
            c = dict(case, controller=law)
            loop = get_loop(law)
            p = case_params(loop, c)
            if c["task"] != "setpoint":
                qd0 = loop.reference_start(p["controller"], 1.0)
                p["plant"]["q1"], p["plant"]["q2"] = qd0
            f = outdir / f"{name}.controller_{law}.ssv"
            f.write_text(_ssv(name, p["controller"], loop.ctrl))
            written.append(f)
            if law == "ABS":
                for comp, role in (("motor", "motor"), ("robot", "plant")):
                    f = outdir / f"{name}.{comp}.ssv"
                    f.write_text(_ssv(name, p[role], loop.by_role[role]))
                    written.append(f)
    return written


def law_ssd(text: str, law: str, case: str = "readme") -> str:
    """The SSD of `law` with the parameter sets of `case` bound first."""
    t = text.replace("resources/AdaptiveBackstepping.fmu", f"resources/{CONTROLLERS[law]}.fmu")
    t = re.sub(r'parameters/[A-Za-z0-9_]+\.controller_[A-Z]+\.ssv', f"parameters/{case}.controller_{law}.ssv", t)
    t = re.sub(r'parameters/[A-Za-z0-9_]+\.motor\.ssv', f"parameters/{case}.motor.ssv", t)
    t = re.sub(r'parameters/[A-Za-z0-9_]+\.robot\.ssv', f"parameters/{case}.robot.ssv", t)
    if law != "ABS":
        t = t.replace("The controller here is AdaptiveBackstepping", f"The controller here is {CONTROLLERS[law]}")
    return t


def build(out: Path = SSP_OUT, regenerate=True, params_dir: Path | None = None) -> Path:
    """regenerate: write the parameter sets from the case definitions and the FMUs' names into
    params_dir (default ssp/parameters, the package sources) before zipping."""
    params_dir = Path(params_dir) if params_dir else SSP_SRC / "parameters"
    if regenerate:
        generate_parameter_sets(params_dir)
    ssd = (SSP_SRC / "SystemStructure.ssd").read_text()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".ssp.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for law, fname in LAW_SSD.items():
            z.writestr(fname, law_ssd(ssd, law))
        for n in [PLANT, MOTOR] + list(CONTROLLERS.values()):
            z.write(fmu_path(n), f"resources/{n}.fmu")
        for f in sorted(params_dir.glob("*.ssv")):
            z.write(f, f"parameters/{f.name}")
    os.replace(tmp, out)
    return out


def package_cases(ssp: Path) -> list[str]:
    """The cases whose parameter sets the package holds (parameters/<case>.robot.ssv)."""
    with zipfile.ZipFile(ssp) as z:
        return sorted(m.group(1) for n in z.namelist() if (m := re.fullmatch(r"parameters/(.+)\.robot\.ssv", n)))


def _default_case(ssp: Path) -> str | None:
    """The case that the package's SystemStructure.ssd binds (its robot's parameter set)."""
    with zipfile.ZipFile(ssp) as z:
        m = re.search(r'parameters/([A-Za-z0-9_]+)\.robot\.ssv', z.read("SystemStructure.ssd").decode())
    return m.group(1) if m else None


def unknown_case_message(ssp: Path, case: str) -> str | None:
    """None when the package holds the case, else the error that lists the valid ones."""
    valid = package_cases(ssp)
    if case in valid:
        return None
    return f"case '{case}' is not in {ssp}: the valid cases are {', '.join(valid)} (scripts/ssp.py list)"


def _extract_for(ssp: Path, law: str, case: str) -> tuple[str, Path]:
    msg = unknown_case_message(ssp, case)
    if msg:
        raise SystemExit(msg)
    d = tempfile.mkdtemp(prefix="fivebar-ssp-")
    with zipfile.ZipFile(ssp) as z:
        z.extractall(d)
    text = law_ssd((Path(d) / "SystemStructure.ssd").read_text(), law, case)
    target = Path(d) / f"run_{law}_{case}.ssd"
    target.write_text(text)
    return d, target


def quiet_libcosim(level="WARNING"):
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(getattr(CosimLogLevel, level))


def _ssv_values(path: Path) -> dict:
    from fmpy.ssp.ssd import read_ssv
    return {p.name: p.value for p in read_ssv(str(path)).parameters}


def run_libcosim(ssp: Path, law="ABS", case="readme", duration=10.0, h=0.0008, log_level="ERROR") -> dict:
    """libcosim applies a parameter set only to parameters and inputs; the robot's start angles
    q1, q2 (outputs with initial="exact") of a tracking case are set with
    cosim_execution_real_initial_value instead."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    quiet_libcosim(log_level)
    d, ssd = _extract_for(ssp, law, case)
    try:
        t0 = time.perf_counter()
        ex = CosimExecution.from_ssp_file(str(ssd), step_size=int(round(h * 1e9)))
        if ex is None:
            raise RuntimeError("libcosim could not load the SSP")
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        idx = {n: ex.slave_index_from_instance_name(n) for n in ("controller", "motor", "robot")}
        if any(v is None for v in idx.values()):
            raise RuntimeError(f"libcosim slaves missing: {idx}")
        vr = {}
        for n, i in idx.items():
            vr[n] = {v.name.decode(): v.reference for v in ex.slave_variables(i)}
        robot_set = _ssv_values(Path(d) / "parameters" / f"{case}.robot.ssv")
        for k in ("q1", "q2", "dq1", "dq2"):
            if k in robot_set:
                if not ex.real_initial_value(idx["robot"], vr["robot"][k], float(robot_set[k])):
                    raise RuntimeError(f"libcosim refused the initial value of robot.{k}")
        cols = [(comp, k) for comp, names in SIGNALS.items() for k in names]
        sel = {comp: [vr[comp][k] for k in names] for comp, names in SIGNALS.items()}
        n = int(round(duration / h))
        # row k: the values after step k, at t_(k+1) = (k + 1) h
        rec = np.empty((n, len(cols)))
        for k in range(n):
            if not ex.step(1):
                raise RuntimeError(f"libcosim step {k} failed")
            j = 0
            for comp, refs in sel.items():
                rec[k, j:j + len(refs)] = obs.last_real_values(idx[comp], refs)
                j += len(refs)
        wall = time.perf_counter() - t0
        del ex
    finally:
        shutil.rmtree(d, ignore_errors=True)
    sig = {f"{comp}.{k}": rec[:, j] for j, (comp, k) in enumerate(cols)}
    return _report("libcosim", law, case, n, wall, (np.arange(n) + 1) * h, sig)


# The loop's connections (fivebar.loop's wiring, the SSD's Connections): (start component, start
# connector, end component, end connector). The encoders and the back EMF read the motor shafts.
WIRING = (("robot", "motor_angle1", "controller", "q1"), ("robot", "motor_angle2", "controller", "q2"),
          ("controller", "Va1", "motor", "Va1"), ("controller", "Va2", "motor", "Va2"),
          ("robot", "motor_rate1", "motor", "w1"), ("robot", "motor_rate2", "motor", "w2"),
          ("motor", "tau1", "robot", "tau1"), ("motor", "tau2", "robot", "tau2"))


def _ecos():
    """ecospy; a clear error when it or its shared library's dependency (Debian's libtbb12) is
    missing."""
    try:
        from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure
    except (ImportError, OSError) as e:
        raise SystemExit(f"the ecos engine needs the Python package ecospy (scripts/requirements.txt) and the apt "
                         f"package libtbb12: run scripts/setup ({e})") from e
    return EcosLib, EcosSimulation, EcosSimulationStructure


class _EcosLog:
    """Ecos (ecospy 0.7.2) passes no FMI status on: it ignores what fmi2SetReal, fmi2DoStep, ...
    return and writes the FMUs' messages into its log at debug level only (to file descriptor 1).
    So around a run the log is set to debug and captured, and check() refuses the run when an FMU
    reported an error, and when the named parameter set did not reach all three components. Ecos
    instantiates with loggingOn = false, with which the FMUs log nothing (the standard's rule), so
    the FMUs' status categories are switched on for the run by FIVEBAR_FMU_LOG_STATUS=1 (read at
    instantiation; docs/fmi.md, "Logging")."""

    def __init__(self, EcosLib):
        self.lib = EcosLib
        self.lines: list[str] = []

    def __enter__(self):
        self.env = os.environ.get("FIVEBAR_FMU_LOG_STATUS")
        os.environ["FIVEBAR_FMU_LOG_STATUS"] = "1"
        sys.stdout.flush()
        self.file = tempfile.TemporaryFile()
        self.saved = os.dup(1)
        os.dup2(self.file.fileno(), 1)
        self.lib.set_log_level("debug")
        return self

    def __exit__(self, *exc):
        import ctypes
        ctypes.CDLL(None).fflush(None)
        self.lib.set_log_level("warn")
        if self.env is None:
            os.environ.pop("FIVEBAR_FMU_LOG_STATUS", None)
        else:
            os.environ["FIVEBAR_FMU_LOG_STATUS"] = self.env
        os.dup2(self.saved, 1)
        os.close(self.saved)
        self.file.seek(0)
        text = self.file.read().decode(errors="replace")
        self.file.close()
        self.lines = [ln.split("] [debug] ", 1)[-1] for ln in text.splitlines() if ln.strip()]
        return False

    def check(self, case: str, where: str) -> None:
        for ln in self.lines:
            if " fmi2Warning " in ln:
                print(f"[ssp] ecos: {ln}", file=sys.stderr)
        bad = [ln for ln in self.lines if re.search(r" fmi2(Error|Fatal|Discard) ", ln)]
        if bad:
            raise RuntimeError(f"Ecos ({where}): an FMU refused a call (Ecos does not check FMI statuses), so the "
                               f"run is invalid: " + " | ".join(bad[:3]))
        applied = [int(m.group(1)) for ln in self.lines
                   if (m := re.fullmatch(rf"Parameterset '{re.escape(case)}' applied to (\d+) instances", ln))]
        if applied != [3]:
            raise RuntimeError(f"Ecos ({where}) applied the parameter set '{case}' to {applied[0] if applied else 0} "
                               f"of the 3 components: every component must bind a set of that name")


class _EcosTmp:
    """A private TMPDIR for an Ecos run, removed afterwards: Ecos (ecospy 0.7.2) unzips a .ssp
    file into the temporary directory (std::filesystem::temp_directory_path, which reads TMPDIR)
    and leaves it there after the simulation is freed (19 MB per run of this package)."""

    def __enter__(self):
        self.dir = tempfile.mkdtemp(prefix="fivebar-ecos-")
        self.saved = os.environ.get("TMPDIR")
        os.environ["TMPDIR"] = self.dir
        return self

    def __exit__(self, *exc):
        if self.saved is None:
            os.environ.pop("TMPDIR", None)
        else:
            os.environ["TMPDIR"] = self.saved
        shutil.rmtree(self.dir, ignore_errors=True)
        return False


def _run_ecos_sim(sim, EcosLib, case: str, duration: float, h: float):
    """init(parameter_set=case) and the steps of an Ecos simulation; row k holds the values after
    step k, at t_(k+1)."""
    if not sim.init(parameter_set=case):
        raise RuntimeError(f"Ecos could not initialize with parameter set '{case}': {EcosLib.get_last_error()}")
    n = int(round(duration / h))
    ids = [f"{comp}::{k}" for comp, names in SIGNALS.items() for k in names]
    rec = np.empty((n, len(ids)))
    get = sim.get_real
    for k in range(n):
        sim.step(1)
        rec[k] = [get(i) for i in ids]
    return n, {f"{comp}.{k}": rec[:, j] for j, (comp, k) in
               enumerate((comp, k) for comp, names in SIGNALS.items() for k in names)}


def run_ecos(ssp: Path, law="ABS", case="readme", duration=10.0, h=0.0008) -> dict:
    """The package in Ecos (ecospy), which applies at initialization the parameter set named in
    init(parameter_set=...) to every component that binds a set of that name: here the case, the
    name shared by the case's three files. Ecos reads the SSD SystemStructure.ssd only, so the
    package file itself runs for its own law and case (AdaptiveBackstepping, readme); for another
    law or case the package is extracted and SystemStructure.ssd replaced by the law's SSD bound
    to the case (as the other runners do). Ecos sets the robot's start values q1, q2 from the set
    (in initialization mode, where FMI 2.0 allows initial="exact" variables to be set). Its
    fixed-step algorithm steps every component from the same inputs, then passes the outputs
    (Jacobi, as libcosim), with t_(k+1) = t_k + h accumulated in floating point."""
    EcosLib, EcosSimulation, _ = _ecos()
    ssp = Path(ssp)
    own = law == "ABS" and case == _default_case(ssp)
    d = None
    try:
        t0 = time.perf_counter()
        if own:
            source = str(ssp)
        else:
            d, ssd = _extract_for(ssp, law, case)
            shutil.copyfile(ssd, Path(d) / "SystemStructure.ssd")
            source = d
        with _EcosTmp(), _EcosLog(EcosLib) as log:
            sim = EcosSimulation(step_size=h, ssp_path=source)
            try:
                n, sig = _run_ecos_sim(sim, EcosLib, case, duration, h)
            finally:
                sim.free()
        log.check(case, f"{law}, case {case}")
        wall = time.perf_counter() - t0
    finally:
        if d is not None:
            shutil.rmtree(d, ignore_errors=True)
    rep = _report("ecos", law, case, n, wall, (np.arange(n) + 1) * h, sig)
    rep["source"] = "package file" if own else "extracted package, SystemStructure.ssd = the law's SSD bound to the case"
    return rep


def run_ecos_wired(law: str, params: dict, duration=2.0, h=0.0008, case="case") -> dict:
    """The three FMUs of target/fmu wired directly in Ecos (no SSP): the connections WIRING and
    one parameter set `case` made of params ({role: {name: value}} with role plant, motor,
    controller, as fivebar.loop.ClosedLoop.run takes; each value typed as its FMU declares it).
    For a tracking task the robot starts at q_d(0), read from the controller FMU, unless the
    plant's q1, q2 are given (ClosedLoop.run's start_on_reference)."""
    from .loop import ClosedLoop
    EcosLib, EcosSimulation, EcosSimulationStructure = _ecos()
    loop = ClosedLoop(law)
    plant = dict(params.get("plant", {}))
    if "q1" not in plant and "q2" not in plant:
        ref = loop.reference_start(params.get("controller", {}), int(round(duration / h)) * h)
        if ref is not None:
            plant["q1"], plant["q2"] = ref
    comp = {"robot": ("plant", PLANT), "motor": ("motor", MOTOR), "controller": ("controller", CONTROLLERS[law])}
    values = {}
    for name, (role, _) in comp.items():
        fmu = loop.by_role[role]
        for k, v in (plant if role == "plant" else params.get(role, {})).items():
            t = fmu.var(k).type
            if t == "Real":
                v = float(v)
            elif t in ("Integer", "Enumeration"):
                v = int(float(v))
            elif t == "Boolean":
                v = v if isinstance(v, bool) else str(v).strip().lower() in ("1", "true", "yes", "on", "1.0")
            else:
                raise SystemExit(f"parameter {role}.{k}: type {t} is not supported by this runner")
            values[f"{name}::{k}"] = v
    t0 = time.perf_counter()
    with _EcosTmp(), _EcosLog(EcosLib) as log:
        ss = EcosSimulationStructure()
        try:
            for name, (_, fmu_name) in comp.items():
                ss.add_model(name, str(fmu_path(fmu_name)))
            for a, ao, b, bi in WIRING:
                ss.make_real_connection(f"{a}::{ao}", f"{b}::{bi}")
            if not ss.add_parameter_set(case, values):
                raise RuntimeError(f"Ecos refused the parameter set: {EcosLib.get_last_error()}")
            sim = EcosSimulation(step_size=h, structure=ss)
            try:
                n, sig = _run_ecos_sim(sim, EcosLib, case, duration, h)
            finally:
                sim.free()
        finally:
            ss.free()
    log.check(case, f"{law}, FMUs wired directly")
    wall = time.perf_counter() - t0
    return _report("ecos (wired)", law, case, n, wall, (np.arange(n) + 1) * h, sig)


def _report(engine, law, case, n, wall, t, sig) -> dict:
    """The summary of a run whose signals `sig` ({component.name: array}) are sampled at `t`."""
    e1 = np.degrees(sig["controller.q1d"] - sig["robot.q1"])
    e2 = np.degrees(sig["controller.q2d"] - sig["robot.q2"])
    exc = np.degrees(np.column_stack([sig["controller.q1d"], sig["controller.q2d"]])
                     - [sig["controller.q1d"][0], sig["controller.q2d"][0]])
    ratio = float(np.sqrt(np.mean(e1 ** 2 + e2 ** 2)) / max(np.sqrt(np.mean(np.sum(exc ** 2, axis=1))), 1e-300))
    return {"engine": engine, "law": law, "case": case, "steps": n, "wall_s": wall, "tracking_ratio": ratio,
            "norm_q1_deg": float(np.linalg.norm(e1)), "norm_q2_deg": float(np.linalg.norm(e2)),
            "max_phi_norm": float(np.max(np.abs(sig["robot.phi_norm"]))),
            "final_q": [float(sig["robot.q1"][-1]), float(sig["robot.q2"][-1])],
            "finite": bool(all(np.all(np.isfinite(v)) for v in sig.values())), "t": t, "signals": sig}


def _read_ssd(path: Path):
    """Components {name: (source, [parameter-set sources])} and connections [(start component,
    start connector, end component, end connector)] of an SSD (the subset this package uses:
    one flat system of FMU components)."""
    from lxml import etree
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription"}
    root = etree.parse(str(path)).getroot()
    comps = {c.get("name"): (c.get("source"), [b.get("source") for b in c.findall("ssd:ParameterBindings/ssd:ParameterBinding", ns)])
             for c in root.findall("ssd:System/ssd:Elements/ssd:Component", ns)}
    conns = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.findall("ssd:System/ssd:Connections/ssd:Connection", ns)]
    return comps, conns


def _set(fmu, var, value) -> None:
    if var.type == "Real":
        fmu.setReal([var.valueReference], [float(value)])
    elif var.type in ("Integer", "Enumeration"):
        fmu.setInteger([var.valueReference], [int(float(value))])
    elif var.type == "Boolean":
        fmu.setBoolean([var.valueReference], [value in (True, 1, "1", "true")])
    else:
        raise SystemExit(f"parameter {var.name}: type {var.type} is not supported by this runner")


def run_fmpy(ssp: Path, law="ABS", case="readme", duration=2.0, h=0.0008, libcosim_time=False) -> dict:
    """The package through fmpy's FMU2Slave with our own fixed-step Jacobi master, the algorithm
    of libcosim: read the law's SSD and the case's parameter sets, set the parameters (and the
    robot's start values), then in initialization mode pass every connected output to its input
    (one pass per component, so that values settle along a chain), then per step: doStep every
    component, read every connected output, set the inputs. fmpy's own simulate_ssp is not used:
    it starts every connection at 0 (the controller's first sample would see q = (0, 0)), reads
    SystemStructure.ssd only and labels the values after a step with the time before it
    (docs/python.md).

    The communication points are t_k = k h; libcosim_time: libcosim's instead, integer
    nanoseconds converted to seconds (t_k = k h_ns / 1e9, step t_(k+1) - t_k), with which this
    runner reproduces libcosim bit for bit."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.ssp.ssd import read_ssv
    d, ssd = _extract_for(ssp, law, case)
    inst, dirs = {}, []
    try:
        comps, conns = _read_ssd(ssd)
        n = int(round(duration / h))
        t0 = time.perf_counter()
        variables = {}
        for name, (source, bindings) in comps.items():
            md = read_model_description(str(Path(d) / source), validate=False)
            unz = extract(str(Path(d) / source))
            dirs.append(unz)
            f = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=name)
            f.instantiate()
            inst[name] = f
            variables[name] = {v.name: v for v in md.modelVariables}
            f.setupExperiment(startTime=0.0, stopTime=n * h)
            for b in bindings:
                for p in read_ssv(str(Path(d) / b)).parameters:
                    if p.name not in variables[name]:
                        raise SystemExit(f"parameter set {b}: {name} has no variable {p.name}")
                    _set(f, variables[name][p.name], p.value)
            f.enterInitializationMode()
        link = [(inst[a], variables[a][ao].valueReference, inst[b], variables[b][bi].valueReference)
                for a, ao, b, bi in conns]
        for _ in comps:
            for fa, ra, fb, rb in link:
                fb.setReal([rb], fa.getReal([ra]))
        for f in inst.values():
            f.exitInitializationMode()
        refs = {comp: [variables[comp][k].valueReference for k in names] for comp, names in SIGNALS.items()}
        rec = {comp: np.empty((n, len(names))) for comp, names in SIGNALS.items()}
        h_ns = int(round(h * 1e9))
        for k in range(n):
            t, dt = ((k * h_ns) / 1e9, ((k + 1) * h_ns) / 1e9 - (k * h_ns) / 1e9) if libcosim_time else (k * h, h)
            for f in inst.values():
                f.doStep(currentCommunicationPoint=t, communicationStepSize=dt)
            values = [fa.getReal([ra])[0] for fa, ra, _, _ in link]
            for (_, _, fb, rb), v in zip(link, values):
                fb.setReal([rb], [v])
            for comp, r in refs.items():
                rec[comp][k] = inst[comp].getReal(r)
        wall = time.perf_counter() - t0
    finally:
        for f in inst.values():
            try:
                f.terminate()
                f.freeInstance()
            except Exception:
                pass
        for x in dirs + [d]:
            shutil.rmtree(x, ignore_errors=True)
    sig = {f"{comp}.{k}": rec[comp][:, j] for comp, names in SIGNALS.items() for j, k in enumerate(names)}
    return _report("fmpy", law, case, n, wall, (np.arange(n) + 1) * h, sig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build")
    b.add_argument("--out", default=str(SSP_OUT))
    b.add_argument("--no-regenerate", action="store_true", help="use ssp/parameters as they are")
    r = sub.add_parser("run")
    r.add_argument("--ssp", default=str(SSP_OUT))
    r.add_argument("--engine", choices=["libcosim", "fmpy", "ecos"], default="libcosim",
                   help="libcosim (libcosimpy), fmpy (our Jacobi master on fmpy's FMU2Slave) or ecos (ecospy)")
    r.add_argument("--law", choices=list(CONTROLLERS), default="ABS")
    r.add_argument("--case", default="readme", help="a parameter set of the package (scripts/ssp.py list)")
    r.add_argument("--duration", type=float, default=None,
                   help="simulated seconds (default 10 for libcosim and ecos, 2 for fmpy)")
    sub.add_parser("list")
    a = ap.parse_args(argv)
    if a.cmd == "build":
        out = build(Path(a.out), regenerate=not a.no_regenerate)
        print(f"[ssp] wrote {out} ({out.stat().st_size / 1e6:.1f} MB)")
        return 0
    if a.cmd == "list":
        for k, c in ssp_cases().items():
            print(f"{k}: {c['task']} r={c['radius']} f={c['frequency']} load={c['load']} g")
        return 0
    ssp = Path(a.ssp)
    if not ssp.is_file():
        print(f"[ssp] {ssp} not found: run scripts/ssp.py build first", file=sys.stderr)
        return 2
    msg = unknown_case_message(ssp, a.case)
    if msg:
        print(f"[ssp] {msg}", file=sys.stderr)
        return 2
    dur = a.duration if a.duration is not None else (2.0 if a.engine == "fmpy" else 10.0)
    rep = {"libcosim": run_libcosim, "fmpy": run_fmpy, "ecos": run_ecos}[a.engine](ssp, a.law, a.case, dur)
    print(f"[ssp] {rep['engine']}: {rep['law']} case {rep['case']}, {rep['steps']} steps in {rep['wall_s']:.2f} s; "
          f"||q1d-q1|| = {rep['norm_q1_deg']:.4f} deg, ||q2d-q2|| = {rep['norm_q2_deg']:.4f} deg, "
          f"max |phi| = {rep['max_phi_norm']:.2e}, finite: {rep['finite']}")
    return 0 if rep["finite"] and math.isfinite(rep["norm_q1_deg"]) else 1
