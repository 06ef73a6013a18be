"""The controller's start through the FMUs: the circle's start phase and direction, the robot
started exactly on the trajectory (ClosedLoop.run(start_on_trajectory=True), from the controller
FMU's reference outputs at t = 0), the velocity filter (5.1) started from the reference's rate,
and the clear refusal of an unreachable start."""

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fivebar.config import base_params
from fivebar.fmu import CONTROLLERS, FMUError
from fivebar.loop import H, ClosedLoop


def test_start_on_trajectory_with_phase_and_direction(fmus):
    loop = ClosedLoop("ABS")
    r, f, phase = 0.15, 0.1, 1.0
    p = base_params(loop, task="circle", radius=r, frequency=f, load_g=100, formulation="ggl")
    p["controller"].update({"circle_phase": phase, "direction": -1})
    res = loop.run(p, duration=0.4, start_on_trajectory=True)
    # the start point is where the phase puts it: c + r(-sin phi, cos phi), c = (0, 0.85 - r)
    assert abs(res.col("controller.xd")[0] + r * math.sin(phase)) < 1e-15
    assert abs(res.col("controller.yd")[0] - (0.85 - r + r * math.cos(phase))) < 1e-15
    # the robot starts at q_d(0) with the rate q'_d(0)
    for j in (1, 2):
        assert res.col(f"plant.q{j}")[0] == res.col(f"controller.q{j}d")[0]
        assert res.col(f"plant.dq{j}")[0] == res.col(f"controller.dq{j}d")[0]
        assert abs(res.col(f"controller.dq{j}d")[0]) > 1e-3
        # dq_jd is the rate of q_jd (central differences, error O(h^2))
        q = res.col(f"controller.q{j}d")
        fd = (q[2:] - q[:-2]) / (2 * H)
        assert np.max(np.abs(fd - res.col(f"controller.dq{j}d")[1:-1])) < 1e-6
    # clockwise: the end effector moves towards +x at the start when phi = 1 rad (x = -r sin(phi - w t))
    assert res.col("controller.xd")[10] > res.col("controller.xd")[0]
    # the filter (5.1) starts from the reference's rate: the first velocity estimate is q'_d(0)
    assert res.col("controller.dq1_est")[0] == res.col("controller.dq1d")[0]
    # a robot started at rest lags by |q'_d(0)| h after one step; one started on the trajectory
    # only by the second-order mismatch
    e = np.abs(res.col("controller.q1d") - res.col("plant.q1"))
    rest = loop.run(p, duration=0.4)
    e_rest = np.abs(rest.col("controller.q1d") - rest.col("plant.q1"))
    assert rest.col("plant.dq1")[0] == 0.0
    lag = abs(res.col("controller.dq1d")[0]) * H
    assert abs(e_rest[1] - lag) < 0.1 * lag, (e_rest[1], lag)
    assert e[1] < 0.1 * lag, (e[1], lag)


def test_unreachable_start_is_refused_by_name(fmus):
    loop = ClosedLoop("ABS")
    p = base_params(loop, task="circle", radius=1.0, frequency=0.1)
    p["controller"]["circle_phase"] = math.pi
    with pytest.raises((FMUError, FMICallException)) as e:
        loop.run(p, duration=0.1)
    msg = str(e.value) + " " + loop.ctrl.last_messages(5)
    assert "circle_phase = 3.14159" in msg and "not reachable" in msg, msg


@pytest.mark.parametrize("name", list(CONTROLLERS.values()))
def test_modelstructure_is_the_default_delay_and_zero_delay_warns(fmus, name):
    """The controller's ModelStructure declares no dependency of its outputs on q1, q2 (the default
    computation_delay = 1); with computation_delay = 0 fmi2ExitInitializationMode returns
    fmi2Warning and logs why (the outputs are then direct feedthrough, which it does not declare)."""
    from fmpy import read_model_description
    from fivebar.fmu import FMU
    md = read_model_description(str(fmus[name]))
    assert next(v for v in md.modelVariables if v.name == "computation_delay").start == "1"
    outs = {u.variable.name: u for u in md.outputs}
    for n in ("Va1", "Va2", "u1", "u2", "dq1_est", "dq2_est", "V", "q1d", "dq1d"):
        assert outs[n].dependencies == [], (n, outs[n].dependencies)
    f = FMU(name, "controller", instance_name=f"warn_{name}")
    try:
        for d, want in ((1, 0), (0, 1)):
            f.reset()
            f.set_value("computation_delay", d)
            f.slave.setupExperiment(startTime=0.0)
            f.slave.enterInitializationMode()
            assert f.slave.exitInitializationMode() == want
            f.state = "running"
        msg = f.last_messages(1)
        assert "[Warning]" in msg and "computation_delay = 0" in msg and "Gauss-Seidel" in msg, msg
    finally:
        f.free()


def test_delay_shifts_the_applied_voltage_by_one_sample(fmus):
    """Through the FMU: with the same measurements, the voltage applied at sample k with
    computation_delay = 1 is the one applied at sample k - 1 with computation_delay = 0, and 0 at
    the first sample; the reference is not delayed."""
    from fivebar.fmu import FMU
    f = FMU("AdaptiveBackstepping", "controller", instance_name="delay_shift")
    try:
        q0 = np.array([1.6367562157026367, 1.5048364378871564])  # q_d(0) of the README circle
        out = {}
        for d in (0, 1):
            f.reset()
            f.initialize({"circle_r": 0.15, "circle_f": 0.1, "computation_delay": d}, 0.0, None)
            vr_in = [f.var("q1").vr, f.var("q2").vr]
            vr_out = [f.var(n).vr for n in ("Va1", "Va2", "q1d", "q2d")]
            rows = []
            for k in range(50):
                f.slave.setReal(vr_in, list(q0 + 1e-3 * np.array([math.sin(0.3 * k), math.cos(0.2 * k)])))
                rows.append(f.slave.getReal(vr_out))
                f.slave.doStep(k * H, H)
            out[d] = np.array(rows)
        assert np.array_equal(out[1][1:, :2], out[0][:-1, :2])
        assert np.array_equal(out[1][0, :2], [0.0, 0.0]) and np.abs(out[0][0, :2]).max() > 0
        assert np.array_equal(out[1][:, 2:], out[0][:, 2:])
    finally:
        f.free()
