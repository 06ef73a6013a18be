#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv-modelica/bin/python" "$0" "$@"'
"""The Modelica library `modelica/FiveBar` checked by Modelica tools against the Rust plant.

Run by `scripts/test` with the interpreter of `.venv-modelica` (Python >= 3.12, made by
`scripts/setup` from `scripts/requirements-modelica.txt`):

1. rumoca (a second Modelica front end) loads the library from its directory layout and flattens
   the robot and every example; each flat model must be balanced (as many equations as
   unknowns). A copy with one loop-closure equation deleted must be reported unbalanced.
2. The `modelica` toolchain parses and flattens the same source, reduces the index (the robot is
   an index-3 DAE with two Lagrange multipliers), generates Rust for the model and integrates it
   (Radau IIA with events) at the experiment annotation's tolerance.
3. Every example is compared with the Rust GGL DAE (SUNDIALS IDA, rtol 1e-12) of
   `core/examples/modelica_reference.rs` on the same scenario, sample by sample every 0.8 ms:
   max |q_i Modelica - q_i Rust| <= 1e-7 rad over the windows of the plant tests (2 s; free fall
   until |sin(q1+q3-q2-q4)| = 0.2, the singular set's neighbourhood), the end effector to 1e-7 m,
   and the free fall's mechanical energy constant to 1e-8 J in the Modelica run.
4. A copy of the library with the sign of one centrifugal term of (2.4) flipped, generated here,
   must fail the same comparison.
5. The DCMotor options (inductance, friction, backlash dead zone) on the sine-voltage scenario
   agree with the ParallelRobot and DCMotors FMUs co-simulated through FMPy (when target/fmu has
   them; scripts/test builds them first).
6. The continuous motors (Ts = 0) conserve mechanical + magnetic energy + resistive losses.

`--report FILE` also writes the numbers behind docs/modelica.md: the free-fall trajectory at
0.1/0.2/0.3/0.4 s from the Modelica run, the Rust DAE, the Rust ODE and the ParallelRobot FMU
(through FMPy, from target/fmu), and the wall times.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
LIBRARY = ROOT / "modelica" / "FiveBar"
FMU = ROOT / "target" / "fmu" / "ParallelRobot.fmu"
REFERENCE_BIN = ROOT / "target" / "release" / "examples" / "modelica_reference"
# Communication step of the plant tests and of the chapter-5 experiments (section 5.1).
H = 0.8e-3
# Agreement required between the Modelica run and the Rust DAE (rad for angles, m for positions).
BOUND_Q = 1e-7
BOUND_XY = 1e-7
# Energy conservation required of the Modelica free fall (J; E(0) = 4.64 J).
BOUND_ENERGY = 1e-8
# A perturbed model must miss the reference by far more than the bound.
PERTURBED_MIN = 1e-4
# Repetitions of the integrations timed for the report (the minimum is reported).
REPEATS = 3
# Length of the perturbed model's free fall (s).
PERTURBED_WINDOW = 0.3
# Tolerances of the Rust reference: GGL at rtol 1e-12 is within 2e-9 rad of a rtol 1e-13 run over
# 2 s of these scenarios (docs/model.md), well inside BOUND_Q.
REFERENCE_RTOL = 1e-12
REFERENCE_ATOL = 1e-14

# The examples, the scenario of core/tests/plant_common they reproduce, and the stop criterion of
# the reference run (|sin(q1+q3-q2-q4)| at which the free-fall window ends, as in the plant tests).
EXAMPLES = {
    "FiveBar.Examples.FreeFall": ("free-fall", 0.2),
    "FiveBar.Examples.ShortCircuit": ("short-circuit", 0.0),
    "FiveBar.Examples.SineVoltages": ("sine", 0.0),
}
# The term whose sign the perturbed copy flips: the centrifugal term C'_31 q̇1 of row 3 of (2.4).
PERTURB_FROM = "d13 * der(w1) + d33 * der(w3) + h1w1 * w1 + g3 ="
PERTURB_TO = "d13 * der(w1) + d33 * der(w3) - h1w1 * w1 + g3 ="
# The DCMotor options against the DCMotors FMU: inductance, viscous and Coulomb friction and the
# backlash dead zone of section 5.1, on the sine-voltage scenario (motor 1, motor 2).
MOTOR_OPTIONS = (
    {"L": 1e-3, "b": 0.05, "Fc": 0.02, "w_c": 0.01, "backlash": True, "v_plus": 0.05, "v_minus": -0.65},
    {"L": 1e-3, "b": 0.03, "Fc": 0.01, "w_c": 0.01, "backlash": True, "v_plus": 0.35, "v_minus": -0.65},
)
# The continuous motors (Ts = 0) short-circuited, motor 1 with inductance, motor 2 without: the
# mechanical energy plus the magnetic energy 1/2 L i² plus the resistive losses ∫ R i² dt is
# constant (Kt = Ke, so the back-EMF power equals the mechanical power of the motor).
CONTINUOUS_ENERGY = """
model ContinuousShortCircuitEnergy
  extends FiveBar.Examples.ShortCircuit(motor1(Ts = 0, L = 1e-3), motor2(Ts = 0, L = 0));
  Real loss(start = 0, fixed = true) "Energy dissipated in the armature resistances";
  Real balance "Mechanical and magnetic energy plus losses";
