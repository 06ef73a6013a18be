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
    """scripts/ssp.py run --engine fmpy: the package through fmpy's FMU2Slave with our Jacobi master
    that applies the initial values (fmpy's own simulate_ssp starts every connector at 0,
    docs/python.md): the run stays finite and assembled."""
    rep = ssp.run_fmpy(ssp_file, "ABS", "readme", duration=0.2)
    assert rep["finite"]
    assert rep["steps"] >= 250
    assert rep["max_phi_norm"] < 1e-6


@pytest.mark.parametrize("law", ["ABS", "PD"])
def test_fmpy_runner_is_libcosim_bit_for_bit_with_libcosim_time_points(ssp_file, law):
    """The fmpy runner and libcosim run the same algorithm: with libcosim's communication points
    (integer nanoseconds converted to seconds) every recorded signal is bit-identical; with
    t_k = k h they differ only by the plant integrator's rounding (<= 1e-12 rad in the delay mode
    of the package, tests/test_master_independence.py)."""
    a = ssp.run_libcosim(ssp_file, law, "readme", duration=0.5)
    b = ssp.run_fmpy(ssp_file, law, "readme", duration=0.5, libcosim_time=True)
    c = ssp.run_fmpy(ssp_file, law, "readme", duration=0.5)
    for k in a["signals"]:
        assert np.array_equal(a["signals"][k], b["signals"][k]), k
    d = max(float(np.max(np.abs(a["signals"][k] - c["signals"][k]))) for k in ("robot.q1", "robot.q2"))
    assert 0.0 < d <= 1e-12, d
