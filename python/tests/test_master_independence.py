"""The same closed loop gives the same signals in every co-simulation master when no FMU of the
loop has direct feedthrough: the controller with computation_delay = 1 and the motor with
output_mode = 2 (fivebar.cases.MASTER_INDEPENDENT, the committed SSP's settings). Over 2 s of the
README run (circle r = 0.15 m, f = 0.1 Hz, 100 g, GGL, motor dead zone), for all four laws:
fmpy Gauss-Seidel = fmpy Jacobi = libcosim from the SSP = our fmpy SSP runner = Ecos from the SSP =
Ecos with the three FMUs wired directly = the Rust closed loop, to 1e-12 rad. In zero-delay mode (controller and motor direct feedthrough) Jacobi and
Gauss-Seidel differ, by an amount asserted here (docs/control.md, "Timing")."""

import subprocess
import sys

import numpy as np
import pytest

from conftest import require_fmus, rust_example
from fivebar import cases as C
from fivebar import ssp
from fivebar.fmu import CONTROLLERS, ROOT
from fivebar.loop import H, ClosedLoop
from fivebar.runner import case_params

DURATION = 2.0
# the SSP runners' signals -> the fmpy loop's columns
SIGNALS = {"robot.q1": "plant.q1", "robot.q2": "plant.q2", "robot.dq1": "plant.dq1", "robot.dq2": "plant.dq2",
           "controller.Va1": "controller.Va1", "controller.Va2": "controller.Va2",
           "motor.tau1": "motor.tau1", "motor.tau2": "motor.tau2"}
RUST = {"q1": "plant.q1", "q2": "plant.q2", "dq1": "plant.dq1", "dq2": "plant.dq2", "Va1": "controller.Va1",
        "Va2": "controller.Va2", "tau1": "motor.tau1", "tau2": "motor.tau2"}
ANGLES = ("plant.q1", "plant.q2")


@pytest.fixture(scope="module")
def ssp_package(tmp_path_factory):
    require_fmus()
    return ssp.build(tmp_path_factory.mktemp("mi") / "ClosedLoop.ssp", params_dir=tmp_path_factory.mktemp("mi_params"))


@pytest.fixture(scope="module")
def rust_exe():
    return rust_example("closed_loop_csv")


def readme_params(loop, law, settings):
    case = dict(ssp.ssp_cases()["readme"], controller=law)
    case["settings"] = dict(case["settings"], **settings)
    return case_params(loop, case)


def max_angle_diff(a, b):
    return max(float(np.max(np.abs(a.col(c) - b.col(c)))) for c in ANGLES)


@pytest.mark.parametrize("law", list(CONTROLLERS))
def test_every_master_gives_the_same_signals_in_delay_mode(ssp_package, rust_exe, tmp_path, law):
    loop = ClosedLoop(law)
    p = readme_params(loop, law, C.MASTER_INDEPENDENT)
    assert p["controller"]["computation_delay"] == 1 and p["motor"]["output_mode"] == 2
    gs = loop.run(p, duration=DURATION)
    jac = loop.run(p, duration=DURATION, order="jacobi")
    n = len(gs.t)
    assert n == int(round(DURATION / H))
    worst = {}
    worst["fmpy Jacobi"] = max(float(np.max(np.abs(gs.col(c) - jac.col(c)))) for c in SIGNALS.values())
    # the SSP runners record after each step: their row k is the loop's row k + 1
    # Ecos from the SSP applies the parameter set named "readme" to the components that bind one
    # of that name (for ABS straight from the package file; for the other laws from the package
    # with SystemStructure.ssd replaced by the law's SSD, since Ecos reads only that one); wired,
    # Ecos gets the FMUs of target/fmu, the loop's connections and the case's parameters as one
    # set, with no SSP at all
    reps = {name: run(ssp_package, law, "readme", DURATION) for name, run in
            (("libcosim", ssp.run_libcosim), ("fmpy SSP runner", ssp.run_fmpy), ("Ecos SSP", ssp.run_ecos))}
    reps["Ecos wired"] = ssp.run_ecos_wired(law, p, DURATION)
    assert reps["Ecos SSP"]["source"] == ("package file" if law == "ABS" else
                                          "extracted package, SystemStructure.ssd = the law's SSD bound to the case")
    for name, rep in reps.items():
        assert rep["steps"] == n
        worst[name] = max(float(np.max(np.abs(rep["signals"][k][:-1] - gs.col(c)[1:]))) for k, c in SIGNALS.items()
                          if k.startswith("robot.q"))
    csv = tmp_path / "rust.csv"
    subprocess.run([str(rust_exe), "--law", law, "--task", "circle", "--radius", "0.15", "--frequency", "0.1",
                    "--load", "100", "--formulation", "1", "--duration", str(DURATION), "--deadzone", "--delay", "1",
                    "--motor-state", "--out", str(csv)], check=True, timeout=600)
    R = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(R) == n
    worst["Rust"] = max(float(np.max(np.abs(R[k] - gs.col(c)))) for k, c in RUST.items() if k in ("q1", "q2"))
    print(f"{law}: max |q - q_Gauss-Seidel| (rad) over {DURATION} s: " + ", ".join(f"{k} {v:.2g}" for k, v in worst.items()))
    assert max(worst.values()) <= 1e-12, worst
    # and the run is not trivial: the robot moves and the voltages act
    assert np.ptp(gs.col("plant.q1")) > 1e-2 and np.max(np.abs(gs.col("controller.Va1"))) > 0.1


