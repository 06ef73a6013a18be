"""The SSP package builds, validates against the SSP 1.0 schema and runs in libcosim."""

import zipfile

import numpy as np
import pytest

from conftest import require_fmus
from fivebar import manifest, ssp


@pytest.fixture(scope="module")
def ssp_file(tmp_path_factory):
    require_fmus()
    d = tmp_path_factory.mktemp("ssp")
    # parameter sets regenerated from the FMUs into a temporary folder (not into ssp/parameters)
    return ssp.build(d / "ClosedLoop.ssp", regenerate=True, params_dir=d / "parameters")


def test_committed_parameter_sets_are_current(ssp_file):
    """ssp/parameters (the package sources) equal what the current FMUs and cases produce."""
    fresh = ssp_file.parent / "parameters"
    committed = ssp.SSP_SRC / "parameters"
    names = sorted(p.name for p in fresh.glob("*.ssv"))
    assert names == sorted(p.name for p in committed.glob("*.ssv"))
    for n in names:
        assert (fresh / n).read_text() == (committed / n).read_text(), n


def test_ssp_is_valid_ssp_1_0(ssp_file):
    from lxml import etree
    from fmpy.ssp.ssd import validate_tree
    with zipfile.ZipFile(ssp_file) as z:
        names = z.namelist()
        for n in names:
            if n.endswith(".ssd"):
                validate_tree(etree.fromstring(z.read(n)), "SystemStructureDescription.xsd")
            elif n.endswith(".ssv"):
                validate_tree(etree.fromstring(z.read(n)), "SystemStructureParameterValues.xsd")
    assert "SystemStructure.ssd" in names
    assert {f"resources/{n}.fmu" for n in manifest.load().names()} <= set(names)
    assert sum(n.endswith(".ssv") for n in names) >= 10 * 6


def test_ssp_runs_in_libcosim_and_tracks(ssp_file):
    from fivebar.config import base_params
    from fivebar.loop import ClosedLoop
    rep = ssp.run_libcosim(ssp_file, "ABS", "readme", duration=2.0)
    assert rep["finite"] and rep["steps"] == 2500
    assert rep["max_phi_norm"] < 1e-6
    # it tracks: the RMS joint error is a small fraction of the reference's own excursion
    assert rep["tracking_ratio"] < 0.1
    # and it is the same system as the fmpy loop (Gauss-Seidel order): libcosim's fixed-step
    # algorithm exchanges all values after each step (Jacobi: one more sample of delay on the
    # motor and plant inputs), so the runs are close but not equal.
    loop = ClosedLoop("ABS")
    res = loop.run(base_params(loop, task="circle", radius=0.15, frequency=0.1, load_g=100), duration=2.0)
    q_end = np.array([res.col("plant.q1")[-1], res.col("plant.q2")[-1]])
    qd_exc = np.degrees(np.ptp(res.col("controller.q1d")))
    assert np.max(np.abs(np.degrees(np.array(rep["final_q"]) - q_end))) < 0.1 * qd_exc


@pytest.mark.parametrize("law", ["BS", "APD", "PD"])
def test_ssp_other_laws_run_in_libcosim(ssp_file, law):
    rep = ssp.run_libcosim(ssp_file, law, "ch5_circle_case1_100g", duration=0.5)
    assert rep["finite"] and rep["steps"] == 625


def test_ssp_runs_in_fmpy_simulate_ssp(ssp_file):
    """fmpy's SSP support runs the package (SystemStructure.ssd, ABS); its Jacobi master starts
    every connector at 0, so the first sample sees q = (0, 0): the run stays finite and assembled,
    but it does not track like the other engines in the first second (docs/python.md)."""
    rep = ssp.run_fmpy(ssp_file, "ABS", "readme", duration=0.2)
    assert rep["finite"]
    assert rep["steps"] >= 250
    assert rep["max_phi_norm"] < 1e-6
