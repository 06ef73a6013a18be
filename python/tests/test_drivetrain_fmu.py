"""The drive-train parameters of ParallelRobot (docs/model.md, "Drive train"): declared with unit,
range and a start value that switches them off; set through FMI they change the plant: friction
dissipates energy, gear play adds the motor-side states (motor_angle, motor_rate, which equal
the link's without play), bad values are refused at initialization with the parameter's name."""

import math

import pytest

from conftest import require_fmus
from fmpy.fmi1 import FMICallException

from fivebar.fmu import FMU

PARAMS = {  # name: (unit, start value)
    **{f"friction_coulomb{i}": ("N.m", 0.0) for i in range(1, 5)},
    **{f"friction_viscous{i}": ("N.m.s/rad", 0.0) for i in range(1, 5)},
    **{f"friction_stribeck{i}": ("N.m", 0.0) for i in range(1, 5)},
    "friction_stribeck_velocity": ("rad/s", 0.1),
    "friction_velocity_scale": ("rad/s", 0.01),
    **{f"backlash{i}": ("rad", 0.0) for i in range(1, 3)},
    "gear_stiffness": ("N.m/rad", 1000.0),
    "gear_damping": ("N.m.s/rad", 2.0),
    **{f"motor_inertia{i}": ("kg.m2", 0.05) for i in range(1, 3)},
}
H = 0.0008


def run(params: dict, steps: int, tau=(0.0, 0.0)):
    """Steps ParallelRobot from Configuration 1 with constant torques; returns the outputs named
    below at the start and at the end."""
    f = FMU("ParallelRobot", "drivetrain")
    names = ["q1", "q2", "dq1", "dq2", "energy", "motor_angle1", "motor_angle2", "motor_rate1", "motor_rate2"]
    try:
        f.initialize(params, 0.0, steps * H)
        vrs = [f.var(n).vr for n in names]
        first = dict(zip(names, f.slave.getReal(vrs)))
        f.slave.setReal([f.var("tau1").vr, f.var("tau2").vr], list(tau))
        for k in range(steps):
            f.slave.doStep(k * H, H)
        last = dict(zip(names, f.slave.getReal(vrs)))
        return first, last
    finally:
        f.free()


def test_parameters_are_declared_with_unit_range_and_off_by_default():
    require_fmus(["ParallelRobot"])
    f = FMU("ParallelRobot", "md")
    try:
        for name, (unit, start) in PARAMS.items():
            v = f.var(name)
            assert v.causality == "parameter" and v.type == "Real", name
            assert v.unit == unit, (name, v.unit)
            assert v.min is not None and v.max is not None and v.min <= float(v.start) <= v.max, name
            assert float(v.start) == start, (name, v.start)
        assert "Model Exchange refuses" in f.var("backlash1").description
        for name in ["motor_angle1", "motor_angle2", "motor_rate1", "motor_rate2"]:
            assert f.var(name).causality == "output", name
    finally:
        f.free()


def test_off_the_motor_side_is_the_link_and_friction_dissipates():
    require_fmus(["ParallelRobot"])
    rigid0, rigid = run({}, 250)
    assert rigid["motor_angle1"] == rigid["q1"] and rigid["motor_rate2"] == rigid["dq2"]
    # The free fall converts potential energy and conserves the total.
    assert abs(rigid["energy"] - rigid0["energy"]) < 1e-6
    friction = {f"friction_coulomb{i}": 0.05 for i in range(1, 5)} | {"friction_viscous1": 0.05}
    f0, f1 = run(friction, 250)
    lost = f0["energy"] - f1["energy"]
    assert lost > 1e-3, f"friction dissipated only {lost} J"
    assert abs(f1["q1"] - rigid["q1"]) > 1e-3


def test_backlash_adds_the_motor_side_states():
    require_fmus(["ParallelRobot"])
    play = {"backlash1": math.radians(1.5), "backlash2": math.radians(1.0), "gear_damping": 0.0}
    tau = (0.3, -0.2)
    g0, g1 = run(play, 250, tau)
    # Motor and link start together and separate inside the play.
    assert g0["motor_angle1"] == g0["q1"]
    assert g1["motor_angle1"] != g1["q1"] and g1["motor_rate2"] != g1["dq2"]
    # Undamped contact: the energy changes by the work of the torques on the motor sides.
    work = tau[0] * (g1["motor_angle1"] - g0["motor_angle1"]) + tau[1] * (g1["motor_angle2"] - g0["motor_angle2"])
    assert abs(g1["energy"] - g0["energy"] - work) < 1e-6, (g1["energy"] - g0["energy"], work)


@pytest.mark.parametrize("params, named", [
    ({"backlash1": 0.02, "motor_inertia1": 0.0}, "motor_inertia1"),
    ({"backlash2": 0.02, "gear_stiffness": 0.0}, "gear_stiffness"),
])
def test_inconsistent_values_are_refused_with_the_parameter_name(params, named):
    require_fmus(["ParallelRobot"])
    f = FMU("ParallelRobot", "bad")
    try:
        with pytest.raises(FMICallException, match="ExitInitializationMode"):
            f.initialize(params, 0.0, 1.0)
        assert named in f.last_messages(10), f.last_messages(10)
    finally:
        f.free()


def test_closed_loop_with_gear_play_reads_the_motor_shafts_and_tracks():
    """With gear play the loop's encoders and back EMF read the motor shafts (fivebar.loop.SENSORS).
    ABS, circle r = 0.15 m, f = 0.1 Hz, 1.5 and 1 degrees of play, 10 s on the reduced ODE: the
    loop stays bounded, each link stays within its play (plus the mesh deflection under the
    largest torque, and the smooth onset of 10 % of the play) of its motor shaft, and the link
    tracks the reference to within the play (RMS)."""
    require_fmus()
    from fivebar.config import base_params, merge
    from fivebar.loop import ClosedLoop
    import numpy as np

    loop = ClosedLoop("ABS")
    play = (math.radians(1.5), math.radians(1.0))
    stiffness = PARAMS["gear_stiffness"][1]
    p = merge(base_params(loop, task="circle", radius=0.15, frequency=0.1, formulation="ode"),
              {"plant": {"backlash1": play[0], "backlash2": play[1]}})
    res = loop.run(p, duration=10.0)
    assert np.all(np.isfinite(res.data))
    for i in (1, 2):
        q, qm = res.col(f"plant.q{i}"), res.col(f"plant.motor_angle{i}")
        tau = np.max(np.abs(res.col(f"motor.tau{i}")))
        bound = 0.6 * play[i - 1] + tau / stiffness
        assert np.max(np.abs(q - qm)) <= bound, f"link {i} leaves its play: {np.max(np.abs(q - qm))} > {bound}"
        assert np.max(np.abs(q - qm)) > 0.1 * play[i - 1], f"link {i} never uses its play: the play is not on"
        err = np.degrees(res.col(f"controller.q{i}d") - q)
        rms = float(np.sqrt(np.mean(err[len(err) // 10:] ** 2)))
        assert rms < math.degrees(play[i - 1]), f"link {i}: RMS tracking error {rms:.3f} deg"
