"""The SSP package builds, validates against the SSP 1.0 schema and runs in libcosim."""

import glob
import tempfile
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


def test_parameter_sets_are_named_per_case(ssp_file):
    """Every parameter set is named after its case (the file parameters/<case>.<component>.ssv has
    name="<case>"), and each of the package's SSDs binds to its three components sets of one
    name: a master that applies one named set at initialization (Ecos) then applies the whole
    case, while libcosim applies each component's first binding whatever its name."""
    from lxml import etree
    ssv = "{http://ssp-standard.org/SSP1/SystemStructureParameterValues}"
    with zipfile.ZipFile(ssp_file) as z:
        names = {}
        for n in z.namelist():
            if n.startswith("parameters/") and n.endswith(".ssv"):
                root = etree.fromstring(z.read(n))
                assert root.tag == f"{ssv}ParameterSet"
                names[n] = root.get("name")
                assert names[n] == n[len("parameters/"):].split(".")[0], (n, names[n])
        d = ssp_file.parent / "extracted"
        z.extractall(d)
    for law, fname in ssp.LAW_SSD.items():
        comps, _ = ssp._read_ssd(d / fname)
        assert set(comps) == {"controller", "motor", "robot"}
        bound = {c: [names[b] for b in bindings] for c, (_, bindings) in comps.items()}
        assert all(len(b) == 1 for b in bound.values()), bound
        assert {b[0] for b in bound.values()} == {"readme"}, (law, bound)
        assert comps["controller"][1] == [f"parameters/readme.controller_{law}.ssv"]


def test_ssp_runs_in_ecos_for_another_case_as_our_jacobi_runner(ssp_file):
    """scripts/ssp.py run --engine ecos with a case other than the one SystemStructure.ssd binds:
    Ecos gets the package with SystemStructure.ssd bound to that case and applies the set of that
    name. It runs the algorithm of our fmpy SSP runner (Jacobi, t_k accumulated or k h: the same
    doubles at these 625 steps), so the two agree to 1e-12 rad (measured: bit for bit), and it
    tracks the case's own reference (the radius 0.05 m of ch5_circle_case1_100g, not the README's
    0.15 m)."""
    a = ssp.run_ecos(ssp_file, "ABS", "ch5_circle_case1_100g", duration=0.5)
    b = ssp.run_fmpy(ssp_file, "ABS", "ch5_circle_case1_100g", duration=0.5)
    assert a["steps"] == b["steps"] == 625 and a["finite"]
    assert a["source"].startswith("extracted package")
    d = max(float(np.max(np.abs(a["signals"][k] - b["signals"][k]))) for k in ("robot.q1", "robot.q2"))
    assert d <= 1e-12, d
    for k in ("controller.q1d", "controller.q2d"):
        assert np.array_equal(a["signals"][k], b["signals"][k]), k
    # straight from the package file; Ecos's unzipped copy of it goes with the run (ecospy 0.7.2
    # leaves it in the temporary directory, so the runner gives Ecos a TMPDIR of its own)
    before = set(glob.glob(f"{tempfile.gettempdir()}/ecos_*"))
    r = ssp.run_ecos(ssp_file, "ABS", "readme", duration=0.5)
    assert r["source"] == "package file"
    assert set(glob.glob(f"{tempfile.gettempdir()}/ecos_*")) <= before
    assert not np.array_equal(r["signals"]["controller.q1d"], a["signals"]["controller.q1d"])


def test_ssp_cli_runs_ecos_and_lists_the_valid_cases_for_an_unknown_one(ssp_file, capsys):
    assert ssp.main(["run", "--ssp", str(ssp_file), "--engine", "ecos", "--duration", "0.1"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("[ssp] ecos: ABS case readme, 125 steps") and "finite: True" in out
    assert ssp.main(["run", "--ssp", str(ssp_file), "--case", "foo"]) == 2
    err = capsys.readouterr().err
    assert "case 'foo' is not in" in err
    listed = err.split("the valid cases are ")[1].split(" (")[0].split(", ")
    assert listed == ssp.package_cases(ssp_file)
    assert {"readme", "ch5_square_100g", "ch4_circle_case1"} <= set(listed)


def test_ecos_runner_refuses_a_case_that_does_not_reach_every_component(ssp_file, tmp_path):
    """The package as it was before the sets were named per case: the controller's set named
    readme.controller_ABS. Ecos then applies the set "readme" to the motor and the robot only
    (the controller would run on its defaults); the runner reads Ecos's
    count of the components it applied the set to and refuses the run."""
    bad = tmp_path / "per_component.ssp"
    with zipfile.ZipFile(ssp_file) as zin, zipfile.ZipFile(bad, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "parameters/readme.controller_ABS.ssv":
                data = data.replace(b'name="readme"', b'name="readme.controller_ABS"')
            zout.writestr(item, data)
    with pytest.raises(RuntimeError, match="applied the parameter set 'readme' to 2 of the 3 components"):
        ssp.run_ecos(bad, "ABS", "readme", duration=0.01)


def test_ecos_wired_runner_reports_an_fmu_error_that_ecos_ignores():
    """Ecos does not check FMI statuses: a parameter the FMU refuses (L = -1 H, below its min)
    would leave a plausible run on the FMU's default. The runner finds the FMU's message in Ecos's
    log and raises it, naming the variable."""
    from fivebar.loop import ClosedLoop
    from fivebar.runner import case_params
    p = case_params(ClosedLoop("ABS"), dict(ssp.ssp_cases()["readme"], controller="ABS"))
    p["motor"]["L"] = -1.0
    with pytest.raises(RuntimeError, match=r"FMUs wired directly.*fmi2Error.*variable L is below its min"):
        ssp.run_ecos_wired("ABS", p, duration=0.01)
