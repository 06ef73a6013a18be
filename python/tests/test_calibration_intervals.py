"""Intervals of parameters the data do not identify: reported unbounded, without overflow, in the
fit's JSON and on the rendered page. The fit runs on a model whose norms do not depend on one of
its two parameters (no FMU), the path that raised OverflowError in math.exp before."""

import copy
import json
import math

import numpy as np

from fivebar import calibration as K
from fivebar.calibration_report import identified, render
from fivebar.fmu import ROOT


class NormsOfFrictionOnly(K.Evaluator):
    """A stand-in for the closed loop: each cell's norms are c_cell * coulomb1^0.5, whatever the
    noise is (the noise is not identified: its Jacobian column is zero)."""

    def batch(self, jobs, desc="runs", formulation=None):
        out = []
        for cells, vals, delay in jobs:
            f = {p.key: v for p, v in vals.items()}
            scale = math.sqrt(f["coulomb1"]) * (1.0 + 0.1 * delay)
            out.append({c.id: [scale * (1 + k), 2 * scale * (1 + k)] for k, c in enumerate(cells)})
        self.runs += sum(len(cells) for cells, _, _ in jobs)
        return out


def _fit():
    params = K.params_by_keys(["coulomb1@plant", "noise"])
    cells = K.table_cells("5-5", laws=["ABS", "PD"], radii=[0.05], loads=[0, 261])
    ev = NormsOfFrictionOnly(params, seed=3, serial=True, progress=False, log=lambda *_: None)
    truth = 0.8
    meas = {c.id: [math.sqrt(truth) * 1.1 * (1 + k) * (1 + 0.01 * (-1) ** k),
                   2 * math.sqrt(truth) * 1.1 * (1 + k)] for k, c in enumerate(cells)}
    return K.fit(ev, cells, meas, n_screen=2, n_starts=1, max_nfev=4, delays=(1,), n_boot=50, log=lambda *_: None)


def test_unidentified_parameter_is_unbounded_without_overflow():
    res = _fit()
    by = {p["key"]: p for p in res["params"]}
    noise, fc = by["noise"], by["coulomb1"]
    # the noise moves nothing: a null direction of the Jacobian, unbounded in both intervals
    assert res["n_unidentified"] == 1
    assert noise["ci_jacobian"] == [0.0, None] and noise["identified_jacobian"] is False
    assert noise["ci_bootstrap"] == [0.0, None] and noise["identified_bootstrap"] is False
    assert noise["sd_log"] is None
    # the friction is identified: a finite interval around the fit, narrower than its bounds
    lo, hi = fc["ci_jacobian"]
    assert fc["identified_jacobian"] and 0 < lo < fc["value"] < hi
    assert math.log(hi / lo) < math.log(fc["bounds"][1] / fc["bounds"][0])
    # strict JSON: no Infinity or NaN in the intervals
    json.dumps([p["ci_jacobian"] + p["ci_bootstrap"] for p in res["params"]], allow_nan=False)


def test_log_interval_rule():
    box = (1e-5, 0.05)
    # a huge sigma (what an unidentified parameter gives): exp(-4 + 1.96 * 1000) would overflow
    assert K.log_interval(-4 - 1960.0, -4 + 1960.0, box) == ([0.0, None], False)
    assert K.log_interval(float("-inf"), float("inf"), box) == ([0.0, None], False)
    assert K.log_interval(float("nan"), 1.0, box) == ([0.0, None], False)
    # wider than the bounds (ln(0.05/1e-5) = 8.5): unbounded; narrower: the exp of the ends
    assert K.log_interval(-10.0, -1.0, box)[1] is False
    ci, ok = K.log_interval(-5.0, -3.0, box)
    assert ok and ci == [math.exp(-5.0), math.exp(-3.0)]


def test_covariance_reports_the_parameters_of_a_null_direction():
    J = np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 3.0], [1.0, 2.0, 1.0]])  # col 2 = 2 col 1
    r = np.array([0.1, -0.2, 0.05, 0.0])
    cov, s2, sv, n_null, null = K.covariance(J, r, 3)
    assert n_null == 1 and list(null) == [True, True, False]
    assert cov[2, 2] > 0


def test_page_renders_unidentified_intervals_as_unbounded(tmp_path):
    """The fit table of the page: 'unbounded' for an unidentified parameter (the JSON's flag, or
    for a JSON written before the flag, the same rule applied to its stored interval), numbers
    otherwise."""
    data = json.loads((ROOT / "docs" / "calibration.json").read_text())
    d = copy.deepcopy(data)
    p0 = d["fit"]["params"][0]
    p0.update(ci_jacobian=[0.0, None], identified_jacobian=False, sd_log=None)
    text = render(d, tmp_path / "c.md", tmp_path / "figs")
    row = next(ln for ln in text.splitlines() if ln.startswith(f"| {p0['key']} |"))
    assert row.split("|")[4].strip() == "unbounded"
    for p in data["fit"]["params"]:
        row = next(ln for ln in text.splitlines() if ln.startswith(f"| {p['key']} |"))
        cells = [x.strip() for x in row.split("|")]
        for col, which in ((4, "jacobian"), (5, "bootstrap")):
            if p is data["fit"]["params"][0] and which == "jacobian":
                continue
            lo, hi = p[f"ci_{which}"]
            wide = not (lo > 0 and math.isfinite(hi)) or math.log(hi / lo) > math.log(p["bounds"][1] / p["bounds"][0])
            assert identified(p, which) is (not wide)
            assert (cells[col] == "unbounded") is wide, (p["key"], which, cells[col])
