"""The calibration (scripts/calibrate.py, fivebar.calibration): it recovers known parameters from
synthetic tables within its reported intervals; docs/calibration.md is what the committed JSON
renders to; the twin preset reproduces the documented numbers."""

import json
import math
import sys

import pytest

from conftest import SCRIPTS, require_fmus
from fivebar import calibration as K
from fivebar.fmu import ROOT
from fivebar.loop import ClosedLoop

DOC = ROOT / "docs" / "calibration.md"
JSON = ROOT / "docs" / "calibration.json"


def _recovery_params():
    """Coulomb friction per joint of the plant's drive train (rigid gears), or of the motors when the
    plant has no drive train. Returns (params, truth). The play is not in it: with friction and a
    load its effect switches on and off (the teeth stay in contact under a preload, a limit cycle
    appears without one), and a few cells do not determine it (docs/calibration.md)."""
    plant = ClosedLoop("ABS").plant
    where = "plant" if plant.has("friction_coulomb1") else "motor"
    return K.params_by_keys([f"coulomb1@{where}", f"coulomb2@{where}"]), {"coulomb1": 1.5, "coulomb2": 2.5}


def test_fit_recovers_known_parameters_within_its_intervals():
    """Synthetic "measured" norms of a robot with known friction and a computation delay
    of 2 samples, with another noise realisation and a 3 % trial-to-trial scatter; the fit from the
    Sobol screening recovers every parameter inside its 95 % interval, and the intervals are narrow
    enough to mean something."""
    require_fmus()
    params, truth_by_key = _recovery_params()
    truth = {p: truth_by_key[p.key] for p in params}
    cells = K.table_cells("5-5", laws=["ABS"], radii=[0.05], loads=[0, 261])
    gen = K.Evaluator(params, seed=5, serial=True, progress=False, log=lambda *_: None)
    meas = K.synthetic_values(gen, cells, truth, 2, 0.03, seed=6)
    ev = K.Evaluator(params, seed=4, serial=True, progress=False, log=lambda *_: None)
    res = K.fit(ev, cells, meas, n_screen=8, n_starts=1, max_nfev=6, delays=(1, 2), n_boot=50,
                log=lambda *_: None)
    assert res["cost"] < min(x["cost"] for x in res["screening"]), "the optimizer did not improve on the screening"
    for p in res["params"]:
        assert p["identified_jacobian"], f"{p['key']}: the data do not identify it (interval {p['ci_jacobian']})"
        lo, hi = p["ci_jacobian"]
        t = truth_by_key[p["key"]]
        assert lo <= t <= hi, f"{p['key']}: true {t} outside the fitted interval [{lo}, {hi}] (fit {p['value']})"
        assert hi / lo < 5.0, f"{p['key']}: interval [{lo}, {hi}] too wide to test anything"
    assert 2 in res["delay"]["ci"], res["delay"]


def test_fit_recovers_the_clock_with_friction_within_their_intervals():
    """The twin's new mechanism (docs/mechanisms.md): synthetic norms of a robot whose controller code
    assumes Ts_code = 0.5 ms on the 0.8 ms loop (Ts/Ts_code = 1.6), with Coulomb friction on joint 1,
    a delay of one sample, another noise realisation and a 3 % scatter; the fit recovers both inside
    their 95 % intervals, and the intervals are narrow."""
    require_fmus()
    plant = ClosedLoop("ABS").plant
    where = "plant" if plant.has("friction_coulomb1") else "motor"
    params = K.params_by_keys(["clock_slow", f"coulomb1@{where}"])
    truth_by_key = {"clock_slow": 5.0e-4, "coulomb1": 1.5}
    truth = {p: truth_by_key[p.key] for p in params}
    cells = K.table_cells("5-5", laws=["ABS"], radii=[0.05, 0.15], loads=[0])
    gen = K.Evaluator(params, seed=5, serial=True, progress=False, log=lambda *_: None)
    meas = K.synthetic_values(gen, cells, truth, 1, 0.03, seed=6)
    ev = K.Evaluator(params, seed=4, serial=True, progress=False, log=lambda *_: None)
    res = K.fit(ev, cells, meas, n_screen=8, n_starts=1, max_nfev=6, delays=(1,), n_boot=50,
                log=lambda *_: None)
    for p in res["params"]:
        lo, hi = p["ci_jacobian"]
        t = truth_by_key[p["key"]]
        assert lo <= t <= hi, f"{p['key']}: true {t} outside the fitted interval [{lo}, {hi}] (fit {p['value']})"
        assert hi / lo < 5.0, f"{p['key']}: interval [{lo}, {hi}] too wide to test anything"


