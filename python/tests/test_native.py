"""The native engine (fivebar.native, fivebar._native) against the FMU loop (fivebar.loop): the same
signals bit for bit, the same cases, batches equal to single runs whatever the thread count, the
FMUs' messages as the errors. Runs are short (0.4-1 s simulated): the loop's arithmetic is the same
at every step, and every phase (initialization, the controller's first samples, the motor's and
the plant's steps) is exercised from the first steps on."""

import numpy as np
import pytest

from conftest import require_fmus
from fivebar import cases as C
from fivebar import loop as L
from fivebar import native, twin
from fivebar.fmu import FMU, FMUError
from fivebar.runner import case_params, run_batch, run_case



@pytest.fixture(autouse=True)
def built():
    """A missing module fails the tests with the remedy (scripts/test builds it first)."""
    if not native.available():
        pytest.fail("fivebar._native is not built: run scripts/build-native (scripts/setup does)", pytrace=False)


ORDERS = ("gauss-seidel", "jacobi")


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal as IEEE bit patterns (also tells -0.0 from 0.0, as array_equal does not)."""
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(
        np.ascontiguousarray(a).view(np.uint64), np.ascontiguousarray(b).view(np.uint64))


def assert_same_run(a: L.Result, b: L.Result):
    assert a.columns == b.columns
    assert same_bits(a.t, b.t)
    assert same_bits(a.data, b.data)
    assert np.all(np.isfinite(b.data))


@pytest.fixture(scope="module")
def loops():
    require_fmus()
    return {law: (L.ClosedLoop(law), native.NativeLoop(law)) for law in C.LAWS}


# -- the models' tables are the modelDescriptions -------------------------------------------------

def test_the_engine_reads_the_variables_the_modelDescriptions_declare(loops):
    for law in C.LAWS:
        fl, nl = loops[law]
        for role in ("plant", "motor", "controller"):
            f, n = fl.by_role[role], nl.by_role[role]
            assert n.name == f.name
            assert n.vars == f.vars, f"{f.name}: the native table differs from modelDescription.xml"
            assert (n.outputs, n.inputs, n.parameters) == (f.outputs, f.inputs, f.parameters)
    w = native._module().wiring()
    assert w["interface"] == L.INTERFACE
    assert w["sensors"] == {k: [list(p) for p in v] for k, v in L.SENSORS.items()}
    assert native._module().H == L.H


# -- equality with the FMU loop -------------------------------------------------------------------

def configurations():
    """(id, law, case, order, duration): every law and formulation in the chapter-5 settings, the
    chapter-3/4 settings (no computation delay: the controller is direct feedthrough, where the
    two orders differ), the chapter-5 set point, the twin's parameters and more drive-train and
    timing parameters, each in both orders."""
    out = []
    for law in C.LAWS:
        for form in ("ggl", "index1", "ode"):
            c = C.case(f"ch5/{law}/{form}", law, "circle", 0.15, 0.2, 100, settings=C.TRACKING_EXP, formulation=form)
            out.append((c, 0.4))
        sp = [c for c in C.chapter5_setpoint() if c["controller"] == law][1]
        out.append((sp, 0.6))
        tw = twin.twin_case(f"twin/{law}", law=law)
        assert tw is not None, "docs/calibration.json has no twin"
        out.append((tw, 1.0))
        out.append((dict(tw, id=f"twin-ggl/{law}", formulation="ggl"), 0.4))
        drive = [f"plant.friction_viscous1=0.3", "plant.friction_viscous2=0.1", "plant.gear_damping=5",
                 "plant.backlash1=0.002", "controller.computation_delay=2", "controller.encoder_noise=1e-4",
                 "controller.noise_seed=7"]
        out.append((C.case(f"drive/{law}", law, "square", load=161, settings=dict(C.TRACKING_EXP, **C.MASTER_INDEPENDENT),
                           formulation="ode", param=drive), 0.5))
    ch4 = C.chapter4()
    out += [(c, 0.4) for c in ch4 if c["id"] in ("ch4/ABS/circle/case1", "ch4/APD/circle/case2", "ch4/ABS/line",
                                                   "ch4/APD/square")]
    out += [(c, 0.4) for c in C.chapter3() if c["id"] in ("ch3/ABS/case1", "ch3/APD/case3")]
    return [(f"{c['id']}/{o}", c, o, d) for c, d in out for o in ORDERS]


CONFIGS = configurations()


@pytest.mark.parametrize("cid,case,order,duration", CONFIGS, ids=[c[0] for c in CONFIGS])
def test_native_signals_are_the_fmu_loops_bit_for_bit(loops, cid, case, order, duration):
    fl, nl = loops[case["controller"]]
    p = case_params(fl, case)
    assert case_params(nl, case) == p      # the same parameters from the same options
    a = fl.run(p, duration=duration, order=order)
    b = nl.run(p, duration=duration, order=order)
    assert_same_run(a, b)
    assert b.meta["duration"] == a.meta["duration"] and b.meta["order"] == order


def test_locals_and_start_on_trajectory_are_the_fmu_loops(loops):
    fl, nl = loops["APD"]
    c = C.case("x", "APD", "line", settings=C.TRACKING_EXP, formulation="index1")
    p = case_params(fl, c)
    runs = {}
    for kw in ({}, {"record_locals": True}, {"start_on_trajectory": True}, {"start_on_reference": False},
               {"tolerance": 1e-7}):
        a = fl.run(p, duration=0.3, **kw)
        b = nl.run(p, duration=0.3, **kw)
        assert_same_run(a, b)
        runs[tuple(kw)] = b
    # the locals come after the outputs
    default, locals_ = runs[()].columns, runs[("record_locals",)].columns
    assert set(default) < set(locals_) and [c for c in locals_ if c in default] == default
    # on the trajectory: the robot starts with the reference's rate, at rest otherwise
    assert runs[("start_on_trajectory",)].col("plant.dq1")[0] != 0.0 == runs[()].col("plant.dq1")[0]


def test_run_case_is_the_same_with_either_engine(loops):
    sp = C.chapter5_setpoint()[3]
    cases = [dict(C.chapter5_grid()[7], duration=0.5),
             dict(sp, duration=0.5, settings=dict(sp["settings"], switch_time=0.25)),
             dict(twin.twin_case("t", law="BS"), duration=0.5)]
    for c in cases:
        a = run_case(c, keep=True)
        b = run_case(c, keep=True, engine="native")
        assert run_case(dict(c, engine="native"))["norms"] == b["norms"]
        assert_same_run(a["result"], b["result"])
        for k in ("norms", "steady", "final_phi_norm", "duration"):
            assert a.get(k) == b.get(k), k
        assert b["timing"]["steps"] == a["timing"]["steps"]
    # without keep, only the norms' columns are stored: the same norms
    lean = run_batch(cases, engine="native")
    for c, r in zip(cases, lean):
        assert "result" not in r and r["norms"] == run_case(c)["norms"]
    with pytest.raises(ValueError, match="engine must be one of"):
        run_case(cases[0], engine="fast")


def test_a_run_that_fails_fails_in_both_engines_at_the_same_step_with_the_same_message(loops):
    # the twin drives the reduced ODE into the singular configuration near the circle of radius
    # 0.2 m at f = 0.1 Hz (docs/calibration.json, "failures": 5-5/PD/0.2/0, before t = 5 s)
    fl, nl = loops["PD"]
    c = twin.twin_case("sing", law="PD", radius=0.2, frequency=0.1, load=0)
    assert c["formulation"] == "ode"
    p = case_params(fl, c)
    with pytest.raises(FMUError) as a:
        fl.run(p, duration=6.0)
    with pytest.raises(native.NativeError) as b:
        nl.run(p, duration=6.0)
    fmu_error, native_error = str(a.value), str(b.value)
    step = fmu_error.split(": ")[0]
    assert step.startswith("an FMI call failed at step ") and native_error.startswith(step + ": ")
    plant_message = native_error.split(": ", 1)[1]
    assert plant_message.startswith("[Discard] ParallelRobot: fmi2DoStep: reduced ODE stopped at t = ")
    assert plant_message in fmu_error


# -- batches --------------------------------------------------------------------------------------

def batch_runs():
    runs = []
    for i, law in enumerate(C.LAWS):
        for form in (1, 3):
            runs.append({"controller": law, "duration": 0.2 + 0.04 * i,
                         "params": {"plant": {"formulation": form, "load_mass": 0.05 * i},
                                    "controller": {"task": 2 + (i % 3), "circle_r": 0.1}}})
    runs.append(dict(runs[0], order="jacobi"))
    runs.append({"controller": "ABS", "duration": 0.2, "params": {"plant": {"load_mass": -1.0}}})  # fails
    return runs


@pytest.mark.parametrize("threads", [1, 2, 4])
def test_a_batch_gives_each_parameter_set_its_single_run_whatever_the_threads(threads):
    runs = batch_runs()
    single = []
    for r in runs:
        kw = dict(r)
        try:
            single.append(native.run(kw.pop("controller"), kw.pop("params"), **kw))
        except native.NativeError as e:
            single.append(e)
    batch = native.run_batch(runs, threads=threads, errors="return")
    assert len(batch) == len(runs)
    for s, b in zip(single, batch):
        if isinstance(s, Exception):
            assert isinstance(b, native.NativeError) and str(b) == str(s)
        else:
            assert_same_run(s, b)
    with pytest.raises(native.NativeError, match=f"run {len(runs) - 1}: .*load_mass"):
        native.run_batch(runs, threads=threads)


def test_cases_in_chunks_give_the_serial_results():
    grid = C.chapter5_grid()
    cases = [dict(c, duration=0.3) for c in (grid[0], grid[50], grid[100], grid[150], grid[190], grid[200])]
    serial, _ = native.run_cases(cases, serial=True, progress=False, threads=2)
    one_by_one = [run_case(c, engine="native") for c in cases]
    for a, b in zip(serial, one_by_one):
        assert a["id"] == b["id"] and a["norms"] == b["norms"]
    assert [c["id"] for c in sum(native.chunks_of(cases, 4, 2), [])] == [c["id"] for c in cases]
    assert [len(x) for x in native.chunks_of(cases, None, 2)] == [1] * 6


# -- errors ---------------------------------------------------------------------------------------

def fmu_message(fmu: FMU, name: str, value: float) -> str:
    """What the FMU binary itself logs when fmi2SetReal is given `value` for `name` (the Python
    range check of fivebar.fmu bypassed)."""
    from fmpy.fmi1 import FMICallException
    fmu.reset()
    with pytest.raises(FMICallException):
        fmu.set_reals([fmu.var(name).vr], [value])
    msg = fmu.last_messages(1)
    fmu.reset()
    return msg.split(": ", 2)[-1]


@pytest.mark.parametrize("role,name,value", [("plant", "load_mass", -0.5), ("controller", "circle_r", 12.5),
                                             ("motor", "Vmax", -1.0), ("plant", "gear_damping", float("nan"))])
def test_a_bad_parameter_raises_with_the_fmus_own_message(loops, role, name, value):
    fl, nl = loops["ABS"]
    expected = fmu_message(fl.by_role[role], name, value)
    assert name in expected
    with pytest.raises(native.NativeError) as e:
        nl.run({role: {name: value}}, duration=0.1)
    text = str(e.value)
    assert expected in text, text
    if value == value:  # a number: the value and the declared range are named
        v = nl.by_role[role].var(name)
        assert f"{value:g}" in text and "allowed range" in text
        assert ("[-inf" if v.min is None else f"[{v.min:g}") in text
    # a case with the bad value is a failed result (as with the FMU engine), never a NaN result
    out = run_case(C.case("bad", "ABS", "circle", 0.1, 0.2, param=[f"{role}.{name}={value}"], duration=0.1),
                   engine="native")
    assert expected in out["error"] and "norms" not in out


def test_an_integer_parameter_out_of_range_names_it():
    with pytest.raises(native.NativeError, match=r"formulation is above its max = 3 \(allowed range \[1, 3\]\)"):
        native.run("PD", {"plant": {"formulation": 7}}, duration=0.1)
    with pytest.raises(native.NativeError, match="formulation is an Integer, got 1.5"):
        native.run("PD", {"plant": {"formulation": 1.5}}, duration=0.1)


def test_an_unknown_name_lists_the_declared_parameters(loops):
    _, nl = loops["BS"]
    with pytest.raises(FMUError) as e:
        nl.run({"motor": {"no_such_thing": 1.0}}, duration=0.1)
    text = str(e.value)
    assert "DCMotors declares no variable 'no_such_thing'" in text
    assert all(p in text for p in nl.motor.parameters)
    # the engine's own lookup (a job built without the Python tables) says the same
    job = nl.job(duration=0.1)
    job["params"] = {"plant": {"no_such_thing": 1.0}}
    r = native._module().run(native._engine_job(job))
    assert r["error"].startswith("ParallelRobot declares no variable 'no_such_thing' (parameters: ")
    assert all(p in r["error"] for p in nl.plant.parameters)
    with pytest.raises(ValueError, match="unknown role"):
        nl.run({"robot": {}}, duration=0.1)


def test_native_chunks_on_dask_give_the_fmu_engines_results():
    from fivebar.dist import run_cases as fmu_run_cases
    grid = C.chapter5_grid()
    cases = [dict(c, duration=0.3) for c in (grid[0], grid[1], grid[5], grid[52], grid[60], grid[100], grid[201])]
    ref, _ = fmu_run_cases(cases, serial=True, progress=False)
    dist, info = native.run_cases(cases, workers=2, chunk=3, progress=False)
    assert info["workers"] == 2 and info["chunks"] == 3 and info["engine"] == "native"
    for a, b in zip(ref, dist):
        assert a["id"] == b["id"] and "error" not in b
        assert a["norms"] == b["norms"] and a["final_phi_norm"] == b["final_phi_norm"]
