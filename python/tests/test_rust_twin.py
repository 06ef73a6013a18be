"""The fmpy closed loop through the FMUs equals the Rust closed loop (core run_sampled with the
same controller, motor and SUNDIALS plant code, core/examples/closed_loop_csv.rs) to 1e-9.
Both must be built from the same sources: scripts/test runs cargo test (which builds the
example) and scripts/build-fmus before pytest."""

import subprocess

import numpy as np
import pytest

from conftest import require_fmus, rust_example
from fivebar.config import base_params, merge, settings_params
from fivebar.loop import ClosedLoop

FORM = {"ggl": 1, "index1": 2, "ode": 3}
COLUMNS = {  # Rust CSV column -> fmpy record column
    "q1": "plant.q1", "q2": "plant.q2", "q3": "plant.q3", "q4": "plant.q4", "dq1": "plant.dq1",
    "dq2": "plant.dq2", "x": "plant.x", "y": "plant.y", "q1d": "controller.q1d", "q2d": "controller.q2d",
    "xd": "controller.xd", "yd": "controller.yd", "Va1": "controller.Va1", "Va2": "controller.Va2",
    "u1": "controller.u1", "u2": "controller.u2", "tau1": "motor.tau1", "tau2": "motor.tau2",
    "V": "controller.V",
}


@pytest.fixture(scope="module")
def twin():
    return rust_example("closed_loop_csv")


CASES = [
    ("ABS", "circle", 0.15, 0.1, 100, "ggl", False, 2.0),
    ("BS", "circle", 0.2, 0.2, 261, "ode", True, 1.5),
    ("APD", "square", None, None, 0, "index1", True, 1.5),
    ("PD", "line", None, None, 100, "ggl", False, 1.5),
    ("ABS", "setpoint", None, None, 100, "ggl", True, 1.5),
]


@pytest.mark.parametrize("law,task,r,f,load,form,deadzone,dur", CASES)
def test_fmu_loop_equals_rust_loop(twin, tmp_path, law, task, r, f, load, form, deadzone, dur):
    require_fmus()
    csv = tmp_path / "rust.csv"
    cmd = [str(twin), "--law", law, "--task", task, "--load", str(load), "--formulation", str(FORM[form]),
           "--duration", str(dur), "--out", str(csv)]
    if r is not None:
        cmd += ["--radius", str(r), "--frequency", str(f)]
    if deadzone:
        cmd += ["--deadzone"]
    subprocess.run(cmd, check=True, timeout=600)
    R = np.genfromtxt(csv, delimiter=",", names=True)

    loop = ClosedLoop(law)
    p = base_params(loop, task=task, radius=r, frequency=f, load_g=load, formulation=form)
    if task == "setpoint":  # ControllerConfig::experiment_set_point: section 5.2 gains
        p = merge(p, settings_params(loop, {"c": [3, 3, 10, 10], "kp": [35, 35], "kv": [11, 11]}))
    if deadzone:
        p["motor"]["backlash"] = 1
    res = loop.run(p, duration=dur)
    assert len(R) == len(res.t) == int(round(dur / 0.0008))
    worst = {c: float(np.max(np.abs(R[c] - res.col(f)))) for c, f in COLUMNS.items()}
    for i in range(1, 11) if law in ("ABS", "APD") else ():
        worst[f"theta_hat{i}"] = float(np.max(np.abs(R[f"theta_hat{i}"] - res.col(f"controller.theta_hat_{i}"))))
    assert max(worst.values()) <= 1e-9, (
        f"{worst}: if the sources changed since the FMUs were built, rebuild them (scripts/build-fmus); "
        "the example is rebuilt by this test")
    # and the run is not trivial
    assert np.ptp(res.col("plant.q1")) > 1e-3