equation
  der(loss) = motor1.R * motor1.i ^ 2 + motor2.R * motor2.i ^ 2;
  balance = robot.energy + 0.5 * motor1.L * motor1.i ^ 2 + 0.5 * motor2.L * motor2.i ^ 2 + loss;
end ContinuousShortCircuitEnergy;
"""
# Energy balance required of the continuous short circuit (J).
BOUND_BALANCE = 1e-8
# The equation the unbalanced copy deletes: the x loop-closure constraint of (2.6).
DELETE = "  p.a1 * cos(q1) + p.a3 * cos(q1 + q3) - p.c - p.a2 * cos(q2) - p.a4 * cos(q2 + q4) = 0;\n"


class CheckError(Exception):
    """A check that failed; the message names the model, the quantity, the value and the bound."""


# --- the library as source -------------------------------------------------------------------


def _strip_within(text: str) -> str:
    return re.sub(r"^\s*within[^;]*;\s*", "", text, count=1)


def package_source(directory: Path) -> str:
    """The package in `directory` (package.mo, one file or sub-package per class, package.order)
    as one Modelica source text: the classes inserted, in package.order, before the package's
    own annotation. The `modelica` toolchain reads single sources only."""
    head = _strip_within((directory / "package.mo").read_text(encoding="utf-8"))
    order = (directory / "package.order").read_text(encoding="utf-8").split()
    parts = []
    for entry in order:
        sub = directory / entry
        if sub.is_dir():
            parts.append(package_source(sub))
        elif (directory / f"{entry}.mo").is_file():
            parts.append(_strip_within((directory / f"{entry}.mo").read_text(encoding="utf-8")))
        else:
            raise CheckError(f"{directory / 'package.order'} names {entry!r}, but neither {entry}.mo nor {entry}/ exists")
    listed = set(order)
    stray = sorted(p.stem for p in directory.glob("*.mo") if p.name != "package.mo" and p.stem not in listed)
    if stray:
        raise CheckError(f"{directory}: classes {stray} are not listed in package.order")
    match = re.search(r"\n\s*annotation\s*\(", head)
    if match is None:
        raise CheckError(f"{directory / 'package.mo'} has no annotation (Documentation) to insert the classes before")
    return head[: match.start()] + "\n" + "\n".join(parts) + head[match.start() :]


def experiment(directory: Path, model: str) -> tuple[float, float]:
    """StopTime and Tolerance of the experiment annotation of `model` (e.g. FiveBar.Examples.FreeFall)."""
    path = directory.parent.joinpath(*model.split(".")).with_suffix(".mo")
    text = path.read_text(encoding="utf-8")
    found = re.search(r"experiment\s*\(([^)]*)\)", text)
    if found is None:
        raise CheckError(f"{path}: no experiment annotation")
    fields = dict(re.findall(r"(\w+)\s*=\s*([-+0-9.eE]+)", found.group(1)))
    if "StopTime" not in fields or "Tolerance" not in fields:
        raise CheckError(f"{path}: experiment annotation lacks StopTime or Tolerance: {found.group(0)}")
    return float(fields["StopTime"]), float(fields["Tolerance"])


# --- the Rust side ------------------------------------------------------------------------------


@dataclass
class Trajectory:
    columns: dict[str, np.ndarray]
    wall_s: float
    notes: dict[str, float] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


def build_reference() -> None:
    """Builds the reference example (a no-op when it is up to date)."""
    done = subprocess.run(
        ["cargo", "build", "--release", "-q", "-p", "fivebar-core", "--example", "modelica_reference"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise CheckError(f"cargo build of the example modelica_reference failed:\n{done.stderr}")


def reference(
    scenario: str, stop_measure: float, t_end: float, formulation: str = "ggl", rtol: float = REFERENCE_RTOL
) -> Trajectory:
    """The Rust plant on `scenario` in 0.8 ms zero-order-hold steps (core/tests/plant_common)."""
    done = subprocess.run(
        [
            str(REFERENCE_BIN),
            "--scenario", scenario,
            "--formulation", formulation,
            "--rtol", repr(rtol),
            "--atol", repr(rtol * (REFERENCE_ATOL / REFERENCE_RTOL)),
            "--t-end", repr(t_end),
            "--stop-measure", repr(stop_measure),
        ],  # fmt: skip
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise CheckError(f"modelica_reference --scenario {scenario} --formulation {formulation} failed: {done.stderr.strip()}")
    wall = re.search(r"wall_time_s=(\S+)", done.stderr)
    if wall is None:
        raise CheckError(f"modelica_reference did not report its wall time: {done.stderr.strip()}")
    lines = done.stdout.strip().splitlines()
    names = lines[0].split(",")
    data = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return Trajectory({n: data[:, i] for i, n in enumerate(names)}, float(wall.group(1)))


def fmu_free_fall(times: np.ndarray) -> Trajectory | None:
    """The ParallelRobot FMU (GGL, rtol 1e-12) falling from Configuration 1, through FMPy."""
    if not FMU.is_file():
        return None
    from fmpy import simulate_fmu  # noqa: PLC0415 - only the report needs it

    start = time.perf_counter()
    result = simulate_fmu(
        str(FMU),
        start_values={"formulation": 1, "rtol": REFERENCE_RTOL, "atol": REFERENCE_ATOL},
        stop_time=float(times[-1]) + 0.5 * H,
        step_size=H,
        output_interval=H,
        output=["q1", "q2", "q3", "q4", "energy"],
    )
    wall = time.perf_counter() - start
    columns = {("t" if n == "time" else n): np.asarray(result[n], dtype=float) for n in result.dtype.names}
    return Trajectory(columns, wall)


class _Slave:
    """One co-simulation FMU through FMPy's FMU2Slave, its variables by name."""

    def __init__(self, path: Path, name: str) -> None:
        from fmpy import extract, read_model_description  # noqa: PLC0415
        from fmpy.fmi2 import FMU2Slave  # noqa: PLC0415

        md = read_model_description(str(path))
        self.vars = {v.name: v for v in md.modelVariables}
        self.slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(str(path)),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.slave.instantiate(loggingOn=False)

    def set(self, values: dict[str, float | bool]) -> None:
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Boolean":
                self.slave.setBoolean([v.valueReference], [bool(value)])
            elif v.type == "Integer":
                self.slave.setInteger([v.valueReference], [int(value)])
            else:
                self.slave.setReal([v.valueReference], [float(value)])

    def get(self, names: list[str]) -> list[float]:
        return self.slave.getReal([self.vars[n].valueReference for n in names])


