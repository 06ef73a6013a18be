"""The package's documented API (docs/python.md): the own-FMU example runs and gives the run of
the workspace's loop bit for bit, FMUs without the loop's interface are refused, and variables
(names, types, units, start values, ranges) come from each FMU's modelDescription."""

import re
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from conftest import require_fmus
from fivebar import manifest
from fivebar.config import resolve, vector_names
from fivebar.fmu import FMU, FMUError, FMUPool, fmu_path
from fivebar.loop import ClosedLoop

DOC = manifest.workspace_root() / "docs" / "python.md"
M = manifest.load()


def doc_example(tag: str) -> str:
    text = DOC.read_text()
    m = re.search(rf"<!-- example: {re.escape(tag)} -->\n```python\n(.*?)```", text, re.S)
    assert m, f"docs/python.md has no example '{tag}'"
    return m.group(1)


def test_the_own_fmu_example_of_the_docs_runs_and_equals_the_workspace_loop(tmp_path, monkeypatch, capsys):
    require_fmus()
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(doc_example("own-fmus"), str(DOC), "exec"), ns)
    res = ns["res"]
    assert (tmp_path / "my_loop.csv").is_file()
    assert "max |q1d - q1|" in capsys.readouterr().out
    assert len(res.t) == 625 and res.meta["controller"] == "my PD"
    # the same run through ClosedLoop(law key) of the manifest: bit-identical
    law = next(k for k, v in M.controllers.items() if v == ns["ctrl"].name)
    pool = FMUPool()
    try:
        ref = ClosedLoop(law, pool).run({"controller": {"task": 2, "circle_r": 0.1, "circle_f": 0.2},
                                         "plant": {"load_mass": 0.1}}, duration=0.5)
    finally:
        pool.close()
    assert ref.columns == res.columns
    assert np.array_equal(ref.data, res.data)
    assert np.ptp(res.col("plant.q1")) > 1e-3  # it moved


def test_an_fmu_without_the_interface_is_refused_naming_what_it_lacks():
    require_fmus()
    plant = FMU(M.plant, "plant", instance_name="api-plant")
    motor = FMU(M.motor, "motor", instance_name="api-motor")
    ctrl = FMU(next(iter(M.controllers.values())), "controller", instance_name="api-ctrl")
    try:
        with pytest.raises(FMUError, match=rf"{M.motor} cannot be the controller of the loop: it declares no input 'q1'"):
            ClosedLoop.from_fmus(plant, motor, motor)
        with pytest.raises(FMUError, match=rf"{M.motor}.tau1 is a Real output; the plant of the loop needs a Real input"):
            ClosedLoop.from_fmus(motor, plant, ctrl)
        with pytest.raises(FMUError, match=rf"{M.plant}.q1 is a Real output; the controller of the loop needs a Real input"):
            ClosedLoop.from_fmus(plant, motor, plant)
        ClosedLoop.from_fmus(plant, motor, ctrl)  # the right wiring is accepted
    finally:
        for f in (plant, motor, ctrl):
            f.free()
    with pytest.raises(ValueError, match="controller must be one of"):
        ClosedLoop("XYZ")


def _md_by_elementtree(name: str) -> dict:
    """modelDescription.xml read with ElementTree (independently of fmpy): name -> fields."""
    with zipfile.ZipFile(fmu_path(name)) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for sv in root.iter("ScalarVariable"):
        t = sv[0]  # the type element: Real, Integer, Boolean, ...
        out[sv.get("name")] = {"vr": int(sv.get("valueReference")), "type": t.tag,
                               "causality": sv.get("causality", "local"), "start": t.get("start"),
                               "unit": t.get("unit"),
                               "min": None if t.get("min") is None else float(t.get("min")),
                               "max": None if t.get("max") is None else float(t.get("max"))}
    return out


@pytest.mark.parametrize("name", M.names())
def test_variables_come_from_the_model_description(name):
    require_fmus([name])
    want = _md_by_elementtree(name)
    f = FMU(name, M.role_of(name), instance_name=f"md-{name}")
    try:
        assert set(f.vars) == set(want)
        for n, w in want.items():
            v = f.var(n)
            got = {"vr": v.vr, "type": v.type, "causality": v.causality, "start": v.start, "unit": v.unit,
                   "min": v.min, "max": v.max}
            if w["start"] is not None and v.type == "Real":
                assert float(got.pop("start")) == float(w.pop("start")), n
            elif v.type == "Boolean" and w["start"] is not None:
                assert str(got.pop("start")).lower() == w.pop("start"), n
            assert got == w, n
    finally:
        f.free()


def test_options_and_vectors_map_to_the_declared_names_and_ranges_are_checked():
    require_fmus()
    pool = FMUPool()
    try:
        loop = ClosedLoop("ABS", pool)
        assert resolve(loop.ctrl, "controller", "radius") == "circle_r"
        assert loop.ctrl.var("circle_r").unit == "m"
        assert resolve(loop.plant, "plant", "load") == "load_mass"
        assert vector_names(loop.ctrl, "gamma", 10) == [f"gamma_{i}" for i in range(1, 11)]
        assert vector_names(loop.ctrl, "c", 4) == [f"c{i}" for i in range(1, 5)]
        with pytest.raises(FMUError, match="declares no vector 'c' of length 3"):
            vector_names(loop.ctrl, "c", 3)
        fv = loop.plant.var("formulation")
        assert (fv.min, fv.max) == (1.0, 3.0)
        with pytest.raises(FMUError, match=r"formulation = 4 is outside the declared range \[1.0, 3.0\]"):
            loop.plant.set_value("formulation", 4)
        lm = loop.plant.var("load_mass")
        with pytest.raises(FMUError, match=re.escape(f"load_mass = -0.1 kg is outside the declared range "
                                                     f"[{lm.min}, {lm.max}] kg")):
            loop.plant.set_value("load_mass", -0.1)
    finally:
        pool.close()


def test_no_script_edits_the_import_path():
    """Scripts, tests and benchmarks import the installed package; none edits sys.path or
    PYTHONPATH to find it."""
    root = manifest.workspace_root()
    edit = re.compile(r"sys\.path\.(insert|append|extend)|sys\.path\s*\+?=|PYTHONPATH")
    files = sorted(root.glob("scripts/**/*.py")) + sorted(root.glob("python/**/*.py")) + sorted(root.glob("bench/*.py"))
    assert len(files) > 20
    this = Path(__file__).resolve()  # holds the pattern itself
    bad = [str(p.relative_to(root)) for p in files if p.resolve() != this and edit.search(p.read_text())]
    assert not bad, f"these files edit the import path instead of importing the installed package fivebar: {bad}"
    # the pattern finds the edits the scripts made before the package was installable
    for line in ("sys.path.insert(0, str(Path(__file__).resolve().parent))", 'os.environ["PYTHONPATH"] = x'):
        assert edit.search(line), line