def test_zero_delay_jacobi_differs_from_gauss_seidel_by_a_bounded_amount():
    """With computation_delay = 0 and the direct motor, a Jacobi master reads the controller's and
    the motor's outputs before their new inputs arrive, so the torque reaches the plant two
    communication steps later than in Gauss-Seidel order. The difference is real: it is at least
    1e-6 rad (10^6 times the delay-mode agreement). It is bounded: both loops track the same
    reference, so by the triangle inequality |q_J - q_GS| <= max |q_J - q_d| + max |q_GS - q_d|,
    the two measured tracking errors. Measured (ABS, README run, 2 s): 4.8e-4 rad, against a bound
    of about 1.6e-3 rad."""
    loop = ClosedLoop("ABS")
    p = readme_params(loop, "ABS", {"computation_delay": 0, "motor_output_mode": 1})
    gs = loop.run(p, duration=DURATION)
    jac = loop.run(p, duration=DURATION, order="jacobi")
    diff = max_angle_diff(gs, jac)
    track = [max(float(np.max(np.abs(r.col(c) - r.col(f"controller.{c[6:]}d")))) for c in ANGLES) for r in (gs, jac)]
    bound = track[0] + track[1]
    print(f"zero delay: max |q_Jacobi - q_Gauss-Seidel| = {diff:.3e} rad, bound (sum of the max tracking errors) "
          f"= {bound:.3e} rad")
    assert 1e-6 <= diff <= bound
    # the first difference is where the derivation puts it: the plant states agree up to t_1 and
    # split at t_2 (the first torque that Jacobi delays acts over [t_1, t_2))
    d = np.max(np.abs(gs.data[:, [gs.columns.index(c) for c in ANGLES]] - jac.data[:, [jac.columns.index(c)
                                                                                      for c in ANGLES]]), axis=1)
    assert d[0] == 0.0 and d[1] == 0.0 and d[2] > 0.0


def test_cosim_cli_order_jacobi(tmp_path):
    """scripts/cosim.py --order jacobi runs, and in delay mode writes the CSV of --order gauss-seidel."""
    out = {}
    for order in ("gauss-seidel", "jacobi"):
        subprocess.run([sys.executable, str(ROOT / "scripts" / "cosim.py"), "--duration", "0.2", "--order", order,
                        "--param", "motor.output_mode=2", "--no-plots", "--no-progress", "--out", str(tmp_path),
                        "--stem", order], check=True, stdout=subprocess.DEVNULL, timeout=600)
        out[order] = (tmp_path / f"{order}.csv").read_text()
    assert out["gauss-seidel"] == out["jacobi"]