def fmu_sine_voltages(motor_options: tuple[dict[str, float | bool], dict[str, float | bool]], t_end: float) -> Trajectory:
    """The ParallelRobot and DCMotors FMUs in a co-simulation loop at the 0.8 ms communication
    step with Va1 = 2 sin(pi t), Va2 = 2 cos(pi t): at t_k the motors get Va(t_k) and the link
    speeds, their torques go to the robot, then both step."""
    robot = _Slave(FMU, "robot")
    motors = _Slave(FMU.with_name("DCMotors.fmu"), "motors")
    robot.set({"formulation": 1, "rtol": REFERENCE_RTOL, "atol": REFERENCE_ATOL})
    motor_params: dict[str, float | bool] = {}
    for m, options in enumerate(motor_options, start=1):
        for name, value in options.items():
            motor_params[name if name in ("L", "w_c", "backlash", "output_step") else f"{name}{m}"] = value
    motors.set(motor_params)
    va = lambda t: (2.0 * np.sin(np.pi * t), 2.0 * np.cos(np.pi * t))  # noqa: E731
    for fmu in (robot, motors):
        fmu.slave.setupExperiment(startTime=0.0)
        fmu.slave.enterInitializationMode()
    robot.slave.exitInitializationMode()
    w = robot.get(["dq1", "dq2"])
    motors.set(dict(zip(["Va1", "Va2", "w1", "w2"], [*va(0.0), *w], strict=True)))
    motors.slave.exitInitializationMode()
    n = round(t_end / H)
    rows = [[0.0, *robot.get(["q1", "q2", "q3", "q4"])]]
    for k in range(n):
        t = k * H
        w = robot.get(["dq1", "dq2"])
        motors.set(dict(zip(["Va1", "Va2", "w1", "w2"], [*va(t), *w], strict=True)))
        robot.set(dict(zip(["tau1", "tau2"], motors.get(["tau1", "tau2"]), strict=True)))
        robot.slave.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        motors.slave.doStep(currentCommunicationPoint=t, communicationStepSize=H)
        rows.append([(k + 1) * H, *robot.get(["q1", "q2", "q3", "q4"])])
    for fmu in (robot, motors):
        fmu.slave.terminate()
        fmu.slave.freeInstance()
    data = np.array(rows)
    return Trajectory({n: data[:, i] for i, n in enumerate(["t", "q1", "q2", "q3", "q4"])}, 0.0)


