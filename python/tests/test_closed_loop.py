"""The closed loop controller -> DCMotors -> ParallelRobot through the FMUs (fmpy)."""

import subprocess
import sys

import numpy as np
import pytest

from conftest import SCRIPTS, require_fmus
from fivebar.config import base_params, merge, settings_params
from fivebar.fmu import FMUError, FMUPool
from fivebar.loop import ClosedLoop
from fivebar.metrics import DEG, thesis_norms
from fivebar import cases as C


def readme_params(loop):
    """ABS, circle r = 0.15 m, f = 0.1 Hz, 100 g (the README's run)."""
    return base_params(loop, task="circle", radius=0.15, frequency=0.1, load_g=100, formulation="ggl")


@pytest.fixture(scope="module")
def abs_loop():
    require_fmus()
    return ClosedLoop("ABS")


def tracking_ratio(res):
    """RMS of the joint error over RMS of the reference's excursion from its start: a loop that
    does not track has a ratio of order 1 or more."""
    e = np.column_stack([res.col("controller.q1d") - res.col("plant.q1"),
                         res.col("controller.q2d") - res.col("plant.q2")])
    qd = np.column_stack([res.col("controller.q1d"), res.col("controller.q2d")])
    exc = qd - qd[0]
    return float(np.sqrt(np.mean(e ** 2)) / np.sqrt(np.mean(exc ** 2)))


def test_readme_loop_bounded_and_tracks(abs_loop):
    res = abs_loop.run(readme_params(abs_loop), duration=3.0)
    assert res.data.shape[0] == 3750
    assert np.all(np.isfinite(res.data))
    # the closed chain stays assembled
    assert np.max(np.abs(res.col("plant.phi_norm"))) < 1e-6
    # voltages within the driver limit of section 5.1
    assert np.max(np.abs(res.col("controller.Va1"))) <= 15.0 + 1e-12
    # tracking: the error is a small fraction of the reference's own motion
    assert tracking_ratio(res) < 0.1
    # the robot started at rest on the reference
    assert abs(res.col("plant.q1")[0] - res.col("controller.q1d")[0]) < 1e-12


@pytest.mark.parametrize("law", ["BS", "APD", "PD"])
def test_other_laws_track(law):
    require_fmus()
    loop = ClosedLoop(law)
    res = loop.run(readme_params(loop), duration=2.0)
    assert np.all(np.isfinite(res.data))
    assert tracking_ratio(res) < 0.1


def test_higher_gains_track_better(abs_loop):
    """Chapter 4: Case 3 (c = 10, 10, 40, 40) has larger errors than Case 1 (20, 20, 80, 80)."""
    norms = {}
    for n in (1, 3):
        st = dict(C.SIM_INTERFACE, theta0=C.THETA0_SIM, gamma=C.GAMMA, **C.TRACKING_SIM["ABS"][n])
        p = merge(base_params(abs_loop, task="circle", radius=0.2, frequency=0.2), settings_params(abs_loop, st))
        norms[n] = thesis_norms(abs_loop.run(p, duration=2.0))["norm_avg_deg"]
    assert norms[3] > norms[1]


def test_reuse_after_reset_is_bit_identical(abs_loop):
    p = readme_params(abs_loop)
    a = abs_loop.run(p, duration=0.5)
    b = abs_loop.run(p, duration=0.5)           # same instances after fmi2Reset
    fresh = FMUPool()
    try:
        c = ClosedLoop("ABS", fresh).run(p, duration=0.5)  # new instances
    finally:
        fresh.close()
    assert np.array_equal(a.data, b.data)
    assert np.array_equal(a.data, c.data)


def test_load_changes_the_run(abs_loop):
    p0 = base_params(abs_loop, task="circle", radius=0.15, frequency=0.1, load_g=0)
    p1 = base_params(abs_loop, task="circle", radius=0.15, frequency=0.1, load_g=261)
    a = abs_loop.run(p0, duration=1.0)
    b = abs_loop.run(p1, duration=1.0)
    assert not np.allclose(a.col("plant.q1"), b.col("plant.q1"), atol=1e-9)


def test_unknown_parameter_is_an_error(abs_loop):
    from fivebar.config import apply_param_args
    with pytest.raises(FMUError):
        apply_param_args(abs_loop, {}, ["no_such_parameter=1"])
    with pytest.raises(FMUError):
        apply_param_args(abs_loop, {}, ["robot.no_such_parameter=1"])


def test_cosim_cli_writes_csv_figures_and_norms(tmp_path):
    require_fmus()
    r = subprocess.run([sys.executable, str(SCRIPTS / "cosim.py"), "--controller", "ABS", "--task", "circle",
                        "--radius", "0.15", "--frequency", "0.1", "--load", "100", "--duration", "0.5",
                        "--out", str(tmp_path), "--stem", "t", "--no-progress", "--param", "robot.rtol=1e-8"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "error norms" in r.stdout and "inside doStep" in r.stdout
    csv = tmp_path / "t.csv"
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert data.size == 625
    for s in ("path", "signals", "errors"):
        assert (tmp_path / f"t_{s}.png").stat().st_size > 10_000
    # the printed norm is the 2-norm of the CSV's joint-error sequence in degrees
    e1 = (data["controllerq1d"] - data["plantq1"]) * DEG
    line = [ln for ln in r.stdout.splitlines() if "||q1d - q1||" in ln][0]
    printed = float(line.split("||q1d - q1|| = ")[1].split(" deg")[0])
    assert printed == pytest.approx(np.linalg.norm(e1), rel=1e-3, abs=1e-4)
