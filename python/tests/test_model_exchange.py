"""Model Exchange of ParallelRobot and DCMotors (FMI 2.0 and 3.0) through fmpy, against the
co-simulation FMUs:

* fmpy's CVode integrating the plant through Model Exchange follows the co-simulation reduced ODE
  (formulation 3, ARKODE at rtol 1e-12) to <= 1e-8 rad over the physics scenarios (a)-(d) of
  core/tests/plant_common (short-circuited motors, sine voltages, random voltages, free fall):
  (d) through fmpy.simulate_fmu at rtol 1e-10, (a)-(c) in closed loop with the (5.2) torques held
  over 0.8 ms through fivebar.me.MePlant (fmpy's CVodeSolver, restarted at each jump, rtol 1e-13:
  see ZOH_RTOL; why not simulate_fmu's input tables for a zero-order hold: fivebar/me.py);
* in free fall from Configuration 1 the event indicator stops fmpy's integration within 1e-6 s of
  the time the co-simulation ODE refuses to pass (found by bisection on the step size);
* the directional derivatives (fmpy's getDirectionalDerivative) match central finite
  differences of the FMU's own derivatives and outputs to 1e-6 relative;
* fmpy validates both FMUs of both versions with both interfaces without a problem;
* with no start values (what a Modelica tool or a checker does) Model Exchange runs: the plant
  integrates the reduced ODE whatever `formulation` says and logs so, the motors with L = 0 give
  (5.2) of the present inputs with the currents held between events.
"""

from ctypes import c_double

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model
from fmpy.validation import validate_fmu

from conftest import require_fmus
from fivebar.fmu import FMU_DIR
from fivebar.me import MePlant

H = 0.8e-3
# (5.2) with the constants of section 5.1: tau = G Kt / R (Va - Ke G w)
G, KT, KE, R = 99.0, 0.02282, 0.02282, 0.640
CONFIG1 = (np.pi / 2, np.pi / 2)


def path(name, version):
    require_fmus([name])
    return str(FMU_DIR / f"{name}.fmu") if version == 2 else str(FMU_DIR / "fmi3" / f"{name}.fmu")


def torque(va, w):
    return G * KT / R * (np.asarray(va) - KE * G * np.asarray(w))


def voltages(scenario, n):
    """The armature voltages of the n steps of a scenario (None: the torque is zero)."""
    t = np.arange(n) * H
    if scenario == "a":
        return np.zeros((n, 2))
    if scenario == "b":
        return np.column_stack([2 * np.sin(np.pi * t), 2 * np.cos(np.pi * t)])
    if scenario == "c":
        return np.random.default_rng(0x5EED).uniform(-3.0, 3.0, (n, 2))
    return None