# --- the Modelica side ------------------------------------------------------------------------


def modelica_run(
    source: str, model: str, times: np.ndarray, tolerance: float, extra: tuple[str, ...] = (), repeats: int = 1
) -> Trajectory:
    """Parse, flatten, causalize (index reduction), generate and compile Rust, integrate `model`
    with the `modelica` toolchain's Rust backend; outputs at `times`."""
    from modelica.lang import parse  # noqa: PLC0415
    from modelica.sim import causalize, flatten, rustsim  # noqa: PLC0415
    from modelica.sim.solve import SimulationError  # noqa: PLC0415

    t0 = time.perf_counter()
    system = causalize(flatten([parse(source)], model))
    t1 = time.perf_counter()
    library = rustsim.build(system)
    t2 = time.perf_counter()
    # rustsim.simulate regenerates the Rust source to find the compiled library by its hash; that
    # is translation, not integration, so the timed call is handed the library built above.
    real_build = rustsim.build
    rustsim.build = lambda _system, cache=None: library
    try:
        rustsim.build_kernel(system)
        integrate = []
        for _ in range(repeats):
            t3 = time.perf_counter()
            try:
                run = rustsim.simulate(system, stop=float(times[-1]), tolerance=tolerance, times=times)
            except SimulationError as error:
                raise CheckError(f"{model}: the Modelica run failed: {error}") from error
            integrate.append(time.perf_counter() - t3)
    finally:
        rustsim.build = real_build
    r = run.result
    names = ["q1", "q2", "q3", "q4", "x", "y", "energy", "singularity"]
    columns = {n: np.asarray(r[f"robot.{n}"], dtype=float) for n in names}
    columns["t"] = np.asarray(r.time, dtype=float)
    columns.update({n: np.asarray(r[n], dtype=float) for n in extra})
    notes = {
        "translate_s": t1 - t0,
        "generate_compile_s": t2 - t1,
        "integrate_s": min(integrate),
        "steps": float(run.steps),
        "events": float(run.events),
        "states": float(len(system.states)),
    }
    return Trajectory(columns, min(integrate), notes)


