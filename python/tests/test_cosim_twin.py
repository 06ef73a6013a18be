"""scripts/cosim.py as a user runs it: its defaults are the README case, and --twin runs the
circle that passes near the singular set (r = 0.2 m, f = 0.2 Hz, 100 g, Table 5-7) to the end,
with the GGL DAE where the calibration's reduced ODE stops, giving the calibration's documented
prediction of that cell."""

import json
import subprocess
import sys

import numpy as np

from conftest import SCRIPTS, require_fmus
from fivebar.fmu import ROOT
from fivebar.loop import H, Result
from fivebar.metrics import thesis_norms


def _cosim(tmp_path, *args):
    r = subprocess.run([sys.executable, str(SCRIPTS / "cosim.py"), *args, "--out", str(tmp_path), "--stem", "run",
                        "--no-plots", "--no-progress"], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    path = tmp_path / "run.csv"
    cols = path.read_text().split("\n", 1)[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return r.stdout, Result(t=data[:, 0], columns=cols[1:], data=data[:, 1:])


def test_defaults_are_the_readme_case(tmp_path):
    """No task option: ABS, circle r = 0.15 m, f = 0.1 Hz, 100 g (README.md, scripts/run), in what
    cosim.py prints and in the start values it gives the FMUs."""
    require_fmus()
    out, _ = _cosim(tmp_path, "--duration", "0.04", "--json")
    assert "[cosim] ABS circle r=0.15 m f=0.1 Hz, load 100 g, plant ggl" in out
    p = json.loads(out[out.index("\n{") + 1:])["params"]
    assert p["controller"]["circle_r"] == 0.15 and p["controller"]["circle_f"] == 0.1
    assert p["plant"]["load_mass"] == 0.1


def test_twin_runs_the_circle_near_the_singular_set_to_the_end(tmp_path):
    """The reduced ODE of the twin stops near the singular set on this circle (docs/calibration.md,
    † cells); cosim.py --twin says so and runs it with the GGL DAE to t = 1/f: one period, 6250
    samples, and the norms the calibration's predictions report for the cell, bit for bit."""
    require_fmus()
    out, res = _cosim(tmp_path, "--twin", "--controller", "ABS", "--task", "circle", "--radius", "0.2",
                      "--frequency", "0.2", "--load", "100")
    assert "the reduced ODE stopped at t = " in out and "plant ggl (the reduced ODE stopped at" in out
    assert len(res.t) == round(5.0 / H) and res.t[-1] == (round(5.0 / H) - 1) * H
    assert np.all(np.isfinite(res.data))
    cell = json.loads((ROOT / "docs" / "calibration.json").read_text())["predictions"]["5-7"]["5-7/ABS/0.2/100"]
    assert cell["formulation"] == "ggl"
    n = thesis_norms(res)
    assert [n["norm_q1_deg"], n["norm_q2_deg"]] == cell["ours"]


def test_fit_evaluator_runs_the_ggl_dae_where_the_reduced_ode_stops():
    """calibrate.py --ggl-where-ode-stops: the evaluator of the fit runs the cell again with the GGL
    DAE instead of counting it as failed, and gets the calibration's documented prediction."""
    require_fmus()
    from fivebar import calibration as K
    data = json.loads((ROOT / "docs" / "calibration.json").read_text())
    values = {K.param_of(p): p["value"] for p in data["fit"]["params"]}
    cell = next(c for c in K.table_cells("5-7", laws=["ABS"], radii=[0.2], loads=[100]))
    kw = dict(formulation="ode", seed=data["settings"]["seed"], serial=True, progress=False, log=lambda *_: None)
    plain = K.Evaluator(list(values), **kw)
    assert plain.batch([([cell], values, data["fit"]["delay"]["value"])])[0][cell.id] is None
    ev = K.Evaluator(list(values), ggl_where_ode_stops=True, **kw)
    got = ev.batch([([cell], values, data["fit"]["delay"]["value"])])[0][cell.id]
    assert ev.last_ggl == [{cell.id}]
    assert got == data["predictions"]["5-7"][cell.id]["ours"]
