"""One declaration line is the whole declaration of an FMU variable.

The test-only FMU `Demo` (tests/demo-fmu) is built twice: as it is, and with the feature `extra`,
whose only difference is one declaration line, the parameter `gain`. The line alone must give:
the variable in modelDescription.xml (next value reference, start value from the typed default,
unit, range, a new GUID, nothing else changed), a setter that reaches the typed configuration
(y = gain u + offset in a simulation), the Python options (names, types and ranges read from the
modelDescription: --param gain=..., range check) and an entry of an SSP parameter set."""

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from fmpy import simulate_fmu

from fivebar import manifest
from fivebar.config import apply_param_args
from fivebar.fmu import FMU, FMUError
from fivebar.ssp import _ssv

ROOT = manifest.workspace_root()
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
if not TARGET.is_absolute():
    TARGET = ROOT / TARGET

XML_OF = ("import ctypes, sys; so = ctypes.CDLL(sys.argv[1]); f = so.fivebar_model_text; "
          "f.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_char_p]; f.restype = ctypes.c_char_p; "
          "sys.stdout.write(f(2, 0, b'modelDescription.xml').decode())")


def build_demo(tmp: Path, extra: bool) -> Path:
    """Demo.fmu built with or without the one extra line; its XML asked from the library itself."""
    cmd = ["cargo", "build", "--release", "-q", "-p", "fmu-demo"] + (["--features", "extra"] if extra else [])
    subprocess.run(cmd, cwd=ROOT, check=True, env=dict(os.environ, CARGO_TARGET_DIR=str(TARGET)))
    so = tmp / ("extra" if extra else "plain") / "Demo.so"
    so.parent.mkdir(parents=True)
    shutil.copy(TARGET / "release" / "libfmu_demo.so", so)
    # in its own process: two libraries of the same soname must not meet in one
    xml = subprocess.run([sys.executable, "-c", XML_OF, str(so)], check=True, capture_output=True, text=True).stdout
    fmu = so.parent / "Demo.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", xml)
        z.write(so, "binaries/linux64/Demo.so")
    return fmu


def variables(fmu: Path) -> dict:
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for sv in root.iter("ScalarVariable"):
        typed = next(iter(sv))
        out[sv.get("name")] = {**sv.attrib, "type": typed.tag, **typed.attrib}
    return root.get("guid"), out


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("demo")
    return build_demo(tmp, False), build_demo(tmp, True)


def test_the_line_adds_exactly_one_variable_to_the_model_description(demo):
    plain, extra = demo
    g0, v0 = variables(plain)
    g1, v1 = variables(extra)
    assert set(v1) - set(v0) == {"gain"} and set(v0) <= set(v1)
    assert all(v1[k] == v0[k] for k in v0), "the line changed another variable"
    reals = [v for v in v0.values() if v["type"] == "Real"]
    g = v1["gain"]
    assert (g["type"], g["causality"], g["variability"], g["initial"]) == ("Real", "parameter", "fixed", "exact")
    assert int(g["valueReference"]) == len(reals), "the next Real value reference"
    assert (float(g["start"]), g["unit"], float(g["min"]), float(g["max"])) == (1.0, "1", 0.0, 100.0)
    assert g0 != g1, "the GUID must change with the interface"


def test_the_setter_reaches_the_typed_configuration(demo):
    _, extra = demo
    r = simulate_fmu(str(extra), stop_time=0.01, step_size=0.01, start_values={"gain": 3.0, "u": 2.0},
                     output=["y"])
    assert r["y"][-1] == 3.0 * 2.0 + 0.5
    r = simulate_fmu(str(extra), stop_time=0.01, step_size=0.01, start_values={"u": 2.0}, output=["y"])
    assert r["y"][-1] == 1.0 * 2.0 + 0.5


def test_the_python_options_and_the_ssp_parameter_set_know_it(demo):
    plain, extra = demo
    f = FMU("Demo", "plant", path=extra)

    class Loop:  # the part of ClosedLoop that apply_param_args uses
        by_role = {"plant": f}
        plant = motor = ctrl = f

    assert apply_param_args(Loop, {}, ["gain=2.5"]) == {"plant": {"gain": "2.5"}}
    assert "gain" in f.parameters and f.var("gain").unit == "1"
    with pytest.raises(FMUError, match=r"gain = 1000.0 1 is outside the declared range \[0.0, 100.0\] 1"):
        f.set_value("gain", 1000.0)
    assert '<ssv:Parameter name="gain"><ssv:Real value="2.5"/></ssv:Parameter>' in _ssv("demo", {"gain": 2.5}, f)
    # without the line the name is unknown to the options
    assert "gain" not in variables(plain)[1]