def rumoca_check() -> dict[str, str]:
    """rumoca flattens the library from its directory layout; every model must be balanced, and a
    copy with one constraint deleted must not be."""
    import tempfile  # noqa: PLC0415

    import rumoca  # noqa: PLC0415

    summary = {}
    session = rumoca.Session(roots=[str(LIBRARY.parent)])
    for model in ["FiveBar.ParallelRobot", *EXAMPLES]:
        s = session.load(str(LIBRARY / "package.mo"), model=model).structure()
        summary[model] = f"{s.n_equations} equations, {s.n_unknowns} unknowns, {s.n_states} states"
        if not (s.is_balanced and s.n_equations == s.n_unknowns):
            raise CheckError(f"rumoca: {model} is not balanced: {summary[model]}")
    robot = (LIBRARY / "ParallelRobot.mo").read_text(encoding="utf-8")
    if robot.count(DELETE) != 1:
        raise CheckError("the x loop-closure equation to delete is not in ParallelRobot.mo exactly once")
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "FiveBar"
        shutil.copytree(LIBRARY, copy)
        (copy / "ParallelRobot.mo").write_text(robot.replace(DELETE, ""), encoding="utf-8")
        try:
            s = rumoca.Session(roots=[tmp]).load(str(copy / "package.mo"), model="FiveBar.ParallelRobot").structure()
            verdict = f"{s.n_equations} equations, {s.n_unknowns} unknowns, balanced = {s.is_balanced}"
            rejected = not s.is_balanced
        except rumoca.CompileError as error:
            verdict = str(error).strip().splitlines()[-1]
            rejected = "unbalanced" in verdict
        if not rejected:
            raise CheckError(f"rumoca: the copy without the x loop-closure equation is accepted: {verdict}")
        summary["ParallelRobot without φ1 = 0"] = f"rejected: {verdict}"
    return summary


def motor_modifier(options: dict[str, float | bool]) -> str:
    return ", ".join(f"{k} = {str(v).lower() if isinstance(v, bool) else repr(v)}" for k, v in options.items())


# --- comparison ---------------------------------------------------------------------------------


def deviations(run: Trajectory, ref: Trajectory) -> dict[str, float]:
    if run["t"].shape != ref["t"].shape or np.max(np.abs(run["t"] - ref["t"])) > 1e-12:
        raise CheckError("the Modelica run was not sampled at the reference's instants")
    dq = max(float(np.max(np.abs(run[f"q{i}"] - ref[f"q{i}"]))) for i in range(1, 5))
    dxy = max(float(np.max(np.abs(run[n] - ref[n]))) for n in ("x", "y"))
    ds = float(np.max(np.abs(run["singularity"] - ref["singularity"])))
    drift = float(np.max(np.abs(run["energy"] - run["energy"][0])))
    denergy = float(np.max(np.abs(run["energy"] - ref["energy"])))
    return {"dq": dq, "dxy": dxy, "dsing": ds, "energy_drift": drift, "denergy": denergy}