class CsPlant:
    """The co-simulation ParallelRobot (FMI 2.0) on the reduced ODE at tight tolerances."""

    def __init__(self, rtol=1e-12, atol=1e-14, params=None):
        p = path("ParallelRobot", 2)
        self.md = read_model_description(p)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=extract(p),
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="cs")
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.fmu.setInteger([self.vr["formulation"]], [3])
        self.fmu.setReal([self.vr["rtol"], self.vr["atol"]], [rtol, atol])
        for name, value in (params or {}).items():
            self.fmu.setReal([self.vr[name]], [value])
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def get(self, *names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def step(self, tau, h=H):
        """fmi2DoStep from self.t: its status (fmpy raises on fmi2Discard and above)."""
        self.fmu.setReal([self.vr["tau1"], self.vr["tau2"]], list(tau))
        try:
            self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
            return 0
        except FMICallException as e:
            return e.status

    def free(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def cs_run(scenario, duration, params=None):
    """The co-simulation run of a scenario: the torques held over each step and q1, q2 at the
    communication points."""
    n = int(round(duration / H))
    va = voltages(scenario, n)
    cs = CsPlant(params=params)
    taus, qs = [], [cs.get("q1", "q2")]
    for k in range(n):
        w = cs.get("dq1", "dq2")
        tau = np.zeros(2) if va is None else torque(va[k], w)
        assert cs.step(tau) == 0, f"({scenario}) co-simulation step {k} failed"
        cs.t += H
        taus.append(tau)
        qs.append(cs.get("q1", "q2"))
    cs.free()
    return np.array(taus), np.array(qs)


def me_simulate(version, duration, params=None, **kw):
    """fmpy.simulate_fmu of the plant through Model Exchange (CVode, rtol 1e-10), zero torques."""
    return simulate_fmu(path("ParallelRobot", version), fmi_type="ModelExchange", solver="CVode",
                        relative_tolerance=1e-10, stop_time=duration, output_interval=H,
                        start_values={"formulation": 3, **(params or {})},
                        output=["q1", "q2", "singularity_margin"], **kw)


def at_grid(res, n):
    """q1, q2 of an fmpy result at the communication points 0, H, ..., n H (the last sample of
    each time, i.e. after an event)."""
    out = np.full((n + 1, 2), np.nan)
    for row in res:
        k = int(round(row["time"] / H))
        if abs(row["time"] - k * H) < 1e-9 and k <= n:
            out[k] = (row["q1"], row["q2"])
    return out


# CVode (a multistep method) restarts at order 1 at every jump of the held torques, 1250 times a
# second, and its global error grows with the restarts: over 1 s of scenario (b) 1.1e-7 rad at
# rtol 1e-10, 1.8e-8 at 1e-11, 1.6e-9 at 1e-12; over 2 s of (a) 1.6e-8 at 1e-12 and 9e-10 at 1e-13,
# against the co-simulation ODE at rtol 1e-12, which itself agrees with rtol 1e-14 to 9e-16
# (docs/fmi.md). Without restarts (free fall, simulate_fmu) rtol 1e-10 agrees to 4.4e-9 rad.
ZOH_RTOL = 1e-13


def me_run(version, scenario, duration):
    """The scenario's closed loop (the torque of (5.2) from the rates at each communication point)
    with the Model Exchange plant under fmpy's CVode; (d) (zero torque, no input events) through
    fmpy.simulate_fmu itself."""
    n = int(round(duration / H))
    if scenario == "d":
        return at_grid(me_simulate(version, duration), n)
    va = voltages(scenario, n)
    p = MePlant(version=version, rtol=ZOH_RTOL)
    out = p.outputs()
    qs = [(out["q1"], out["q2"])]
    for k in range(n):
        out = p.step(torque(va[k], (out["dq1"], out["dq2"])), H)
        qs.append((out["q1"], out["q2"]))
    p.free()
    return np.array(qs)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("scenario,duration", [("a", 2.0), ("b", 1.0), ("c", 1.0), ("d", 0.4)])
def test_model_exchange_under_cvode_matches_the_co_simulation_reduced_ode(version, scenario, duration):
    _, q_cs = cs_run(scenario, duration)
    q_me = me_run(version, scenario, duration)
    assert not np.isnan(q_me).any(), "fmpy's result misses communication points"
    diff = np.abs(q_me - q_cs).max()
    moved = np.abs(q_cs - q_cs[0]).max()
    print(f"({scenario}) FMI {version}.0: max |q_ME - q_CS| = {diff:.2e} rad over {duration} s (moved {moved:.2f} rad)")
    assert moved > 0.05, "the robot barely moved: the comparison would prove nothing"
    assert diff <= 1e-8


# Joint friction (docs/model.md, (DT.1)) on all four joints, Stribeck term included, with a
# regularisation width the falling links cross.
FRICTION = {"friction_coulomb1": 0.05, "friction_coulomb2": 0.04, "friction_coulomb3": 0.02,
            "friction_coulomb4": 0.03, "friction_viscous1": 0.02, "friction_viscous2": 0.03,
            "friction_viscous3": 0.01, "friction_viscous4": 0.01, "friction_stribeck1": 0.03,
            "friction_stribeck2": 0.02, "friction_velocity_scale": 0.05}


@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_with_joint_friction_matches_the_co_simulation_reduced_ode(version):
    """Free fall (d) with joint friction: the Model Exchange plant carries the friction of the
    co-simulation ODE (the same equations), and the friction changes the motion."""
    duration = 0.4
    n = int(round(duration / H))
    _, q_cs = cs_run("d", duration, FRICTION)
    _, q_free = cs_run("d", duration)
    q_me = at_grid(me_simulate(version, duration, FRICTION), n)
    assert not np.isnan(q_me).any(), "fmpy's result misses communication points"
    diff = np.abs(q_me - q_cs).max()
    effect = np.abs(q_cs - q_free).max()
    print(f"friction, FMI {version}.0: max |q_ME - q_CS| = {diff:.2e} rad; friction moves q by {effect:.2e} rad")
    assert effect > 1e-3, "friction barely changed the motion: the comparison would prove nothing"
    assert diff <= 1e-8


def cs_refusal_time():
    """The time at which the co-simulation reduced ODE refuses to go on in free fall: steps of H
    until one is discarded, then bisection on the step from the last good communication point
    (restored from an FMU state), to 1e-12 s."""
    cs = CsPlant()
    while True:
        s = cs.fmu.getFMUstate()
        st = cs.step((0.0, 0.0))
        if st != 0:
            break
        cs.fmu.freeFMUstate(s)
        cs.t += H
        assert cs.t < 2.0, "free fall never reached the singular set"
    lo, hi = 0.0, H
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        cs.fmu.setFMUstate(s)
        if cs.step((0.0, 0.0), mid) == 0:
            lo = mid
        else:
            hi = mid
    t = cs.t + 0.5 * (lo + hi)
    cs.fmu.freeFMUstate(s)
    cs.free()
    return t


@pytest.mark.parametrize("version", [2, 3])
def test_free_fall_event_stops_where_the_co_simulation_ode_refuses(version):
    t_cs = cs_refusal_time()
    messages = []
    # The FMU's message is read through FMI 3.0's logMessage callback only: for FMI 2.0 fmpy's
    # native logger proxy keeps the ctypes thunk of simulate_fmu's logger in a global after the
    # run, and the next FMI 2.0 FMU of the process calls the freed thunk (measured: SIGILL in
    # fmpy/logging's logMessage). tests/tests/fmu_me.rs checks the message of both versions.
    kw = {"logger": lambda env, status, category, m: messages.append(m.decode())} if version == 3 else {}
    # fmpy's debug_logging is fmi3InstantiateModelExchange's loggingOn: with it off the FMU logs
    # nothing (FMI 3.0 section 2.3.1).
    res = me_simulate(version, 2.0, debug_logging=version == 3, **kw)
    t_me = res["time"][-1]
    print(f"FMI {version}.0: Model Exchange stops at t = {t_me:.9f} s, the co-simulation ODE refuses at {t_cs:.9f} s")
    assert abs(t_me - t_cs) <= 1e-6
    assert abs(res["singularity_margin"][-1]) < 1e-6
    if version == 3:
        text = " ".join(messages)
        assert "terminateSimulation = true" in text and "Only the DAE formulations" in text, text


def me_instance(name, version):
    p = path(name, version)
    md = read_model_description(p)
    cls = FMU2Model if version == 2 else FMU3Model
    fmu = cls(guid=md.guid, unzipDirectory=extract(p), modelIdentifier=md.modelExchange.modelIdentifier, instanceName="jac")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    if version == 2:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
    else:
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
    return fmu, md, vr


def set_enum(fmu, version, vr, value):
    if version == 2:
        fmu.setInteger([vr], [value])
    else:
        fmu.setInt64([vr], [value])


def to_ct(fmu, version):
    fmu.exitInitializationMode()
    if version == 2:
        fmu.newDiscreteStates()
    else:
        fmu.updateDiscreteStates()
    fmu.enterContinuousTimeMode()


def check_jacobian(fmu, version, md, vr, unknowns, knowns, x0, inputs):
    """J by getDirectionalDerivative against central differences of getDerivatives/getReal."""
    nx = md.numberOfContinuousStates
    get_dx = fmu.getContinuousStateDerivatives if version == 3 else fmu.getDerivatives
    states = [d.variable.derivative.name for d in md.derivatives]
    ders = [d.variable.name for d in md.derivatives]

    def evaluate(x, u):
        fmu.setContinuousStates((c_double * nx)(*x), nx)
        (fmu.setReal if version == 2 else fmu.setFloat64)([vr[k] for k in inputs], list(u))
        buf = (c_double * nx)()
        get_dx(buf, nx)
        dx = np.array(list(buf))
        vals = {d: dx[i] for i, d in enumerate(ders)}
        others = [n for n in unknowns if n not in vals]
        if others:
            got = fmu.getReal([vr[n] for n in others]) if version == 2 else fmu.getFloat64([vr[n] for n in others])
            vals.update(dict(zip(others, got)))
        return np.array([vals[n] for n in unknowns])

    u0 = np.array([inputs[k] for k in inputs])
    evaluate(x0, u0)
    for j, known in enumerate(knowns):
        seed = [1.0]
        col = np.array(fmu.getDirectionalDerivative([vr[n] for n in unknowns], [vr[known]], seed))
        x, u = np.array(x0, float), u0.copy()
        if known in states:
            base, idx = x, states.index(known)
        else:
            base, idx = u, list(inputs).index(known)
        h = 1e-6 * max(1.0, abs(base[idx]))
        base[idx] += h
        plus = evaluate(x, u)
        base[idx] -= 2 * h
        minus = evaluate(x, u)
        fd = (plus - minus) / (2 * h)
        evaluate(x0, u0)
        scale = max(np.abs(fd).max(), 1e-300)
        err = np.abs(col - fd).max() / scale
        print(f"d/d{known}: max relative difference {err:.1e} (scale {scale:.3g})")
        assert err <= 1e-6, (known, dict(zip(unknowns, col)), dict(zip(unknowns, fd)))
        assert np.abs(col).max() > 0, f"the column of {known} is zero: nothing was compared"


@pytest.mark.parametrize("version", [2, 3])
def test_plant_directional_derivatives_match_central_differences(version):
    fmu, md, vr = me_instance("ParallelRobot", version)
    set_enum(fmu, version, vr["formulation"], 3)
    to_ct(fmu, version)
    unknowns = ["der(q1)", "der(q2)", "der(dq1)", "der(dq2)", "q3", "q4", "dq3", "dq4", "x", "y", "energy",
                "singularity", "singularity_margin"]
    knowns = ["q1", "q2", "dq1", "dq2", "tau1", "tau2"]
    # away from the rest state: every partial is exercised
    x0 = [1.7, 1.45, 0.6, -0.9]
    check_jacobian(fmu, version, md, vr, unknowns, knowns, x0, {"tau1": 0.7, "tau2": -0.4})
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_motor_directional_derivatives_match_central_differences(version):
    fmu, md, vr = me_instance("DCMotors", version)
    (fmu.setReal if version == 2 else fmu.setFloat64)([vr["L"], vr["b1"], vr["Fc2"], vr["w_c"]], [2e-3, 0.05, 0.2, 0.5])
    to_ct(fmu, version)
    unknowns = ["der(i1)", "der(i2)", "tau1", "tau2", "i1", "i2"]
    knowns = ["i1", "i2", "Va1", "Va2", "w1", "w2"]
    check_jacobian(fmu, version, md, vr, unknowns, knowns, [1.5, -2.0],
                   {"Va1": 4.0, "Va2": -3.0, "w1": 0.3, "w2": -0.2})
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", ["ParallelRobot", "DCMotors"])
def test_fmpy_validates_both_interfaces(name, version):
    p = path(name, version)
    assert validate_fmu(p) == []
    md = read_model_description(p)
    assert md.coSimulation is not None and md.modelExchange is not None
    if version == 2:
        assert md.modelExchange.providesDirectionalDerivative
    else:
        # fmpy reads FMI 3.0's attribute under its FMI 2.0 name: check the element itself
        import zipfile
        xml = zipfile.ZipFile(p).read("modelDescription.xml").decode()
        me = xml[xml.index("<ModelExchange"):]
        assert 'providesDirectionalDerivatives="true"' in me[:me.index(">")], me[:400]
    want = {"ParallelRobot": (["q1", "q2", "dq1", "dq2"], 1), "DCMotors": (["i1", "i2"], 0)}[name]
    assert [d.variable.derivative.name for d in md.derivatives] == want[0]
    assert md.numberOfContinuousStates == len(want[0]) and md.numberOfEventIndicators == want[1]


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("name", ["ParallelRobot", "DCMotors"])
def test_simulate_fmu_model_exchange_runs_with_no_start_values(name, version):
    """What a Modelica tool or a checker does: import as Model Exchange and run, changing nothing."""
    res = simulate_fmu(path(name, version), fmi_type="ModelExchange", stop_time=1.0)
    if name == "ParallelRobot":
        # free fall from Configuration 1 until the reduced ODE reaches the singular set (0.4394 s)
        assert 0.43 < res["time"][-1] < 0.45 and res["q1"][-1] > 2.0, res[-1]
    else:
        # no inputs: Va = w = 0, the (5.2) current and torque are 0 throughout
        assert res["time"][-1] == 1.0 and not np.any(res["tau1"]) and not np.any(res["i1"])


@pytest.mark.parametrize("version", [2, 3])
def test_model_exchange_with_the_default_formulation_follows_the_co_simulation_reduced_ode(version):
    """formulation keeps its default 1 (the co-simulation GGL DAE); Model Exchange integrates the
    reduced ODE all the same and follows the co-simulation reduced ODE to <= 1e-8 rad."""
    duration = 0.4
    n = int(round(duration / H))
    _, q_cs = cs_run("d", duration)
    res = simulate_fmu(path("ParallelRobot", version), fmi_type="ModelExchange", solver="CVode",
                       relative_tolerance=1e-10, stop_time=duration, output_interval=H, output=["q1", "q2"])
    q_me = at_grid(res, n)
    assert not np.isnan(q_me).any()
    diff = np.abs(q_me - q_cs).max()
    print(f"FMI {version}.0, formulation 1 (default): max |q_ME - q_CS| = {diff:.2e} rad over {duration} s")
    assert np.abs(q_cs - q_cs[0]).max() > 0.05 and diff <= 1e-8


# The FMI 2.0 logger of the hand-driven instances: the process's one callbacks struct of
# fivebar.fmu (its messages in fivebar.fmu._LOG). fmpy's native proxy (fmpy.logging) formats the
# message's varargs and calls the thunk of the last struct it wrapped, for every FMI 2.0 instance
# of the process; a second struct would take the messages of every other instance (and, freed,
# crash them), so the tests use the shared one.
_MESSAGES: list[str] = []


def _log2(env, name, status, category, message):
    _MESSAGES.append(message.decode() if isinstance(message, bytes) else str(message))


def callbacks2():
    from fivebar.fmu import _shared_callbacks
    return _shared_callbacks()


def messages():
    """The messages since the last clear_messages(): FMI 3.0 ones in _MESSAGES, FMI 2.0 ones in
    fivebar.fmu's log."""
    from fivebar.fmu import _LOG
    return " ".join(_MESSAGES) + " " + " ".join(_LOG)


def clear_messages():
    from fivebar.fmu import _LOG
    _MESSAGES.clear()
    _LOG.clear()


def me_logged(name, version):
    """A Model Exchange instance with debug logging on and its messages in _MESSAGES, in
    initialization mode with no start value set."""
    p = path(name, version)
    md = read_model_description(p)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cls = FMU2Model if version == 2 else FMU3Model
    fmu = cls(guid=md.guid, unzipDirectory=extract(p), modelIdentifier=md.modelExchange.modelIdentifier,
              instanceName=f"defaults{version}")
    if version == 2:
        fmu.instantiate(callbacks=callbacks2(), loggingOn=True)
        fmu.setupExperiment(startTime=0.0)
    else:
        fmu.instantiate(loggingOn=True, logMessage=lambda env, status, cat, m: _log2(env, None, status, cat, m))
    fmu.setDebugLogging(True, [])
    if version == 2:
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0)
    return fmu, md, vr


def event_iteration(fmu, version):
    """(terminateSimulation, valuesOfContinuousStatesChanged) of one NewDiscreteStates call."""
    if version == 2:
        r = fmu.newDiscreteStates()
        return bool(r[1]), bool(r[3])
    r = fmu.updateDiscreteStates()
    return bool(r[1]), bool(r[3])


def vector(fmu, f, n, x=None):
    buf = (c_double * n)(*(x or []))
    f(buf, n)
    return list(buf)


@pytest.mark.parametrize("version", [2, 3])
def test_hand_driven_plant_with_defaults_logs_its_formulation_and_gives_the_co_simulation_ode(version):
    """The plant with no start value set, driven by hand: the initialization logs that Model
    Exchange integrates the reduced ODE and that formulation = 1 is the co-simulation integrator;
    the derivatives at states and torques reached by the co-simulation reduced ODE equal that
    FMU's own der(q), der(dq) there; the event indicator is |singularity| - threshold and is
    positive along the way."""
    # the co-simulation reduced ODE over 0.2 s of sine voltages; after a step it reports as
    # der(q), der(dq) the derivative f(x, tau) at the state x the step started from and the torque
    # tau held over it (core/src/plant/ode.rs, OdePlant::step)
    cs = CsPlant()
    va = voltages("b", 250)
    for k in range(250):
        x_cs = cs.get("q1", "q2", "dq1", "dq2")
        sing_cs = cs.get("singularity")[0]
        tau = torque(va[k], x_cs[2:])
        assert cs.step(tau) == 0
        cs.t += H
    ders = ["der(q1)", "der(q2)", "der(dq1)", "der(dq2)"]
    dx_cs = cs.get(*ders)
    cs.free()

    clear_messages()
    fmu, md, vr = me_logged("ParallelRobot", version)
    fmu.exitInitializationMode()
    text = messages()
    assert "Model Exchange integrates the reduced ODE (2.8)-(2.10)" in text, text
    assert "formulation = 1 (GGL stabilised index-2 DAE) chooses the co-simulation integrator" in text, text
    assert event_iteration(fmu, version) == (False, False)
    fmu.enterContinuousTimeMode()
    set_real = fmu.setReal if version == 2 else fmu.setFloat64
    get_real = fmu.getReal if version == 2 else fmu.getFloat64
    get_dx = fmu.getDerivatives if version == 2 else fmu.getContinuousStateDerivatives
    set_real([vr["tau1"], vr["tau2"]], list(tau))
    fmu.setTime(0.2)
    fmu.setContinuousStates((c_double * 4)(*x_cs), 4)
    dx = vector(fmu, get_dx, 4)
    # der(q) = dq of the state; der(dq) the reduced ODE's acceleration, which the co-simulation
    # FMU reports for the start of its last step (its der(q) are the rates at the step's end)
    assert dx[:2] == list(x_cs[2:])
    rel = max(abs(a - b) / max(abs(b), 1e-300) for a, b in zip(dx[2:], dx_cs[2:]))
    print(f"FMI {version}.0: der(dq) against the co-simulation ODE's: max relative difference {rel:.1e}")
    assert rel <= 1e-12, (dx, dx_cs)
    z = vector(fmu, fmu.getEventIndicators, 1)
    thr = get_real([vr["singularity_threshold"]])[0]
    assert z[0] == pytest.approx(abs(sing_cs) - thr, rel=1e-12, abs=1e-14) and z[0] > 0
    assert get_real([vr["singularity_margin"]])[0] == z[0]
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_hand_driven_motors_with_defaults_give_5_2_and_refresh_the_currents_at_events(version):
    """DCMotors with no start value set (L = 0): tau is (5.2) of the present inputs at every
    instant, bit for bit the co-simulation default's torque; der(i) = 0; the states i become the
    (5.2) current of the inputs at each event and report it (valuesOfContinuousStatesChanged)."""
    clear_messages()
    fmu, md, vr = me_logged("DCMotors", version)
    fmu.exitInitializationMode()
    assert "L = 0 H (the algebraic motor (5.2))" in messages(), messages()
    assert event_iteration(fmu, version) == (False, False)
    fmu.enterContinuousTimeMode()
    set_real = fmu.setReal if version == 2 else fmu.setFloat64
    get_real = fmu.getReal if version == 2 else fmu.getFloat64
    get_dx = fmu.getDerivatives if version == 2 else fmu.getContinuousStateDerivatives
    assert md.numberOfEventIndicators == 0
    # the co-simulation DCMotors with its defaults, for the same inputs
    p = path("DCMotors", version)
    cs_cls = FMU2Slave if version == 2 else __import__("fmpy.fmi3", fromlist=["FMU3Slave"]).FMU3Slave
    cs = cs_cls(guid=md.guid, unzipDirectory=extract(p), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="cs_motors")
    cs.instantiate()
    if version == 2:
        cs.setupExperiment(startTime=0.0)
        cs.enterInitializationMode()
    else:
        cs.enterInitializationMode(startTime=0.0)
    cs.exitInitializationMode()
    cs_set = cs.setReal if version == 2 else cs.setFloat64
    cs_get = cs.getReal if version == 2 else cs.getFloat64
    names = ["Va1", "Va2", "w1", "w2"]
    for t, u in ((0.1, [4.0, -2.5, 0.8, -0.3]), (0.2, [-16.0, 7.0, -1.2, 2.0])):
        fmu.setTime(t)
        set_real([vr[n] for n in names], u)
        tau = get_real([vr["tau1"], vr["tau2"]])
        want = torque(np.minimum(np.maximum(u[:2], -15.0), 15.0), u[2:])
        assert np.allclose(tau, want, rtol=1e-12, atol=0), (tau, want)
        cs_set([vr[n] for n in names], u)
        assert tau == cs_get([vr["tau1"], vr["tau2"]]), "the torque differs from the co-simulation default's"
        assert vector(fmu, get_dx, 2) == [0.0, 0.0]
        fmu.enterEventMode()
        assert event_iteration(fmu, version) == (False, True)
        i = vector(fmu, fmu.getContinuousStates, 2)
        assert np.allclose(i, want / (G * KT), rtol=1e-12, atol=0) and i == get_real([vr["i1"], vr["i2"]])
        fmu.enterContinuousTimeMode()
    cs.terminate()
    cs.freeInstance()
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_simulate_fmu_motors_with_defaults_follow_input_steps_with_5_2(version):
    """fmpy's own Model Exchange loop with an input table and no start values: at every output
    point tau is (5.2) of the input there, and after each input event the current state is the
    (5.2) current (fmpy enters event mode at input events)."""
    sig = np.array([(0.0, 0.0, 0.0), (0.01, 0.0, 0.0), (0.01, 3.0, 0.5), (0.02, 3.0, 0.5), (0.02, -2.0, -1.0),
                    (0.03, -2.0, -1.0)], dtype=[("time", np.float64), ("Va1", np.float64), ("w1", np.float64)])
    res = simulate_fmu(path("DCMotors", version), fmi_type="ModelExchange", stop_time=0.03, output_interval=1e-3,
                       input=sig, output=["tau1", "i1"])
    # fmpy records an event time twice, before and after the event: the last row of a time is
    # the value after it
    last = {}
    for row in res:
        last[round(row["time"], 12)] = row
    assert len(last) == 31 and {0.01, 0.02} <= set(last)
    for t, row in last.items():
        va, w = (0.0, 0.0) if t < 0.01 else (3.0, 0.5) if t < 0.02 else (-2.0, -1.0)
        assert row["tau1"] == pytest.approx(torque(va, w), rel=1e-12, abs=1e-12), row
        assert row["i1"] == pytest.approx(torque(va, w) / (G * KT), rel=1e-12, abs=1e-12), row


def test_motors_with_inductance_integrate_the_armature_circuit():
    """With L > 0 the currents are integrated: a 3 V step at t0 = 0.01 s at rest relaxes as
    i(t) = i_inf (1 - exp(-R (t - t0) / L)), i_inf = 3 V / R, the solution of L di/dt = Va - R i."""
    for version in (2, 3):
        L, t0 = 1e-3, 0.01
        sig = np.array([(0.0, 0.0), (t0, 0.0), (t0, 3.0), (0.03, 3.0)], dtype=[("time", np.float64), ("Va1", np.float64)])
        res = simulate_fmu(path("DCMotors", version), fmi_type="ModelExchange", stop_time=0.03, relative_tolerance=1e-10,
                           output_interval=1e-4, start_values={"L": L}, input=sig, output=["i1", "tau1"])
        i_inf = 3.0 / R
        after = res["time"] > t0 + 1e-9
        exact = i_inf * (1.0 - np.exp(-R * (res["time"][after] - t0) / L))
        assert np.abs(res["i1"][after] - exact).max() < 1e-6 * i_inf
        assert np.abs(res["tau1"][after] - G * KT * res["i1"][after]).max() < 1e-9
        assert res["i1"][after][-1] > 0.999 * i_inf


def detected_dependencies(fmu, version, md, vr, unknowns, x0, inputs):
    """For each unknown, the knowns (states, inputs) whose central difference moves it.

    An unknown moves when |f(k + h) - f(k - h)| exceeds 1e-9 of its magnitude (at least 1e-12):
    far above the rounding of a function the known does not enter."""
    nx = md.numberOfContinuousStates
    get_dx = fmu.getContinuousStateDerivatives if version == 3 else fmu.getDerivatives
    set_real = fmu.setReal if version == 2 else fmu.setFloat64
    get_real = fmu.getReal if version == 2 else fmu.getFloat64
    states = [d.variable.derivative.name for d in md.derivatives]
    ders = [d.variable.name for d in md.derivatives]

    def evaluate(x, u):
        fmu.setContinuousStates((c_double * nx)(*x), nx)
        set_real([vr[k] for k in u], list(u.values()))
        buf = (c_double * nx)()
        get_dx(buf, nx)
        vals = dict(zip(ders, list(buf)))
        others = [n for n in unknowns if n not in vals]
        vals.update(dict(zip(others, get_real([vr[n] for n in others]))))
        return np.array([vals[n] for n in unknowns])

    base = evaluate(x0, inputs)
    found = {n: set() for n in unknowns}
    for known in states + list(inputs):
        moved = []
        for sign in (1.0, -1.0):
            x, u = list(x0), dict(inputs)
            if known in states:
                i = states.index(known)
                x[i] += sign * 1e-6 * max(1.0, abs(x[i]))
            else:
                u[known] += sign * 1e-6 * max(1.0, abs(u[known]))
            moved.append(evaluate(x, u))
        diff = np.abs(moved[0] - moved[1])
        for n, d, b in zip(unknowns, diff, base):
            if d > max(1e-9 * abs(b), 1e-12):
                found[n].add(known)
    evaluate(x0, inputs)
    return found


def declared_dependencies(md):
    """The states and inputs each output and state derivative lists (FMI 3.0 lists parameters as
    well: test_fmi3_dependencies_list_every_parameter_that_moves_an_output_or_derivative)."""
    out = {}
    for u in list(md.outputs) + list(md.derivatives):
        assert u.dependencies is not None, f"{u.variable.name} declares no dependencies"
        out[u.variable.name] = {d.name for d in u.dependencies if d.causality != "parameter"}
    return out


@pytest.mark.parametrize("version", [2, 3])
def test_model_structure_lists_the_states_and_inputs_the_outputs_depend_on(version):
    """The Outputs and Derivatives dependencies of ModelStructure name every known that moves the
    unknown under Model Exchange. The knowns of Model Exchange include the continuous states (FMI
    2.0 section 2.2.8, FMI 3.0 section 2.4.8), and a known that is not listed has an identically
    zero partial derivative: an output that is a function of the states must list them. For the
    plant the lists are exact (phi_norm, the loop-closure residual of sigma(q1, q2), is zero up
    to rounding at every state and moves with nothing); for the motors they are the union over
    the interfaces (tau, i depend on Va directly in co-simulation and for L = 0, on the state i
    in Model Exchange)."""
    fmu, md, vr = me_instance("ParallelRobot", version)
    set_enum(fmu, version, vr["formulation"], 3)
    to_ct(fmu, version)
    declared = declared_dependencies(md)
    found = detected_dependencies(fmu, version, md, vr, list(declared), [1.7, 1.45, 0.6, -0.9],
                                  {"tau1": 0.7, "tau2": -0.4})
    fmu.terminate()
    fmu.freeInstance()
    for n in declared:
        assert found[n] <= declared[n], (n, found[n], declared[n])
        if n != "phi_norm":
            assert found[n] == declared[n], (n, found[n], declared[n])
    assert declared["q3"] == {"q1", "q2"} and declared["energy"] == {"q1", "q2", "dq1", "dq2"}

    fmu, md, vr = me_instance("DCMotors", version)
    (fmu.setReal if version == 2 else fmu.setFloat64)([vr["L"], vr["b1"], vr["Fc2"], vr["w_c"]], [2e-3, 0.05, 0.2, 0.5])
    to_ct(fmu, version)
    declared = declared_dependencies(md)
    found = detected_dependencies(fmu, version, md, vr, list(declared), [1.5, -2.0],
                                  {"Va1": 4.0, "Va2": -3.0, "w1": 0.3, "w2": -0.2})
    fmu.terminate()
    fmu.freeInstance()
    for n in declared:
        assert found[n] <= declared[n], (n, found[n], declared[n])
    for i in (1, 2):
        assert found[f"tau{i}"] == {f"i{i}", f"w{i}"} and found[f"i{i}"] == {f"i{i}"}
        assert declared[f"tau{i}"] == declared[f"i{i}"] == {f"i{i}", f"Va{i}", f"w{i}"}


def me3_values(name, params, x, inputs, unknowns):
    """The unknowns (state derivatives by name, then outputs) of a fresh FMI 3.0 Model Exchange
    instance with the Float64 parameters `params` set, at states x and inputs."""
    p = path(name, 3)
    md = read_model_description(p)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU3Model(guid=md.guid, unzipDirectory=extract(p), modelIdentifier=md.modelExchange.modelIdentifier,
                    instanceName="param_deps")
    fmu.instantiate()
    fmu.enterInitializationMode(startTime=0.0)
    if params:
        fmu.setFloat64([vr[k] for k in params], list(params.values()))
    to_ct(fmu, 3)
    nx = md.numberOfContinuousStates
    fmu.setContinuousStates((c_double * nx)(*x), nx)
    fmu.setFloat64([vr[k] for k in inputs], list(inputs.values()))
    ders = [d.variable.name for d in md.derivatives]
    dx = dict(zip(ders, vector(fmu, fmu.getContinuousStateDerivatives, nx)))
    others = [n for n in unknowns if n not in dx]
    dx.update(zip(others, fmu.getFloat64([vr[n] for n in others])))
    fmu.terminate()
    fmu.freeInstance()
    return np.array([dx[n] for n in unknowns])


@pytest.mark.parametrize("name", ["ParallelRobot", "DCMotors"])
def test_fmi3_dependencies_list_every_parameter_that_moves_an_output_or_derivative(name):
    """FMI 3.0 counts the parameters among the knowns of Output and ContinuousStateDerivative
    (section 2.4.8: a known that is not listed has an identically zero partial derivative). Each
    Float64 parameter is moved by 1e-6 (relative) in a fresh instance: every output and state
    derivative it moves lists it. (Enumeration and Boolean parameters, formulation, output_mode,
    backlash, are not moved, nor the plant's gear play backlash1, backlash2, which Model Exchange
    refuses.)"""
    md = read_model_description(path(name, 3))
    by_vr = {v.valueReference: v.name for v in md.modelVariables}
    declared = {u.variable.name: {by_vr[d.valueReference] for d in u.dependencies}
                for u in list(md.outputs) + list(md.derivatives)}
    unknowns = list(declared)
    if name == "ParallelRobot":
        base = dict(FRICTION)
        x, inputs = [1.7, 1.45, 0.6, -0.9], {"tau1": 0.7, "tau2": -0.4}
    else:
        base = {"L": 2e-3, "b1": 0.05, "b2": 0.04, "Fc1": 0.2, "Fc2": 0.1, "w_c": 0.5}
        x, inputs = [1.5, -2.0], {"Va1": 4.0, "Va2": -3.0, "w1": 0.3, "w2": -0.2}
    params = [v for v in md.modelVariables if v.causality == "parameter" and v.type in ("Real", "Float64")]
    start = {v.name: float(v.start) for v in params}
    start.update(base)
    y0 = me3_values(name, base, x, inputs, unknowns)
    found = {n: set() for n in unknowns}
    for v in params:
        if v.name in ("backlash1", "backlash2"):
            continue  # gear play is co-simulation only: Model Exchange refuses backlash > 0
        p0 = start[v.name]
        moved = dict(base)
        moved[v.name] = p0 * (1 + 1e-6) if p0 != 0 else 1e-6
        y = me3_values(name, moved, x, inputs, unknowns)
        for n, a, b in zip(unknowns, y, y0):
            if abs(a - b) > max(1e-12 * abs(b), 1e-15):
                found[n].add(v.name)
    for n in unknowns:
        missing = found[n] - declared[n]
        assert not missing, f"{n} moves with {sorted(missing)}, which its FMI 3.0 dependencies do not list"
    if name == "ParallelRobot":
        geometry = {"a1", "a2", "a3", "a4", "c"}
        assert found["q3"] == geometry and {p for p in declared["q3"] if p in start} == geometry
        masses = {f"{k}{i}" for k in ("m", "I", "l") for i in (1, 2, 3, 4)} | {"g", "load_mass"}
        assert masses <= found["energy"] and masses <= found["der(dq1)"]
        assert {"friction_coulomb1", "friction_viscous1"} <= found["der(dq1)"]
        assert not found["q1"] and not found["der(q1)"]
    else:
        assert {"G", "Kt", "b1", "Fc1", "w_c"} <= found["tau1"] and {"G", "Ke", "R", "L"} <= found["der(i1)"]
