#!/usr/bin/env python3
"""Drives one FMI 2.0 or FMI 3.0 co-simulation FMU for N communication steps through ctypes, with
the call pattern of the closed loop of fivebar.loop: set the inputs, get the outputs, doStep
(0.8 ms). The FMI version is read from the FMU's modelDescription.xml.
bench/performance.py runs it under callgrind at two N: the difference of the instruction counts
over the difference of N is the FMU's cost of one communication step (with the same few ctypes
calls for every build of the FMU). Only ctypes, zipfile and ElementTree, so that nothing else
varies between runs.

  .venv/bin/python bench/fmu_step.py path/to/Model.fmu N
"""

from __future__ import annotations

import ctypes as C
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

H = 0.0008
LOGGER = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p)


class Callbacks(C.Structure):
    _fields_ = [("logger", LOGGER), ("allocate", C.c_void_p), ("free", C.c_void_p),
                ("step_finished", C.c_void_p), ("env", C.c_void_p)]


def _log(env, name, status, category, message):
    if status > 1:
        print(f"[{name.decode()}] {message.decode()}", file=sys.stderr)


def main(argv=None) -> int:
    fmu, n = (argv or sys.argv[1:])[:2]
    n = int(n)
    with zipfile.ZipFile(fmu) as z, tempfile.TemporaryDirectory() as d:
        root = ET.fromstring(z.read("modelDescription.xml"))
        if root.get("fmiVersion", "").startswith("3"):
            return run_fmi3(z, root, Path(d), n)
        ident = root.find("CoSimulation").get("modelIdentifier")
        so = Path(d) / f"{ident}.so"
        so.write_bytes(z.read(f"binaries/linux64/{ident}.so"))
        lib = C.CDLL(str(so))
        svs = list(root.iter("ScalarVariable"))
        ins = [sv for sv in svs if sv.get("causality") == "input"]
        outs = [sv for sv in svs if sv.get("causality") == "output" and sv.find("Real") is not None]
        vi = (C.c_uint * len(ins))(*[int(sv.get("valueReference")) for sv in ins])
        vo = (C.c_uint * len(outs))(*[int(sv.get("valueReference")) for sv in outs])
        u = (C.c_double * len(ins))(*[float(sv.find("Real").get("start", "0")) for sv in ins])
        y = (C.c_double * len(outs))()
        cb = Callbacks(LOGGER(_log), None, None, None, None)
        lib.fmi2Instantiate.restype = C.c_void_p
        lib.fmi2Instantiate.argtypes = [C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.POINTER(Callbacks),
                                        C.c_int, C.c_int]
        c = C.c_void_p(lib.fmi2Instantiate(b"bench", 1, root.get("guid").encode(), b"", C.byref(cb), 0, 0))
        lib.fmi2DoStep.argtypes = [C.c_void_p, C.c_double, C.c_double, C.c_int]
        s = lib.fmi2SetupExperiment(c, 0, C.c_double(0.0), C.c_double(0.0), 0, C.c_double(0.0))
        s |= lib.fmi2EnterInitializationMode(c) | lib.fmi2ExitInitializationMode(c)
        for k in range(n):
            s |= lib.fmi2SetReal(c, vi, len(ins), u)
            s |= lib.fmi2GetReal(c, vo, len(outs), y)
            s |= lib.fmi2DoStep(c, k * H, H, 1)
            if s > 1:
                print(f"{ident}: an FMI call failed at step {k}", file=sys.stderr)
                return 1
        lib.fmi2Terminate(c)
        lib.fmi2FreeInstance(c)
    return 0


LOG3 = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)


def _log3(env, status, category, message):
    if status > 1:
        print(f"[fmi3] {message.decode()}", file=sys.stderr)


def run_fmi3(z: zipfile.ZipFile, root: ET.Element, d: Path, n: int) -> int:
    """The same call pattern through fmi3SetFloat64, fmi3GetFloat64 and fmi3DoStep."""
    ident = root.find("CoSimulation").get("modelIdentifier")
    so = d / f"{ident}.so"
    so.write_bytes(z.read(f"binaries/x86_64-linux/{ident}.so"))
    lib = C.CDLL(str(so))
    mvs = root.find("ModelVariables")
    ins = [v for v in mvs if v.tag == "Float64" and v.get("causality") == "input"]
    outs = [v for v in mvs if v.tag == "Float64" and v.get("causality") == "output"]
    vi = (C.c_uint * len(ins))(*[int(v.get("valueReference")) for v in ins])
    vo = (C.c_uint * len(outs))(*[int(v.get("valueReference")) for v in outs])
    u = (C.c_double * len(ins))(*[float(v.get("start", "0")) for v in ins])
    y = (C.c_double * len(outs))()
    log = LOG3(_log3)
    lib.fmi3InstantiateCoSimulation.restype = C.c_void_p
    lib.fmi3InstantiateCoSimulation.argtypes = [C.c_char_p, C.c_char_p, C.c_char_p, C.c_bool, C.c_bool, C.c_bool,
                                                C.c_bool, C.c_void_p, C.c_size_t, C.c_void_p, LOG3, C.c_void_p]
    c = C.c_void_p(lib.fmi3InstantiateCoSimulation(b"bench", root.get("instantiationToken").encode(), b"", False,
                                                   False, False, False, None, 0, None, log, None))
    lib.fmi3EnterInitializationMode.argtypes = [C.c_void_p, C.c_bool, C.c_double, C.c_double, C.c_bool, C.c_double]
    lib.fmi3DoStep.argtypes = [C.c_void_p, C.c_double, C.c_double, C.c_bool] + [C.c_void_p] * 4
    # Everything but the time is converted once, so that the Python side of a step costs what the
    # FMI 2.0 loop's does (fmi2SetReal and fmi2GetReal have no argtypes there either).
    flags = [C.c_bool() for _ in range(3)]
    last = C.c_double()
    refs = [C.byref(f) for f in flags] + [C.byref(last)]
    ni, no = C.c_size_t(len(ins)), C.c_size_t(len(outs))
    s = lib.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0) | lib.fmi3ExitInitializationMode(c)
    for k in range(n):
        s |= lib.fmi3SetFloat64(c, vi, ni, u, ni)
        s |= lib.fmi3GetFloat64(c, vo, no, y, no)
        s |= lib.fmi3DoStep(c, k * H, H, True, *refs)
        if s > 1:
            print(f"{ident}: an FMI 3.0 call failed at step {k}", file=sys.stderr)
            return 1
    lib.fmi3Terminate(c)
    lib.fmi3FreeInstance(c)
    return 0


if __name__ == "__main__":
    sys.exit(main())