def check_example(
    source: str, model: str, ref: Trajectory, tolerance: float, repeats: int = 1
) -> tuple[Trajectory, dict[str, float]]:
    run = modelica_run(source, model, ref["t"], tolerance, repeats=repeats)
    for name, values in run.columns.items():
        if not np.all(np.isfinite(values)):
            raise CheckError(f"{model}: the Modelica run reports non-finite values of {name}")
    return run, deviations(run, ref)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--report", type=Path, help="also write the measured numbers (JSON) to this file")
    args = parser.parse_args()
    os.environ.setdefault("PYMODELICA_CACHE", str(ROOT / "target" / "modelica-cache"))
    started = time.perf_counter()
    failures: list[str] = []
    report: dict[str, object] = {}

    print("[modelica] rumoca: flattening the library")
    for model, text in rumoca_check().items():
        print(f"  {model}: {text}")

    build_reference()
    source = package_source(LIBRARY)
    results = {}
    for model, (scenario, stop_measure) in EXAMPLES.items():
        stop_time, tolerance = experiment(LIBRARY, model)
        ref = reference(scenario, stop_measure, stop_time)
        run, d = check_example(source, model, ref, tolerance, repeats=REPEATS if args.report else 1)
        if args.report is not None:
            ref.wall_s = min(ref.wall_s, *(reference(scenario, stop_measure, stop_time).wall_s for _ in range(REPEATS - 1)))
        results[model] = (ref, run, d)
        t_end = float(ref["t"][-1])
        print(
            f"[modelica] {model} to t = {t_end:.4f} s ({len(ref['t'])} samples, tolerance {tolerance:g}): "
            f"max |Δq| = {d['dq']:.2e} rad, |Δ(x, y)| = {d['dxy']:.2e} m, |Δ sin| = {d['dsing']:.2e}, "
            f"|ΔE| = {d['denergy']:.2e} J; Modelica energy drift {d['energy_drift']:.2e} J; "
            f"translate {run.notes['translate_s']:.1f} s, generate+compile {run.notes['generate_compile_s']:.1f} s, "
            f"integrate {run.notes['integrate_s']:.3f} s ({int(run.notes['steps'])} steps, {int(run.notes['events'])} events) "
            f"vs Rust DAE {ref.wall_s:.3f} s"
        )
        if d["dq"] > BOUND_Q:
            failures.append(f"{model}: max |q_Modelica - q_Rust| = {d['dq']:.3e} rad > {BOUND_Q:g} rad")
        if d["dxy"] > BOUND_XY:
            failures.append(f"{model}: max |(x, y)_Modelica - (x, y)_Rust| = {d['dxy']:.3e} m > {BOUND_XY:g} m")
        if scenario == "free-fall" and d["energy_drift"] > BOUND_ENERGY:
            failures.append(f"{model}: free-fall energy drift {d['energy_drift']:.3e} J > {BOUND_ENERGY:g} J")
        moved = float(np.max(np.abs(ref["q1"] - ref["q1"][0])))
        if moved < 0.05:
            failures.append(f"{model}: the reference barely moves ({moved:.3e} rad); the comparison would prove nothing")

    # The same comparison on a deliberately wrong model must fail.
    if source.count(PERTURB_FROM) != 1:
        raise CheckError(f"the term to perturb ({PERTURB_FROM!r}) is not in the library exactly once")
    wrong = source.replace(PERTURB_FROM, PERTURB_TO)
    model = "FiveBar.Examples.FreeFall"
    full = results[model][0]
    # The first 0.3 s of the free fall: the perturbed dynamics leave the manifold's regular part
    # soon after (the tool's step size collapses at t = 0.42 s), and a comparison needs a run.
    keep = full["t"] <= PERTURBED_WINDOW + 1e-12
    ref = Trajectory({n: v[keep] for n, v in full.columns.items()}, full.wall_s)
    _, d_wrong = check_example(wrong, model, ref, experiment(LIBRARY, model)[1])
    caught = d_wrong["dq"] > BOUND_Q and d_wrong["dq"] > PERTURBED_MIN
    print(
        f"[modelica] perturbed copy (sign of θ5 sin(q3) q̇1² in row 3 of (2.4) flipped), {model} to "
        f"t = {PERTURBED_WINDOW} s: max |Δq| = {d_wrong['dq']:.2e} rad, energy drift "
        f"{d_wrong['energy_drift']:.2e} J -> {'rejected' if caught else 'NOT rejected'}"
    )
    if not caught:
        failures.append(f"the perturbed model passes the comparison (max |Δq| = {d_wrong['dq']:.3e} rad)")

    # The DCMotor options against the DCMotors FMU (co-simulated with the ParallelRobot FMU).
    model = "FiveBar.Examples.SineVoltages"
    if FMU.is_file() and FMU.with_name("DCMotors.fmu").is_file():
        stop_time, tolerance = experiment(LIBRARY, model)
        fmu = fmu_sine_voltages(MOTOR_OPTIONS, stop_time)
        wrapper = (
            "model SineVoltagesMotorOptions\n"
            f"  extends {model}(motor1({motor_modifier(MOTOR_OPTIONS[0])}), motor2({motor_modifier(MOTOR_OPTIONS[1])}));\n"
            "end SineVoltagesMotorOptions;\n"
        )
        run = modelica_run(source + wrapper, "SineVoltagesMotorOptions", fmu["t"], tolerance)
        d_opt = max(float(np.max(np.abs(run[f"q{i}"] - fmu[f"q{i}"]))) for i in range(1, 5))
        effect = max(float(np.max(np.abs(fmu[f"q{i}"] - results[model][0][f"q{i}"]))) for i in range(1, 5))
        print(
            f"[modelica] DCMotor options (L = 1 mH, friction, backlash dead zone) on {model}: Modelica vs "
            f"the ParallelRobot + DCMotors FMUs max |Δq| = {d_opt:.2e} rad (the options change q by {effect:.2e} rad)"
        )
        report["motor_options"] = {"dq": d_opt, "effect": effect}
        if d_opt > BOUND_Q:
            failures.append(f"DCMotor options: max |q_Modelica - q_FMU| = {d_opt:.3e} rad > {BOUND_Q:g} rad")
        if effect < 1e-3:
            failures.append(f"DCMotor options: they change the motion by only {effect:.3e} rad; the comparison would prove nothing")
    else:
        print(f"[modelica] {FMU.parent} lacks ParallelRobot.fmu or DCMotors.fmu (scripts/build-fmus): DCMotor options vs FMU skipped")

    # The continuous motors: energy balance.
    stop_time, tolerance = experiment(LIBRARY, "FiveBar.Examples.ShortCircuit")
    times = np.arange(round(stop_time / H) + 1) * H
    run = modelica_run(source + CONTINUOUS_ENERGY, "ContinuousShortCircuitEnergy", times, tolerance, ("balance", "loss"))
    drift = float(np.max(np.abs(run["balance"] - run["balance"][0])))
    print(
        f"[modelica] continuous motors (Ts = 0; motor 1 with L = 1 mH), short circuit to t = {stop_time:g} s: "
        f"energy + magnetic energy + losses constant to {drift:.2e} J (losses {run['loss'][-1]:.3f} J)"
    )
    report["continuous_balance"] = {"drift": drift, "loss": float(run["loss"][-1])}
    if drift > BOUND_BALANCE:
        failures.append(f"continuous short circuit: energy balance off by {drift:.3e} J > {BOUND_BALANCE:g} J")

    if args.report is not None:
        ff_ref, ff_run, ff_d = results["FiveBar.Examples.FreeFall"]
        ode = reference("free-fall", 0.2, experiment(LIBRARY, "FiveBar.Examples.FreeFall")[0], formulation="ode")
        report["modelica_vs_rust_ode_free_fall_dq"] = max(
            float(np.max(np.abs(ff_run[f"q{i}"] - ode[f"q{i}"]))) for i in range(1, 5)
        )
        fmu = fmu_free_fall(ff_ref["t"])
        rows = []
        for t in (0.1, 0.2, 0.3, 0.4):
            k = int(np.argmin(np.abs(ff_ref["t"] - t)))
            row = {"t": float(ff_ref["t"][k])}
            for label, tr in (("modelica", ff_run), ("rust_dae", ff_ref), ("rust_ode", ode), ("fmu", fmu)):
                if tr is None:
                    continue
                kk = int(np.argmin(np.abs(tr["t"] - t))) if label == "fmu" else k
                row[label] = [float(tr[f"q{i}"][kk]) for i in range(1, 5)]
            rows.append(row)
        report["free_fall_table"] = rows
        report["deviations"] = {m: d for m, (_, _, d) in results.items()}
        report["perturbed"] = d_wrong
        report["timing"] = {
            m: {"modelica": run.notes, "rust_dae_s": ref.wall_s, "t_end": float(ref["t"][-1])}
            for m, (ref, run, _) in results.items()
        }
        report["timing"]["rust_ode_free_fall_s"] = ode.wall_s
        # Our plants at the Modelica run's tolerance (1e-10) and at the FMU's default (1e-8).
        for rtol in (1e-10, 1e-8):
            for m, (scenario, stop_measure) in EXAMPLES.items():
                tr = reference(scenario, stop_measure, experiment(LIBRARY, m)[0], rtol=rtol)
                tr.wall_s = min(
                    tr.wall_s,
                    *(reference(scenario, stop_measure, experiment(LIBRARY, m)[0], rtol=rtol).wall_s for _ in range(REPEATS - 1)),
                )
                report["timing"][m][f"rust_dae_rtol_{rtol:g}_s"] = tr.wall_s
                report["timing"][m][f"rust_dae_rtol_{rtol:g}_dq"] = max(
                    float(np.max(np.abs(tr[f"q{i}"] - results[m][0][f"q{i}"]))) for i in range(1, 5)
                )
        if fmu is not None:
            report["timing"]["fmu_free_fall_s"] = fmu.wall_s
            dfmu = max(float(np.max(np.abs(fmu[f"q{i}"][: len(ff_ref["t"])] - ff_ref[f"q{i}"]))) for i in range(1, 5))
            report["fmu_vs_rust_dae_dq"] = dfmu
        args.report.write_text(json.dumps(report, indent=2), encoding="utf-8")
        print(f"[modelica] report written to {args.report}")

    elapsed = time.perf_counter() - started
    print(f"[modelica] check took {elapsed:.0f} s")
    if failures:
        for f in failures:
            print(f"[modelica] FAILED: {f}", file=sys.stderr)
        return 1
    print("[modelica] all checks passed")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except CheckError as error:
        print(f"[modelica] FAILED: {error}", file=sys.stderr)
        sys.exit(1)
