"""The FMI 3.0 co-simulation FMUs (target/fmu/fmi3/): fmpy validates and simulates every one, and
the closed loop through them (scripts/cosim.py --fmi 3) gives the signals of the FMI 2.0 FMUs bit
for bit: the README run and chapter-5 cases of each control law, task and formulation."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import SCRIPTS, require_fmus
from fivebar import manifest
from fivebar.fingerprint import README_ARGS
from fivebar.fmu import FMU_DIR

FMI3 = [e.name for e in manifest.load().entries if 3 in e.fmi]


def require_fmi3(names=FMI3):
    missing = [n for n in names if not (FMU_DIR / "fmi3" / f"{n}.fmu").is_file()]
    if missing:
        pytest.fail(f"FMI 3.0 FMUs missing in {FMU_DIR / 'fmi3'}: {missing}; build them with scripts/build-fmus",
                    pytrace=False)


def test_every_fmu_of_the_manifest_is_built_for_fmi3():
    assert FMI3 == manifest.load().names()


@pytest.mark.parametrize("name", FMI3)
def test_fmpy_validate_fmi3_no_problems(name):
    require_fmi3([name])
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu
    path = FMU_DIR / "fmi3" / f"{name}.fmu"
    assert validate_fmu(str(path)) == [], name
    md = read_model_description(str(path))
    # Model Exchange exactly where the manifest says (the plant and the motors)
    me = manifest.load().entry(name).model_exchange
    assert md.fmiVersion == "3.0" and md.coSimulation is not None
    assert (md.modelExchange is not None) == me, name
    # units come with the declared Float64Types, the enumerations are Enumeration variables
    units = {v.name: v.declaredType.unit for v in md.modelVariables if v.declaredType is not None
             and getattr(v.declaredType, "unit", None)}
    if name == "ParallelRobot":
        assert units["tau1"] == "N.m" and units["q1"] == "rad"
        f = next(v for v in md.modelVariables if v.name == "formulation")
        assert f.type == "Enumeration" and [i.name for i in f.declaredType.items] == ["Ggl", "Index1", "ReducedOde"]


@pytest.mark.parametrize("name", FMI3)
def test_fmpy_simulate_fmu_runs_every_fmi3_fmu(name):
    require_fmi3([name])
    from fmpy import simulate_fmu
    r = simulate_fmu(str(FMU_DIR / "fmi3" / f"{name}.fmu"), stop_time=0.08, output_interval=0.0008,
                     start_values={"Va1": 2.0} if name == "DCMotors" else {})
    assert len(r) >= 100 and r["time"][-1] == pytest.approx(0.08)
    for col in r.dtype.names:
        assert np.all(np.isfinite(r[col].astype(float))), f"{name}.{col}"
    if name == "ParallelRobot":
        assert abs(r["q1"][-1] - r["q1"][0]) > 1e-4, "the robot does not fall"
    if name == "DCMotors":
        # (5.2) at w = 0: tau = G Kt / R * Va
        assert r["tau1"][-1] == pytest.approx(99 * 0.02282 / 0.640 * 2.0, rel=1e-12)


def cosim_csv(tmp: Path, fmi: int, args: list[str]) -> tuple[list[str], np.ndarray]:
    subprocess.run([sys.executable, str(SCRIPTS / "cosim.py"), *args, "--fmi", str(fmi), "--out", str(tmp),
                    "--stem", f"fmi{fmi}", "--no-plots", "--no-progress"], check=True, stdout=subprocess.DEVNULL)
    path = tmp / f"fmi{fmi}.csv"
    cols = path.read_text().split("\n", 1)[0].split(",")
    return cols, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


CASES = {
    "readme": list(README_ARGS),
    "bs_setpoint_161g_index1": ["--controller", "BS", "--task", "setpoint", "--load", "161",
                                "--formulation", "index1", "--duration", "4"],
    "apd_line_ode": ["--controller", "APD", "--task", "line", "--formulation", "ode", "--duration", "3"],
    "pd_square_261g": ["--controller", "PD", "--task", "square", "--load", "261", "--duration", "3"],
    "abs_circle_r02_f02_261g": ["--controller", "ABS", "--task", "circle", "--radius", "0.2", "--frequency", "0.2",
                                "--load", "261", "--duration", "3"],
}


@pytest.mark.parametrize("case", list(CASES))
def test_closed_loop_through_fmi3_is_bit_identical_to_fmi2(case, tmp_path):
    require_fmus()
    require_fmi3()
    cols2, d2 = cosim_csv(tmp_path, 2, CASES[case])
    cols3, d3 = cosim_csv(tmp_path, 3, CASES[case])
    assert cols2 == cols3
    assert d2.shape == d3.shape and d2.shape[0] > 1000
    same = d2.view(np.uint64) == d3.view(np.uint64)
    if not same.all():
        k, j = np.argwhere(~same)[0]
        pytest.fail(f"{case}: FMI 3.0 differs from FMI 2.0 first at row {k}, column {cols2[j]}")
    # the run moved (a constant record would make the comparison vacuous)
    assert np.ptp(d2[:, cols2.index("plant.q1")]) > 1e-3
