"""The controller's start through the FMUs: the circle's start phase and direction, the robot
started exactly on the trajectory (ClosedLoop.run(start_on_trajectory=True), from the controller
FMU's reference outputs at t = 0), the velocity filter (5.1) started from the reference's rate,
and the clear refusal of an unreachable start."""

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fivebar.config import base_params
from fivebar.fmu import FMUError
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