@pytest.mark.parametrize("stem", ["calibration", "calibration_wide"])
def test_document_is_the_rendering_of_the_committed_json(tmp_path, stem):
    """docs/calibration.md (the plausible-bounds fit, the twin) and docs/calibration_wide.md (the
    same fit to the physical limits) regenerate from their JSON byte for byte."""
    from fivebar.calibration_report import render
    data = json.loads((ROOT / "docs" / f"{stem}.json").read_text())
    doc = tmp_path / "docs" / f"{stem}.md"
    text = render(data, doc, tmp_path / "docs" / "figures" / stem)
    assert text == (ROOT / "docs" / f"{stem}.md").read_text(), \
        f"docs/{stem}.md is not the rendering of docs/{stem}.json: run scripts/calibrate.py --render"
    for t in data["predictions"]:
        assert (tmp_path / "docs" / "figures" / stem / f"calibration_{t}.png").stat().st_size > 1000


def _cosim_norms(tmp_path, argv) -> dict:
    """Runs scripts/cosim.py as a user does and computes the thesis's norms from the CSV it writes
    (17 significant digits: the doubles of the run)."""
    import subprocess

    import numpy as np

    from fivebar.loop import Result
    from fivebar.metrics import thesis_norms
    subprocess.run([sys.executable, str(SCRIPTS / "cosim.py"), *argv, "--out", str(tmp_path), "--stem", "twin",
                    "--no-plots", "--no-progress"], check=True, stdout=subprocess.DEVNULL)
    path = tmp_path / "twin.csv"
    cols = path.read_text().split("\n", 1)[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return thesis_norms(Result(t=data[:, 0], columns=cols[1:], data=data[:, 1:]))


@pytest.mark.parametrize("table,law,row", [("5-5", "ABS", "0.15/100"), ("5-7", "PD", "0.05/0")])
def test_twin_preset_reproduces_the_documented_cells(tmp_path, table, law, row):
    """scripts/cosim.py --twin gives the norms docs/calibration.json (and so docs/calibration.md)
    reports for the calibrated robot, bit for bit."""
    require_fmus()
    data = json.loads(JSON.read_text())
    cell = data["predictions"][table][f"{table}/{law}/{row}"]
    r, load = row.split("/")
    f = {"5-3": 0.05, "5-5": 0.1, "5-7": 0.2}[table]
    norms = _cosim_norms(tmp_path, ["--twin", "--controller", law, "--task", "circle", "--radius", r,
                                    "--frequency", str(f), "--load", load])
    got = [norms["norm_q1_deg"], norms["norm_q2_deg"]]
    assert got == cell["ours"], f"{table} {law} {row}: twin {got}, documented {cell['ours']}"
    # and the document shows these numbers
    assert f"{cell['ours'][0]:.3f}" in DOC.read_text()


def test_twin_parameter_set_carries_the_fitted_values():
    """ssp/parameters/twin.*.ssv hold the preset's values, with the GGL DAE as the plant (test_ssp checks
    they are regenerated)."""
    from fivebar.config import FORMULATIONS
    from fivebar.ssp import SSP_SRC, _ssv_values
    data = json.loads(JSON.read_text())
    # the set's plant is the GGL DAE, which runs every cell (an SSP master cannot rerun a cell the
    # reduced ODE stops)
    assert int(_ssv_values(SSP_SRC / "parameters" / "twin.robot.ssv")["formulation"]) == FORMULATIONS["ggl"]
    files = {"plant": "twin.robot.ssv", "motor": "twin.motor.ssv", "controller": "twin.controller_ABS.ssv"}
    for role, vals in data["twin"]["values"].items():
        got = _ssv_values(SSP_SRC / "parameters" / files[role]) if vals else {}
        for k, v in vals.items():
            assert math.isclose(float(got[k]), float(v), rel_tol=0, abs_tol=0), (role, k, got.get(k), v)
