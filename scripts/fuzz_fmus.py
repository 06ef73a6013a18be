#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Seeded call-sequence fuzzer of the FMUs in target/fmu, FMI 2.0 (target/fmu/<Name>.fmu) and FMI 3.0
(target/fmu/fmi3/<Name>.fmu), through ctypes; the list of FMUs and their versions from the manifest
fmus.toml.

Each case is one seed, one FMU and one FMI version, run in its own process (so a crash or a hang is
seen as such): a random sequence of FMI calls in any order, with valid, wrong and extreme arguments
(unknown value references and references of the wrong type, NaN/Inf, 1e308, huge counts with short
arrays, negative and huge step sizes, skipped time, NULL output pointers, calls of interfaces the
FMU does not have) and with FMU states that are saved, serialized, corrupted (a changed byte, an
inserted byte, truncation, appended bytes) and restored; FMI 3.0 cases also try wrong
instantiations first (a wrong instantiation token, event mode, intermediate variables). A case fails
when

* the process crashes (signal or non-zero exit) or exceeds its timeout (a hang),
* fmi2GetReal / fmi3GetFloat64 returns OK with a NaN or infinite value (fmi3DoStep: OK with a
  non-finite lastSuccessfulTime),
* a call returns Warning, Discard, Error or Fatal without logging a message with that status while
  that status's log category is on (or returns a status that is none of these), or the FMU's last
  message (fivebar_fmi2_last_message / fivebar_fmi3_last_message) does not give that status and a
  reason, or a refused instantiation logs nothing,
* a message reaches the logger in a log category that is off (the instance is instantiated with
  loggingOn = true or false at random and its categories switched by fmiXSetDebugLogging; with
  logging off the logger must never be called),
* the call breaks the standard's state machine, followed state by state in a shadow of the
  instance's state (the tables of FMI 2.0 sections 3.2.3 and 4.2.4 and the FMI 3.0 lists of
  sections 2.3, 3.2 and 4.2, transcribed here in STATE_TABLES): a call the table does not allow
  in the shadow state returns anything but Error or its refusal does not name that state, a call
  it allows is refused by the state table, or after an Error the instance is not in the error
  state (FMI 2.0) / Terminated (FMI 3.0),
* a wrong instantiation gives an instance,
* a corrupted serialized state is accepted by fmi2DeSerializeFMUstate / fmi3DeserializeFMUState,
* a logged message reports a caught panic ("internal error (panic)").

Usage:
  scripts/fuzz_fmus.py [--cases N] [--seed S] [--steps K] [--timeout T] [--jobs J] [--fmi 2|3|both] [--fmu-dir DIR]
  scripts/fuzz_fmus.py --case SEED MODEL [--fmi 2|3]     (one case in this process; used by the driver)
The driver spreads the cases over the versions and the FMUs, prints the counts per version and FMU
and every failing case with the command that reproduces it.
"""
from __future__ import annotations

import argparse
import ctypes as C
import json
import math
import os
import random
import re
import struct
import subprocess
import sys
import tempfile
import time
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
from fivebar.manifest import load as load_manifest  # noqa: E402

MANIFEST = load_manifest()
MODELS = MANIFEST.names()
OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4


def models_for(fmi: int) -> list[str]:
    """The FMUs of the manifest built for FMI version `fmi`."""
    return [e.name for e in MANIFEST.entries if fmi in e.fmi]

# ---------------------------------------------------------------------------------------------
# The standards' state tables, transcribed independently of the FMUs (docs/fmi.md, "State machine")
# ---------------------------------------------------------------------------------------------

I, IM, SC, SF, T, E, EM, CT = ("instantiated", "initializationMode", "stepComplete", "stepFailed", "terminated",
                               "error", "eventMode", "continuousTimeMode")
ALL_STATES = {I, IM, SC, SF, T, E, EM, CT}
# FMI 3.0 names stepComplete stepMode; it has no stepFailed and no error state.
NAMES3 = {SC: "stepMode"}
OTHER3 = ["Float32", "Int8", "UInt8", "Int16", "UInt16", "UInt32", "UInt64", "Binary"]


def _table2(me: bool) -> dict[str, set]:
    """FMI 2.0: section 4.2.4 (co-simulation) or 3.2.3 (Model Exchange)."""
    if not me:
        get, set_ = {IM, SC, SF, T, E}, {I, IM, SC}
        t = {"fmi2SetupExperiment": {I}, "fmi2EnterInitializationMode": {I}, "fmi2ExitInitializationMode": {IM},
             "fmi2Terminate": {SC, SF}, "fmi2DoStep": {SC}, "fmi2CancelStep": set(),
             "fmi2SetRealInputDerivatives": {I, IM, SC}, "fmi2GetRealOutputDerivatives": {SC, SF, T, E},
             "fmi2GetDirectionalDerivative": get}
        for f in ["fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
                  "fmi2GetStringStatus"]:
            t[f] = {SC, SF, T}
        for f in ["fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString"]:
            t[f] = set_
    else:
        get = {IM, EM, CT, T, E}
        t = {"fmi2SetupExperiment": {I}, "fmi2EnterInitializationMode": {I}, "fmi2ExitInitializationMode": {IM},
             "fmi2Terminate": {EM, CT}, "fmi2SetReal": {I, IM, EM, CT}, "fmi2GetDirectionalDerivative": get,
             "fmi2EnterEventMode": {EM, CT}, "fmi2NewDiscreteStates": {EM}, "fmi2EnterContinuousTimeMode": {EM},
             "fmi2CompletedIntegratorStep": {CT}, "fmi2SetTime": {CT}, "fmi2SetContinuousStates": {CT},
             "fmi2GetEventIndicators": get, "fmi2GetContinuousStates": get, "fmi2GetDerivatives": get,
             "fmi2GetNominalsOfContinuousStates": {I} | get}
        for f in ["fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString"]:
            t[f] = {I, IM, EM}
        for f in ["fmi2DoStep", "fmi2CancelStep", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
                  "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
                  "fmi2GetStringStatus"]:
            t[f] = set()
    for f in ["fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString"]:
        t[f] = get
    for f in ["fmi2SetDebugLogging", "fmi2Reset", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
              "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate"]:
        t[f] = ALL_STATES
    return t


def _table3(me: bool) -> dict[str, set]:
    """FMI 3.0: the "Allowed Function Calls" lists (FMUStateSettable, Initialized, and the states)."""
    initialized = {SC, EM, CT}
    get = {I, IM, T} | initialized
    set_ = {I, IM} | initialized
    t = {"fmi3EnterInitializationMode": {I}, "fmi3ExitInitializationMode": {IM}, "fmi3Terminate": initialized,
         "fmi3GetClock": {EM}, "fmi3SetClock": {EM}, "fmi3GetDirectionalDerivative": {IM, T} | initialized,
         "fmi3GetAdjointDerivative": {IM, T} | initialized,
         "fmi3GetOutputDerivatives": set() if me else {SC, T}, "fmi3DoStep": set() if me else {SC},
         "fmi3EnterEventMode": {CT} if me else {SC}, "fmi3EnterStepMode": set() if me else {EM},
         "fmi3EnterConfigurationMode": {I, SC, EM}, "fmi3ExitConfigurationMode": set(),
         "fmi3EvaluateDiscreteStates": {EM}, "fmi3UpdateDiscreteStates": {EM},
         "fmi3GetIntervalDecimal": {IM, EM}, "fmi3SetIntervalDecimal": {IM}, "fmi3ActivateModelPartition": set()}
    me_only = {"fmi3EnterContinuousTimeMode": {EM}, "fmi3CompletedIntegratorStep": {CT}, "fmi3SetTime": {CT},
               "fmi3SetContinuousStates": {CT}, "fmi3GetContinuousStateDerivatives": {IM, EM, CT, T},
               "fmi3GetContinuousStates": {IM, EM, CT, T}, "fmi3GetEventIndicators": {IM, EM, CT, T},
               "fmi3GetNominalsOfContinuousStates": {IM, EM, CT, T},
               "fmi3GetNumberOfContinuousStates": {I, EM}, "fmi3GetNumberOfEventIndicators": {I, EM}}
    for f, states in me_only.items():
        t[f] = states if me else set()
    for ty in ["Float64", "Int32", "Int64", "Boolean", "String"] + OTHER3:
        t[f"fmi3Get{ty}"] = get
        t[f"fmi3Set{ty}"] = set_
    for f in ["fmi3SetDebugLogging", "fmi3Reset", "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState",
              "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState", "fmi3DeserializeFMUState"]:
        t[f] = ALL_STATES
    return t


# The functions that set variable values (their refusal names the variable, or the value reference
# that is wrong, rather than the state).
VALUE_SETTERS = {f"fmi2Set{t}" for t in ["Real", "Integer", "Boolean", "String"]} | {
    f"fmi3Set{t}" for t in ["Float64", "Int32", "Int64", "Boolean", "String"] + OTHER3}
STATE_TABLES = {(2, False): _table2(False), (2, True): _table2(True), (3, False): _table3(False),
                (3, True): _table3(True)}
# The log category of a status's messages; the debug categories.
STATUS_CATEGORY = {1: "logStatusWarning", 2: "logStatusDiscard", 3: "logStatusError", 4: "logStatusFatal"}
CATEGORIES = ["logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll"]

# ---------------------------------------------------------------------------------------------
# One FMU through ctypes
# ---------------------------------------------------------------------------------------------

LOGGER = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p)


class Callbacks(C.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", C.c_void_p), ("freeMemory", C.c_void_p),
                ("stepFinished", C.c_void_p), ("componentEnvironment", C.c_void_p)]


def unpack(fmu_dir: Path, cache: Path, model: str, fmi: int = 2) -> tuple[Path, dict]:
    """Extracts the binary (FMI 2.0: binaries/linux64/<model>.so, FMI 3.0:
    binaries/x86_64-linux/<model>.so) and reads the GUID / instantiation token and the variables."""
    if fmi == 3:
        return unpack3(fmu_dir, cache, model)
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as z:
        xml = z.read("modelDescription.xml").decode()
        so = extract_binary(z, cache, model, f"binaries/linux64/{model}.so", "fmi2")
    guid = re.search(r'guid="([^"]+)"', xml).group(1)
    variables = []
    for m in re.finditer(r'<ScalarVariable\s([^>]*)>\s*<(Real|Integer|Boolean|String)\s*([^>]*?)/?>', xml):
        attrs = dict(re.findall(r'(\w+)="([^"]*)"', m.group(1) + " " + m.group(3)))
        variables.append({"name": attrs["name"], "vr": int(attrs["valueReference"]), "type": m.group(2),
                          "causality": attrs.get("causality", "local"),
                          "min": float(attrs["min"]) if "min" in attrs else None,
                          "max": float(attrs["max"]) if "max" in attrs else None})
    # Model Exchange: the state derivatives (ModelStructure/Derivatives, 1-based indices of the
    # variables), the states they are the derivatives of, the number of event indicators.
    der_idx = [int(k) for k in re.findall(r'<Unknown index="(\d+)"',
                                          (re.search(r"<Derivatives>(.*?)</Derivatives>", xml, re.S) or [None, ""])[1])]
    state_idx = [int(k) for k in re.findall(r'derivative="(\d+)"', xml)]
    nz = re.search(r'numberOfEventIndicators="(\d+)"', xml)
    reals = [v for v in variables if v["type"] == "Real"]
    return so, {"guid": guid, "variables": variables, "model_exchange": "<ModelExchange" in xml,
                "derivatives": [variables[k - 1]["vr"] for k in der_idx],
                "states": [variables[k - 1]["vr"] for k in state_idx], "n_states": len(der_idx),
                "n_event_indicators": int(nz.group(1)) if nz else 0,
                "outputs": [v["vr"] for v in reals if v["causality"] == "output"],
                "inputs": [v["vr"] for v in reals if v["causality"] == "input"]}


def extract_binary(z: zipfile.ZipFile, cache: Path, model: str, member: str, tag: str) -> Path:
    """`member` of the open .fmu `z` as <cache>/<model>.<tag>.so (written once, atomically)."""
    so = cache / f"{model}.{tag}.so"
    if not so.exists():
        tmp = cache / f".{model}.{tag}.{os.getpid()}.so"
        tmp.write_bytes(z.read(member))
        tmp.rename(so)
    return so


def unpack3(fmu_dir: Path, cache: Path, model: str) -> tuple[Path, dict]:
    """The FMI 3.0 .fmu: binary, instantiation token, the variables by FMI 3.0 type (Float64,
    Int32, Enumeration, Boolean, ...) and whether it declares <ModelExchange>."""
    with zipfile.ZipFile(fmu_dir / "fmi3" / f"{model}.fmu") as z:
        xml = z.read("modelDescription.xml").decode()
        so = extract_binary(z, cache, model, f"binaries/x86_64-linux/{model}.so", "fmi3")
    token = re.search(r'instantiationToken="([^"]+)"', xml).group(1)
    body = xml[xml.index("<ModelVariables>"):xml.index("</ModelVariables>")]
    variables = []
    for m in re.finditer(r'<(Float64|Float32|Int64|Int32|Int16|Int8|UInt64|UInt32|UInt16|UInt8|Boolean|String|'
                         r'Binary|Clock|Enumeration)\s([^>]*?)/?>', body):
        attrs = dict(re.findall(r'(\w+)="([^"]*)"', m.group(2)))
        num = (lambda k: float(attrs[k]) if k in attrs else None)
        variables.append({"name": attrs["name"], "vr": int(attrs["valueReference"]), "type": m.group(1),
                          "causality": attrs.get("causality", "local"), "min": num("min"), "max": num("max")})
    ms = xml[xml.index("<ModelStructure"):] if "<ModelStructure" in xml else ""
    derivatives = [int(v) for v in re.findall(r'<ContinuousStateDerivative valueReference="(\d+)"', ms)]
    states = [int(v) for v in re.findall(r'derivative="(\d+)"', body)]
    floats = [v for v in variables if v["type"] == "Float64"]
    return so, {"guid": token, "variables": variables, "model_exchange": "<ModelExchange" in xml,
                "derivatives": derivatives, "states": states, "n_states": len(derivatives),
                "n_event_indicators": len(re.findall(r"<EventIndicator ", ms)),
                "outputs": [v["vr"] for v in floats if v["causality"] == "output"],
                "inputs": [v["vr"] for v in floats if v["causality"] == "input"]}


class Fmu:
    def __init__(self, so: Path, guid: str):
        self.lib = C.CDLL(str(so))
        self.messages: list[tuple[int, str, str]] = []
        self._cb = LOGGER(lambda env, name, status, cat, msg: self.messages.append(
            (status, (cat or b"").decode(), msg.decode(errors="replace"))))
        self.callbacks = Callbacks(self._cb, None, None, None, None)
        self.logging_on = True
        L = self.lib
        L.fivebar_fmi2_last_message.restype = C.c_char_p
        L.fivebar_fmi2_last_message.argtypes = [C.c_void_p, C.POINTER(C.c_int)]
        L.fmi2Instantiate.restype = C.c_void_p
        L.fmi2Instantiate.argtypes = [C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.POINTER(Callbacks), C.c_int, C.c_int]
        L.fmi2FreeInstance.argtypes = [C.c_void_p]
        for f in ["fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset",
                  "fmi2CancelStep"]:
            getattr(L, f).argtypes = [C.c_void_p]
        L.fmi2SetupExperiment.argtypes = [C.c_void_p, C.c_int, C.c_double, C.c_double, C.c_int, C.c_double]
        L.fmi2SetDebugLogging.argtypes = [C.c_void_p, C.c_int, C.c_size_t, C.POINTER(C.c_char_p)]
        for t, ct in [("Real", C.c_double), ("Integer", C.c_int), ("Boolean", C.c_int)]:
            getattr(L, f"fmi2Get{t}").argtypes = [C.c_void_p, C.POINTER(C.c_uint), C.c_size_t, C.POINTER(ct)]
            getattr(L, f"fmi2Set{t}").argtypes = [C.c_void_p, C.POINTER(C.c_uint), C.c_size_t, C.POINTER(ct)]
        L.fmi2SetString.argtypes = [C.c_void_p, C.POINTER(C.c_uint), C.c_size_t, C.POINTER(C.c_char_p)]
        L.fmi2DoStep.argtypes = [C.c_void_p, C.c_double, C.c_double, C.c_int]
        L.fmi2GetFMUstate.argtypes = [C.c_void_p, C.POINTER(C.c_void_p)]
        L.fmi2SetFMUstate.argtypes = [C.c_void_p, C.c_void_p]
        L.fmi2FreeFMUstate.argtypes = [C.c_void_p, C.POINTER(C.c_void_p)]
        L.fmi2SerializedFMUstateSize.argtypes = [C.c_void_p, C.c_void_p, C.POINTER(C.c_size_t)]
        L.fmi2SerializeFMUstate.argtypes = [C.c_void_p, C.c_void_p, C.c_char_p, C.c_size_t]
        L.fmi2DeSerializeFMUstate.argtypes = [C.c_void_p, C.c_char_p, C.c_size_t, C.POINTER(C.c_void_p)]
        for f, ct in [("fmi2GetStatus", C.c_int), ("fmi2GetRealStatus", C.c_double), ("fmi2GetIntegerStatus", C.c_int),
                      ("fmi2GetBooleanStatus", C.c_int), ("fmi2GetStringStatus", C.c_char_p)]:
            getattr(L, f).argtypes = [C.c_void_p, C.c_int, C.POINTER(ct)]
        self.guid = guid
        self.c = None

    def instantiate(self, guid: str | None = None) -> bool:
        self.c = self.lib.fmi2Instantiate(b"fuzz", 1, (guid or self.guid).encode(), None,
                                          C.byref(self.callbacks), 0, int(self.logging_on))
        return bool(self.c)

    def last_message(self) -> tuple[int, str]:
        st = C.c_int(-1)
        m = self.lib.fivebar_fmi2_last_message(self.c, C.byref(st))
        return st.value, (m or b"").decode(errors="replace")


class Base:
    """What the cases of both versions share: the seeded generators, the checks of every status
    and message, the mutations of serialized states and the run loop."""

    WEIGHTS: dict[str, int] = {}
    # The version's functions of the FMU state calls: get, size, serialize, free, deserialize.
    STATE_NAMES: dict[str, str] = {}

    # The FMI version and interface of the case (the column of STATE_TABLES).
    FMI = 2
    ME = False

    def __init__(self, fmu, info: dict, seed: int, steps: int):
        self.f, self.info, self.rng, self.steps = fmu, info, random.Random(seed), steps
        self.t = 0.0
        self.states: list[C.c_void_p] = []
        self.blobs: list[bytes] = []
        # The shadow phase each saved state and serialized blob was taken in.
        self.phases: list[str | None] = []
        self.blob_phases: list[str | None] = []
        self.failures: list[str] = []
        self.calls = 0
        self.mark = 0
        # Logging: loggingOn at random (mostly on, so that the messages are checked), the
        # categories as fmiXSetDebugLogging switches them.
        fmu.logging_on = self.rng.random() < 0.75
        self.enabled = {c: fmu.logging_on for c in CATEGORIES}
        # The shadow of the instance's state; None once it cannot be known (a corrupted state
        # accepted, which is a failure of its own).
        self.shadow: str | None = I
        self.table = STATE_TABLES[(self.FMI, self.ME)]

    # -- the shadow state machine ------------------------------------------------------------
    def state_name(self, state: str) -> str:
        return NAMES3.get(state, state) if self.FMI == 3 else state

    def after_error(self) -> str:
        return E if self.FMI == 2 else T

    def category_on(self, category: str) -> bool:
        return self.enabled.get(category, False) or self.enabled["logAll"]

    def transition(self, function: str, status: int):
        """The shadow state after `function` returned `status` (the generic transitions; saved
        states are restored by the calls that restore them)."""
        if self.shadow is None:
            return
        if status >= ERROR:
            self.shadow = self.after_error()
            return
        name = function[4:]
        if status == DISCARD:
            if name == "DoStep" and self.FMI == 2:
                self.shadow = SF
            return
        nxt = {"EnterInitializationMode": IM, "ExitInitializationMode": EM if self.ME else SC, "Terminate": T,
               "Reset": I, "EnterEventMode": EM, "EnterContinuousTimeMode": CT}.get(name)
        if nxt is not None:
            self.shadow = nxt

    def check_table(self, function: str, status: int, new: list, last: str | None):
        """The call against the standard's table in the shadow state."""
        if self.shadow is None or function not in self.table:
            return
        allowed = self.shadow in self.table[function]
        texts = [m for _, _, m in new] + ([last] if last else [])
        state = self.state_name(self.shadow)
        if allowed:
            if any(f"{function}: not allowed in state" in m for m in texts):
                self.failures.append(f"{function} is allowed in {state} but was refused: {texts[:2]}")
        else:
            if status != ERROR:
                self.failures.append(f"{function} is not allowed in {state} but returned {status}")
            # The value setters check the value references first; the others name the state.
            elif function not in VALUE_SETTERS and not any(f"{function}: not allowed in state {state}" in m
                                                           for m in texts):
                self.failures.append(f"{function} refused in {state} without naming the state: {texts[:2]}")

    # -- argument generators --------------------------------------------------------------
    def value(self, v: dict | None) -> float:
        r = self.rng.random()
        if r < 0.1:
            return self.rng.choice([float("nan"), float("inf"), -float("inf")])
        if r < 0.25:
            return self.rng.choice([1e308, -1e308, 1e300, 5e-324, -0.0, 2.0 ** 60])
        if v is not None and v["min"] is not None and v["max"] is not None and r < 0.8:
            lo, hi = v["min"], v["max"]
            # mostly near the start of the range, sometimes anywhere in it, sometimes at an edge
            u = self.rng.random()
            if u < 0.1:
                return self.rng.choice([lo, hi])
            span = min(hi - lo, 10.0) if u < 0.7 else hi - lo
            return lo + self.rng.random() * span
        return self.rng.uniform(-10, 10)

    # -- checks -----------------------------------------------------------------------------
    def st(self, function: str, status: int) -> int:
        """Checks one call: the messages logged since the previous call (in enabled categories
        only), a known status, the reason of a status other than OK (logged where its category is
        on, and the instance's last message in any case), the standard's state table in the
        shadow state; then moves the shadow."""
        new = self.f.messages[self.mark:]
        self.mark = len(self.f.messages)
        for s, cat, m in new:
            if not self.category_on(cat):
                self.failures.append(f"{function} logged in the category {cat}, which is off: {m[:120]}")
            if "without logging its reason" in m:
                self.failures.append(f"{function}: {m[:200]}")
        last = None
        if status not in (OK, WARNING, DISCARD, ERROR, FATAL):
            self.failures.append(f"{function} returned the unknown status {status}")
        elif status != OK:
            if self.category_on(STATUS_CATEGORY[status]) and not any(s == status for s, _, _ in new):
                got = "; ".join(m for _, _, m in new)[:200] or "nothing"
                self.failures.append(f"{function} returned status {status} without a message of that status (logged: {got})")
            lst, last = self.f.last_message()
            if lst != status or not last:
                self.failures.append(f"{function} returned {status}, the last message has status {lst}: {last[:120]!r}")
        self.check_table(function, status, new, last)
        self.transition(function, status)
        return status

    def set_debug_logging(self, function: str, on: bool, n: int, category: bytes | None, status: int):
        """The categories after a successful fmiXSetDebugLogging(on, n, [category])."""
        if status != OK:
            return
        if n == 0:
            self.enabled = {c: on for c in CATEGORIES}
        elif category is not None and category.decode() in self.enabled:
            self.enabled[category.decode()] = on

    def check_messages(self):
        for st, _, m in self.f.messages:
            if "internal error (panic)" in m:
                self.failures.append(f"panic caught: {m}")
        self.f.messages.clear()
        self.mark = 0

    def mutate(self, b: bytes) -> bytes:
        rng = self.rng
        kind = rng.choice(["flip", "flip", "insert", "truncate", "append", "double"])
        a = bytearray(b)
        if kind == "flip":
            k = rng.randrange(len(a))
            a[k] ^= rng.randrange(1, 256)
        elif kind == "insert":
            a.insert(rng.randrange(len(a)), rng.randrange(256))
        elif kind == "truncate":
            a = a[: rng.randrange(len(a))]
        elif kind == "append":
            a += bytes(rng.randrange(1, 9))
        else:
            # one double of the body replaced by an extreme or non-finite value
            k = rng.randrange(max(1, len(a) - 8))
            a[k:k + 8] = struct.pack("<d", rng.choice([float("nan"), -15.0, 1e308, float("inf")]))
            if bytes(a) == b:
                a[k] ^= 1
        return bytes(a)

    # -- the calls both versions make alike (STATE_NAMES: the version's functions) ---------------
    def call(self, function: str, *args) -> int:
        """`function` of the version on the instance with `args`, its status checked (st)."""
        return self.st(function, getattr(self.f.lib, function)(self.f.c, *args))

    def step_times(self) -> tuple[float, float]:
        """The communication point and step size of a step: mostly the next sample, sometimes a
        wrong time or a wrong, long or non-finite size."""
        rng = self.rng
        h = rng.choice([0.8e-3, 0.8e-3, 1e-3, 4e-3, 0.05, -1e-3, 0.0, float("nan"), 1e10, 7999.0])
        t = self.t if rng.random() > 0.1 else rng.choice([self.t + 1.0, -1.0, float("inf")])
        if h == 7999.0 or (h > 1.0 and rng.random() < 0.9):
            h = 0.8e-3  # long steps are rare: they take seconds on a controller
        return t, h

    def get_state(self):
        """Gets the FMU state and, when that works, its serialized bytes."""
        get, size_of, serialize = (self.STATE_NAMES[k] for k in ("get", "size", "serialize"))
        s = C.c_void_p()
        phase = self.shadow
        if self.call(get, C.byref(s)) == OK:
            self.states.append(s)
            self.phases.append(phase)
            size = C.c_size_t()
            if self.call(size_of, s, C.byref(size)) == OK:
                b = C.create_string_buffer(size.value)
                if self.call(serialize, s, b, size.value) == OK:
                    self.blobs.append(b.raw)
                    self.blob_phases.append(phase)

    def free_state(self):
        k = self.rng.randrange(len(self.states))
        s = self.states.pop(k)
        self.phases.pop(k)
        self.call(self.STATE_NAMES["free"], C.byref(s))

    def set_state(self, function: str, k: int | None):
        """Restores saved state k (None: a NULL state); the shadow takes its phase."""
        s = self.states[k] if k is not None else None
        if self.call(function, s) == OK and self.shadow is not None:
            self.shadow = self.phases[k] if k is not None else None

    def deserialize(self):
        """Restores saved bytes, mostly mutated (mutate): a corrupted state must be refused."""
        k = self.rng.randrange(len(self.blobs))
        b = self.blobs[k]
        corrupt = self.rng.random() < 0.7
        if corrupt:
            b = self.mutate(b)
        s = C.c_void_p()
        if self.call(self.STATE_NAMES["deserialize"], b, len(b), C.byref(s)) == OK:
            if corrupt and b != self.blobs[k]:
                self.failures.append(f"a corrupted serialized state ({len(b)} bytes) was accepted")
                self.shadow = None
            self.states.append(s)
            self.phases.append(self.blob_phases[k])

    # The states the case drives the instance back into after an error ends it, so that every
    # state of the table is visited (state by state), and the calls that get there.
    TARGETS = [I, IM, SC, SC, SC, T]

    def goto(self, target: str):
        """From wherever the instance is: reset, then into `target` through the standard's
        sequence (each call checked like every other)."""
        self.g_reset()
        if target == I:
            return
        self.g_enter()
        if target == IM:
            return
        self.g_exit()
        if target == CT:
            self.g_ct()
        if target == T:
            self.g_terminate()

    def run(self) -> dict:
        if not self.start():
            return {"failures": self.failures, "calls": self.calls}
        names, w = list(self.WEIGHTS), list(self.WEIGHTS.values())
        for _ in range(self.steps):
            self.mark = len(self.f.messages)
            if self.shadow in (E, T) and self.rng.random() < 0.6:
                self.goto(self.rng.choice(self.TARGETS))
                self.check_messages()
            self.do(self.rng.choices(names, w)[0])
            self.check_messages()
        self.check_reals()
        self.check_messages()
        self.finish()
        return {"failures": self.failures, "calls": self.calls}


class Case2(Base):
    """One seeded FMI 2.0 call sequence on one FMU."""

    FMI, ME = 2, False
    WEIGHTS = {"setReal": 10, "setInteger": 2, "setBoolean": 1, "setString": 1, "setDebugLogging": 1,
               "setup": 2, "enter": 4, "exit": 4, "terminate": 1, "reset": 1, "cancel": 1, "step": 14,
               "getReal": 8, "getState": 3, "setState": 3, "freeState": 1, "deserialize": 4, "status": 2}
    STATE_NAMES = {"get": "fmi2GetFMUstate", "size": "fmi2SerializedFMUstateSize", "serialize": "fmi2SerializeFMUstate",
                   "free": "fmi2FreeFMUstate", "deserialize": "fmi2DeSerializeFMUstate"}

    def __init__(self, fmu, info: dict, seed: int, steps: int):
        super().__init__(fmu, info, seed, steps)
        self.reals = [v for v in info["variables"] if v["type"] == "Real"]
        self.n_real = len(self.reals)

    def vrs(self, count: int) -> list[int]:
        out = []
        for _ in range(count):
            if self.rng.random() < 0.05:
                out.append(self.rng.choice([self.n_real, 9999, 2 ** 32 - 1]))
            else:
                out.append(self.rng.randrange(self.n_real))
        return out

    def check_reals(self):
        vr = (C.c_uint * self.n_real)(*range(self.n_real))
        v = (C.c_double * self.n_real)()
        st = self.st("fmi2GetReal", self.f.lib.fmi2GetReal(self.f.c, vr, self.n_real, v))
        if st == OK:
            bad = [(self.reals[k]["name"], v[k]) for k in range(self.n_real) if v[k] != v[k] or abs(v[k]) == float("inf")]
            if bad:
                self.failures.append(f"fmi2GetReal returned fmi2OK with non-finite values {bad[:3]}")

    # -- the calls ----------------------------------------------------------------------------
    def do(self, name: str):
        L, c, rng, st = self.f.lib, self.f.c, self.rng, self.st
        self.calls += 1
        if name == "setReal":
            n = rng.choice([1, 1, 2, 3])
            vr = self.vrs(n)
            vals = [self.value(self.reals[r] if r < self.n_real else None) for r in vr]
            nvr = n if rng.random() > 0.03 else rng.choice([2 ** 40, 2 ** 63])
            st("fmi2SetReal", L.fmi2SetReal(c, (C.c_uint * n)(*vr), nvr, (C.c_double * n)(*vals)))
        elif name == "setInteger":
            v = rng.choice([0, 1, 2, 3, 4, 9, -1, 2 ** 31 - 1])
            st("fmi2SetInteger", L.fmi2SetInteger(c, (C.c_uint * 1)(rng.choice([0, 0, 5])), 1, (C.c_int * 1)(v)))
        elif name == "setBoolean":
            st("fmi2SetBoolean", L.fmi2SetBoolean(c, (C.c_uint * 1)(rng.choice([0, 0, 3])), 1,
                                                  (C.c_int * 1)(rng.choice([0, 1, 7]))))
        elif name == "setString":
            st("fmi2SetString", L.fmi2SetString(c, (C.c_uint * 1)(0), rng.choice([1, 2 ** 40]), (C.c_char_p * 1)(b"x")))
        elif name == "setDebugLogging":
            cat = rng.choice([b"logAll", b"logEvents", b"logStatusError", b"logStatusWarning", b"nonsense"])
            on, n = rng.choice([0, 1, 1]), rng.choice([0, 1, 1, 2 ** 40])
            s = st("fmi2SetDebugLogging", L.fmi2SetDebugLogging(c, on, n, (C.c_char_p * 1)(cat)))
            self.set_debug_logging("fmi2SetDebugLogging", bool(on), n, cat, s)
        elif name == "setup":
            st("fmi2SetupExperiment", L.fmi2SetupExperiment(c, 0, 0.0, rng.choice([0.0, 0.0, 1.0, float("nan")]),
                                                            rng.choice([0, 1]), rng.choice([10.0, 0.5, -1.0])))
        elif name in ("enter", "exit", "terminate", "reset", "cancel"):
            f = {"enter": "fmi2EnterInitializationMode", "exit": "fmi2ExitInitializationMode",
                 "terminate": "fmi2Terminate", "reset": "fmi2Reset", "cancel": "fmi2CancelStep"}[name]
            if st(f, getattr(L, f)(c)) == OK and name in ("exit", "reset"):
                self.t = 0.0
        elif name == "step":
            t, h = self.step_times()
            if st("fmi2DoStep", L.fmi2DoStep(c, t, h, 1)) in (OK, WARNING):
                self.t = t + h
        elif name == "getReal":
            self.check_reals()
        elif name == "getState":
            self.get_state()
        elif name == "setState" and self.states:
            self.set_state("fmi2SetFMUstate", rng.randrange(len(self.states)))
        elif name == "freeState" and self.states:
            self.free_state()
        elif name == "deserialize" and self.blobs:
            self.deserialize()
        elif name == "status":
            kind = rng.choice([0, 1, 2, 3, 7])
            which = rng.choice(["fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
                                "fmi2GetStringStatus"])
            ct = {"fmi2GetRealStatus": C.c_double, "fmi2GetStringStatus": C.c_char_p}.get(which, C.c_int)
            st(which, getattr(L, which)(c, kind, C.byref(ct())))

    def start(self) -> bool:
        if not self.f.instantiate():
            self.failures.append("fmi2Instantiate returned NULL with the model's own GUID")
            return False
        return True

    # -- the calls of goto --------------------------------------------------------------------
    def g_reset(self):
        self.call("fmi2Reset")
        self.t = 0.0

    def g_enter(self):
        self.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
        self.call("fmi2EnterInitializationMode")

    def g_exit(self):
        self.call("fmi2ExitInitializationMode")

    def g_terminate(self):
        self.call("fmi2Terminate")

    def finish(self):
        for s in self.states:
            self.f.lib.fmi2FreeFMUstate(self.f.c, C.byref(s))
        self.f.lib.fmi2FreeInstance(self.f.c)


# ---------------------------------------------------------------------------------------------
# FMI 3.0
# ---------------------------------------------------------------------------------------------

LOG3 = C.CFUNCTYPE(None, C.c_void_p, C.c_int, C.c_char_p, C.c_char_p)
VP, SZ, D, B = C.c_void_p, C.c_size_t, C.c_double, C.c_bool
PVR = C.POINTER(C.c_uint)
# The FMI 3.0 types these FMUs have no variables of (each has its own get/set function).
OTHER_TYPES = [("Float32", C.c_float), ("Int8", C.c_int8), ("UInt8", C.c_uint8), ("Int16", C.c_int16),
               ("UInt16", C.c_uint16), ("UInt32", C.c_uint32), ("UInt64", C.c_uint64)]
# Functions of event mode, configuration mode, clocks and Model Exchange, each with arguments the
# call cannot misuse (arrays of FOUR elements, counts up to FOUR).
FOUR = 4
ARGTYPES3 = {
    "fmi3InstantiateCoSimulation": [C.c_char_p, C.c_char_p, C.c_char_p, B, B, B, B, PVR, SZ, VP, LOG3, VP],
    "fmi3InstantiateModelExchange": [C.c_char_p, C.c_char_p, C.c_char_p, B, B, VP, LOG3],
    "fmi3InstantiateScheduledExecution": [C.c_char_p, C.c_char_p, C.c_char_p, B, B, VP, LOG3, VP, VP, VP],
    "fmi3FreeInstance": [VP],
    "fmi3SetDebugLogging": [VP, B, SZ, C.POINTER(C.c_char_p)],
    "fmi3EnterInitializationMode": [VP, B, D, D, B, D],
    "fmi3GetFloat64": [VP, PVR, SZ, C.POINTER(D), SZ], "fmi3SetFloat64": [VP, PVR, SZ, C.POINTER(D), SZ],
    "fmi3GetInt32": [VP, PVR, SZ, C.POINTER(C.c_int32), SZ], "fmi3SetInt32": [VP, PVR, SZ, C.POINTER(C.c_int32), SZ],
    "fmi3GetInt64": [VP, PVR, SZ, C.POINTER(C.c_int64), SZ], "fmi3SetInt64": [VP, PVR, SZ, C.POINTER(C.c_int64), SZ],
    "fmi3GetBoolean": [VP, PVR, SZ, C.POINTER(C.c_uint8), SZ], "fmi3SetBoolean": [VP, PVR, SZ, C.POINTER(C.c_uint8), SZ],
    "fmi3GetString": [VP, PVR, SZ, C.POINTER(C.c_char_p), SZ], "fmi3SetString": [VP, PVR, SZ, C.POINTER(C.c_char_p), SZ],
    "fmi3GetBinary": [VP, PVR, SZ, C.POINTER(SZ), C.POINTER(VP), SZ],
    "fmi3SetBinary": [VP, PVR, SZ, C.POINTER(SZ), C.POINTER(VP), SZ],
    "fmi3GetClock": [VP, PVR, SZ, C.POINTER(C.c_uint8)], "fmi3SetClock": [VP, PVR, SZ, C.POINTER(C.c_uint8)],
    "fmi3DoStep": [VP, D, D, B, C.POINTER(B), C.POINTER(B), C.POINTER(B), C.POINTER(D)],
    "fmi3GetFMUState": [VP, C.POINTER(VP)], "fmi3SetFMUState": [VP, VP], "fmi3FreeFMUState": [VP, C.POINTER(VP)],
    "fmi3SerializedFMUStateSize": [VP, VP, C.POINTER(SZ)],
    "fmi3SerializeFMUState": [VP, VP, C.c_char_p, SZ],
    "fmi3DeserializeFMUState": [VP, C.c_char_p, SZ, C.POINTER(VP)],
    "fmi3GetDirectionalDerivative": [VP, PVR, SZ, PVR, SZ, C.POINTER(D), SZ, C.POINTER(D), SZ],
    "fmi3GetAdjointDerivative": [VP, PVR, SZ, PVR, SZ, C.POINTER(D), SZ, C.POINTER(D), SZ],
    "fmi3GetOutputDerivatives": [VP, PVR, SZ, C.POINTER(C.c_int32), C.POINTER(D), SZ],
    "fmi3UpdateDiscreteStates": [VP] + [C.POINTER(B)] * 5 + [C.POINTER(D)],
    "fmi3CompletedIntegratorStep": [VP, B, C.POINTER(B), C.POINTER(B)],
    "fmi3SetTime": [VP, D],
    "fmi3SetContinuousStates": [VP, C.POINTER(D), SZ],
    "fmi3GetContinuousStates": [VP, C.POINTER(D), SZ],
    "fmi3GetContinuousStateDerivatives": [VP, C.POINTER(D), SZ],
    "fmi3GetEventIndicators": [VP, C.POINTER(D), SZ],
    "fmi3GetNominalsOfContinuousStates": [VP, C.POINTER(D), SZ],
    "fmi3GetNumberOfContinuousStates": [VP, C.POINTER(SZ)],
    "fmi3GetNumberOfEventIndicators": [VP, C.POINTER(SZ)],
    "fmi3GetIntervalDecimal": [VP, PVR, SZ, C.POINTER(D), C.POINTER(C.c_int)],
    "fmi3SetIntervalDecimal": [VP, PVR, SZ, C.POINTER(D)],
    "fmi3ActivateModelPartition": [VP, C.c_uint, D],
}
for _t, _ct in OTHER_TYPES:
    ARGTYPES3[f"fmi3Get{_t}"] = [VP, PVR, SZ, C.POINTER(_ct), SZ]
    ARGTYPES3[f"fmi3Set{_t}"] = [VP, PVR, SZ, C.POINTER(_ct), SZ]
# Functions of one instance argument.
PLAIN3 = ["fmi3ExitInitializationMode", "fmi3EnterEventMode", "fmi3EnterStepMode", "fmi3EnterConfigurationMode",
          "fmi3ExitConfigurationMode", "fmi3EnterContinuousTimeMode", "fmi3EvaluateDiscreteStates", "fmi3Terminate",
          "fmi3Reset"]
for _f in PLAIN3:
    ARGTYPES3[_f] = [VP]


class Fmu3:
    def __init__(self, so: Path, token: str):
        self.lib = C.CDLL(str(so))
        self.messages: list[tuple[int, str, str]] = []
        self._cb = LOG3(lambda env, status, cat, msg: self.messages.append(
            (status, (cat or b"").decode(), msg.decode(errors="replace"))))
        self.logging_on = True
        self.lib.fivebar_fmi3_last_message.restype = C.c_char_p
        self.lib.fivebar_fmi3_last_message.argtypes = [C.c_void_p, C.POINTER(C.c_int)]
        for f, args in ARGTYPES3.items():
            fn = getattr(self.lib, f)
            fn.argtypes = args
            fn.restype = VP if f.startswith("fmi3Instantiate") else C.c_int
        self.lib.fmi3FreeInstance.restype = None
        self.token = token
        self.c = None

    def instantiate(self, token: str | None = None, name: bytes | None = b"fuzz", event_mode: bool = False,
                    n_required: int = 0) -> int | None:
        required = (C.c_uint * 1)(0)
        return self.lib.fmi3InstantiateCoSimulation(name, (token or self.token).encode(), None, False, self.logging_on,
                                                    event_mode, False, required, n_required, None, self._cb, None)

    def last_message(self) -> tuple[int, str]:
        st = C.c_int(-1)
        m = self.lib.fivebar_fmi3_last_message(self.c, C.byref(st))
        return st.value, (m or b"").decode(errors="replace")


class Case3(Base):
    """One seeded FMI 3.0 call sequence on one FMU."""

    FMI, ME = 3, False
    WEIGHTS = {"setFloat64": 10, "getFloat64": 8, "setInt64": 2, "getInt64": 1, "int32": 1, "setBoolean": 1,
               "getBoolean": 1, "string": 1, "otherType": 2, "setDebugLogging": 1, "enter": 4, "exit": 4,
               "terminate": 1, "reset": 1, "step": 14, "getState": 3, "setState": 3, "freeState": 1,
               "deserialize": 4, "serializeShort": 1, "refusedMode": 2, "derivatives": 1, "recover": 4, "nullArgs": 1}
    STATE_NAMES = {"get": "fmi3GetFMUState", "size": "fmi3SerializedFMUStateSize", "serialize": "fmi3SerializeFMUState",
                   "free": "fmi3FreeFMUState", "deserialize": "fmi3DeserializeFMUState"}

    def __init__(self, fmu: Fmu3, info: dict, seed: int, steps: int):
        super().__init__(fmu, info, seed, steps)
        by = {}
        for v in info["variables"]:
            by.setdefault(v["type"], []).append(v)
        self.floats = [v for v in by.get("Float64", []) if v["name"] != "time"]
        self.enums = by.get("Enumeration", [])
        self.ints = by.get("Int32", [])
        self.bools = by.get("Boolean", [])
        self.all_vrs = [v["vr"] for v in info["variables"]]
        self.n_vars = len(info["variables"])

    # -- argument generators ------------------------------------------------------------------
    def pick(self, pool: list[dict], count: int) -> list[int]:
        """Value references: mostly of `pool`, sometimes of another type, of no variable or time."""
        out = []
        for _ in range(count):
            r = self.rng.random()
            if r < 0.06 or not pool:
                out.append(self.rng.choice([9999, 10050, 20050, 30000, 40000, 2 ** 32 - 1]))
            elif r < 0.12:
                out.append(self.rng.choice(self.all_vrs))
            else:
                out.append(self.rng.choice(pool)["vr"])
        return out

    def counts(self, n: int) -> tuple[int, int]:
        """(nValueReferences, nValues) for arrays of n elements: mostly n and n, sometimes a
        mismatch or a huge count (which the FMU must refuse before it reads)."""
        r = self.rng.random()
        if r < 0.03:
            # beyond the bound of one call (2^24 elements): refused before the arrays are read
            big = self.rng.choice([2 ** 24 + 1, 2 ** 40, 2 ** 63, 2 ** 64 - 1])
            return big, self.rng.choice([n, big])
        if r < 0.06:
            return n, n + self.rng.choice([1, -1 if n > 0 else 2])
        return n, n

    def float_by_vr(self, vr: int) -> dict | None:
        return next((v for v in self.floats if v["vr"] == vr), None)

    # -- checks --------------------------------------------------------------------------------
    def check_reals(self):
        vrs = [v["vr"] for v in self.floats] + [40000]
        n = len(vrs)
        v = (C.c_double * n)()
        st = self.st("fmi3GetFloat64", self.f.lib.fmi3GetFloat64(self.f.c, (C.c_uint * n)(*vrs), n, v, n))
        if st == OK:
            names = [x["name"] for x in self.floats] + ["time"]
            bad = [(names[k], v[k]) for k in range(n) if not math.isfinite(v[k])]
            if bad:
                self.failures.append(f"fmi3GetFloat64 returned fmi3OK with non-finite values {bad[:3]}")

    # -- the calls ---------------------------------------------------------------------------------
    def do(self, name: str):
        L, c, rng, st = self.f.lib, self.f.c, self.rng, self.st
        self.calls += 1
        if name == "setFloat64":
            n = rng.choice([1, 1, 2, 3])
            vr = self.pick(self.floats, n)
            vals = [self.value(self.float_by_vr(r)) for r in vr]
            nvr, nv = self.counts(n)
            st("fmi3SetFloat64", L.fmi3SetFloat64(c, (C.c_uint * n)(*vr), nvr, (C.c_double * n)(*vals), nv))
        elif name == "getFloat64":
            if rng.random() < 0.5:
                self.check_reals()
            else:
                n = rng.choice([1, 2, 3])
                vr = self.pick(self.floats, n)
                nvr, nv = self.counts(n)
                out = (C.c_double * n)()
                s = st("fmi3GetFloat64", L.fmi3GetFloat64(c, (C.c_uint * n)(*vr), nvr, out, nv))
                if s == OK and not all(math.isfinite(x) for x in out):
                    self.failures.append(f"fmi3GetFloat64 of {vr} returned fmi3OK with {list(out)}")
        elif name in ("setInt64", "getInt64"):
            n = rng.choice([1, 1, 2])
            vr = self.pick(self.enums, n)
            nvr, nv = self.counts(n)
            if name == "setInt64":
                vals = [rng.choice([0, 1, 2, 3, 4, 5, 9, -1, 2 ** 31, 2 ** 40, -2 ** 63, 2 ** 63 - 1]) for _ in range(n)]
                st("fmi3SetInt64", L.fmi3SetInt64(c, (C.c_uint * n)(*vr), nvr, (C.c_int64 * n)(*vals), nv))
            else:
                st("fmi3GetInt64", L.fmi3GetInt64(c, (C.c_uint * n)(*vr), nvr, (C.c_int64 * n)(), nv))
        elif name == "int32":
            vr = self.pick(self.ints, 1)
            nvr, nv = self.counts(1)
            if rng.random() < 0.5:
                v = (C.c_int32 * 1)(rng.choice([0, 1, 3, 10, 11, -1, 2 ** 31 - 1]))
                st("fmi3SetInt32", L.fmi3SetInt32(c, (C.c_uint * 1)(*vr), nvr, v, nv))
            else:
                st("fmi3GetInt32", L.fmi3GetInt32(c, (C.c_uint * 1)(*vr), nvr, (C.c_int32 * 1)(), nv))
        elif name in ("setBoolean", "getBoolean"):
            vr = self.pick(self.bools, 1)
            nvr, nv = self.counts(1)
            if name == "setBoolean":
                v = (C.c_uint8 * 1)(rng.choice([0, 1, 7, 255]))
                st("fmi3SetBoolean", L.fmi3SetBoolean(c, (C.c_uint * 1)(*vr), nvr, v, nv))
            else:
                st("fmi3GetBoolean", L.fmi3GetBoolean(c, (C.c_uint * 1)(*vr), nvr, (C.c_uint8 * 1)(), nv))
        elif name == "string":
            vr = (C.c_uint * 1)(*self.pick([], 1)) if rng.random() < 0.5 else (C.c_uint * 1)(0)
            nvr, nv = self.counts(1)
            if rng.random() < 0.5:
                st("fmi3SetString", L.fmi3SetString(c, vr, nvr, (C.c_char_p * 1)(rng.choice([b"x", None])), nv))
            else:
                st("fmi3GetString", L.fmi3GetString(c, vr, nvr, (C.c_char_p * 1)(), nv))
        elif name == "otherType":
            vr = (C.c_uint * 1)(rng.choice(self.all_vrs + [9999]))
            nvr = rng.choice([0, 1, 1, 1, 2 ** 40, 2 ** 64 - 1])
            kind = rng.choice(["scalar", "scalar", "binary", "clock"])
            d = rng.choice(["Get", "Set"])
            if kind == "scalar":
                t, ct = rng.choice(OTHER_TYPES)
                f = f"fmi3{d}{t}"
                st(f, getattr(L, f)(c, vr, nvr, (ct * 1)(), min(nvr, 1)))
            elif kind == "binary":
                f = f"fmi3{d}Binary"
                st(f, getattr(L, f)(c, vr, nvr, (SZ * 1)(), (VP * 1)(), min(nvr, 1)))
            else:
                f = f"fmi3{d}Clock"
                st(f, getattr(L, f)(c, vr, nvr, (C.c_uint8 * 1)()))
        elif name == "setDebugLogging":
            cat = rng.choice([b"logAll", b"logEvents", b"logStatusError", b"logStatusWarning", b"nonsense", None])
            on, n = rng.choice([False, True, True]), rng.choice([0, 1, 1, 2 ** 40])
            s = st("fmi3SetDebugLogging", L.fmi3SetDebugLogging(c, on, n, (C.c_char_p * 1)(cat)))
            self.set_debug_logging("fmi3SetDebugLogging", on, n, cat, s)
        elif name == "enter":
            tol = rng.choice([1e-6, 0.0, -1.0, float("nan")])
            stop = rng.choice([10.0, 0.5, -1.0, float("nan"), float("inf")])
            start = rng.choice([0.0, 0.0, 0.0, 1.0, float("nan"), -1e308])
            if st("fmi3EnterInitializationMode", L.fmi3EnterInitializationMode(
                    c, rng.choice([False, True]), tol, start, rng.choice([False, True]), stop)) == OK:
                self.t = start
        elif name in ("exit", "terminate", "reset"):
            f = {"exit": "fmi3ExitInitializationMode", "terminate": "fmi3Terminate", "reset": "fmi3Reset"}[name]
            if st(f, getattr(L, f)(c)) == OK and name == "reset":
                self.t = 0.0
        elif name == "step":
            t, h = self.step_times()
            flags = [C.c_bool(), C.c_bool(), C.c_bool()]
            last = C.c_double(-12345.0)
            ptrs = [C.byref(x) for x in flags] + [C.byref(last)]
            if rng.random() < 0.04:
                ptrs[rng.randrange(4)] = None
            s = st("fmi3DoStep", L.fmi3DoStep(c, t, h, rng.choice([False, True]), *ptrs))
            if s in (OK, WARNING):
                self.t = t + h
                if not math.isfinite(last.value):
                    self.failures.append(f"fmi3DoStep returned {s} with lastSuccessfulTime = {last.value}")
        elif name == "getState":
            self.get_state()
        elif name == "serializeShort" and self.states:
            # A buffer shorter than the serialized size: refused, nothing written beyond it.
            s = rng.choice(self.states)
            size = C.c_size_t()
            if st("fmi3SerializedFMUStateSize", L.fmi3SerializedFMUStateSize(c, s, C.byref(size))) == OK:
                short = rng.randrange(size.value)
                b = C.create_string_buffer(short + 1)
                st("fmi3SerializeFMUState", L.fmi3SerializeFMUState(c, s, b, short))
        elif name == "setState" and self.states:
            k = rng.randrange(len(self.states) + 1)
            self.set_state("fmi3SetFMUState", k if k < len(self.states) else None)
        elif name == "freeState" and self.states:
            self.free_state()
        elif name == "deserialize" and self.blobs:
            self.deserialize()
        elif name == "refusedMode":
            f = rng.choice(PLAIN3[1:7] + ["fmi3SetTime", "fmi3GetContinuousStates", "fmi3GetNumberOfContinuousStates",
                                          "fmi3UpdateDiscreteStates", "fmi3GetIntervalDecimal",
                                          "fmi3ActivateModelPartition"])
            if f in PLAIN3:
                st(f, getattr(L, f)(c))
            elif f == "fmi3SetTime":
                st(f, L.fmi3SetTime(c, rng.choice([0.0, self.t, float("nan")])))
            elif f == "fmi3GetContinuousStates":
                st(f, L.fmi3GetContinuousStates(c, (C.c_double * FOUR)(), rng.randrange(FOUR + 1)))
            elif f == "fmi3GetNumberOfContinuousStates":
                st(f, L.fmi3GetNumberOfContinuousStates(c, C.byref(C.c_size_t())))
            elif f == "fmi3UpdateDiscreteStates":
                st(f, L.fmi3UpdateDiscreteStates(c, *[C.byref(C.c_bool()) for _ in range(5)], C.byref(C.c_double())))
            elif f == "fmi3GetIntervalDecimal":
                st(f, L.fmi3GetIntervalDecimal(c, (C.c_uint * 1)(0), 1, (C.c_double * 1)(), (C.c_int * 1)()))
            else:
                st(f, L.fmi3ActivateModelPartition(c, 0, 0.0))
        elif name == "nullArgs":
            # A NULL where the function writes or reads, with a length that says there is data.
            s0 = rng.choice(self.states) if self.states else C.c_void_p()
            f = rng.choice(["fmi3GetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize",
                            "fmi3SerializeFMUState", "fmi3DeserializeFMUState", "fmi3GetFloat64", "fmi3SetFloat64",
                            "fmi3SetDebugLogging", "fmi3GetInt64"])
            if f in ("fmi3GetFMUState", "fmi3FreeFMUState"):
                # (fmi3FreeFMUState of a NULL pointer to a state is refused, of a NULL state ignored)
                st(f, getattr(L, f)(c, None))
            elif f == "fmi3SerializedFMUStateSize":
                st(f, L.fmi3SerializedFMUStateSize(c, s0, None))
            elif f == "fmi3SerializeFMUState":
                st(f, L.fmi3SerializeFMUState(c, s0, None, rng.choice([0, 16, 4096])))
            elif f == "fmi3DeserializeFMUState":
                out = C.c_void_p()
                if st(f, L.fmi3DeserializeFMUState(c, None, rng.choice([0, 16]), rng.choice([C.byref(out), None]))) == OK:
                    self.failures.append("fmi3DeserializeFMUState accepted NULL bytes")
                    self.states.append(out)
                    self.phases.append(None)
            elif f in ("fmi3GetFloat64", "fmi3SetFloat64"):
                vr = (C.c_uint * 1)(0)
                st(f, getattr(L, f)(c, rng.choice([vr, None]), 1, None, 1))
            elif f == "fmi3GetInt64":
                st(f, L.fmi3GetInt64(c, None, 1, (C.c_int64 * 1)(), 1))
            else:
                st(f, L.fmi3SetDebugLogging(c, True, 1, None))
        elif name == "recover":
            # Back to stepping (most refusals leave the instance where it was, an fmi3Error of
            # the model puts it into the error state): reset, initialize with the start values
            # and the parameters set since, so that the sequence reaches stepMode often.
            if rng.random() < 0.5:
                st("fmi3Reset", L.fmi3Reset(c))
            if st("fmi3EnterInitializationMode", L.fmi3EnterInitializationMode(c, False, 0.0, 0.0, False, 0.0)) == OK:
                self.t = 0.0
            st("fmi3ExitInitializationMode", L.fmi3ExitInitializationMode(c))
        elif name == "derivatives":
            nu, nk = rng.choice([(1, 1), (2, 1), (0, 0), (1, 2)])
            unk = (C.c_uint * 2)(*self.pick(self.floats, 2))
            kn = (C.c_uint * 2)(*self.pick(self.floats, 2))
            seed = (C.c_double * 2)(*[self.value(None) for _ in range(2)])
            sens = (C.c_double * 2)()
            if rng.random() < 0.1:
                nu = rng.choice([2 ** 24 + 1, 2 ** 40])
            f = rng.choice(["fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative"])
            n_seed, n_sens = (nk, nu) if f == "fmi3GetDirectionalDerivative" else (nu, nk)
            st(f, getattr(L, f)(c, unk, nu, kn, nk, seed, min(n_seed, 2), sens, min(n_sens, 2)))

    def start(self) -> bool:
        """Wrong instantiations first (each refused with a message), then the right one."""
        rng, f = self.rng, self.f
        wrong = []
        if rng.random() < 0.3:
            wrong.append(("a wrong instantiation token", dict(token="{00000000-0000-0000-0000-000000000000}")))
        if rng.random() < 0.1:
            wrong.append(("another model's token", dict(token=rng.choice(self.info["other_tokens"] or ["x"]))))
        if rng.random() < 0.1:
            wrong.append(("eventModeUsed = true", dict(event_mode=True)))
        if rng.random() < 0.1:
            wrong.append(("nRequiredIntermediateVariables = 1", dict(n_required=1)))
        if rng.random() < 0.1:
            wrong.append(("instanceName = NULL", dict(name=None)))
        for what, kw in wrong:
            self.calls += 1
            before = len(f.messages)
            c = f.instantiate(**kw)
            if c:
                self.failures.append(f"fmi3InstantiateCoSimulation with {what} gave an instance")
                f.lib.fmi3FreeInstance(c)
            elif len(f.messages) == before:
                self.failures.append(f"fmi3InstantiateCoSimulation refused {what} without a message")
        for fn, has in [("fmi3InstantiateModelExchange", self.info["model_exchange"]),
                        ("fmi3InstantiateScheduledExecution", False)]:
            if has or rng.random() > 0.1:
                continue
            self.calls += 1
            before = len(f.messages)
            tok = self.f.token.encode()
            if fn == "fmi3InstantiateModelExchange":
                c = f.lib.fmi3InstantiateModelExchange(b"fuzz", tok, None, False, False, None, f._cb)
            else:
                c = f.lib.fmi3InstantiateScheduledExecution(b"fuzz", tok, None, False, False, None, f._cb, None, None,
                                                             None)
            if c:
                self.failures.append(f"{fn} gave an instance of an FMU without that interface")
                f.lib.fmi3FreeInstance(c)
            elif len(f.messages) == before:
                self.failures.append(f"{fn} refused without a message")
        self.check_messages()
        f.c = f.instantiate()
        if not f.c:
            self.failures.append("fmi3InstantiateCoSimulation returned NULL with the model's own token")
            return False
        return True

    def finish(self):
        for s in self.states:
            self.f.lib.fmi3FreeFMUState(self.f.c, C.byref(s))
        self.f.lib.fmi3FreeInstance(self.f.c)

    # -- the calls of goto --------------------------------------------------------------------
    def g_reset(self):
        self.call("fmi3Reset")
        self.t = 0.0

    def g_enter(self):
        self.call("fmi3EnterInitializationMode", False, 0.0, 0.0, False, 0.0)

    def g_exit(self):
        self.call("fmi3ExitInitializationMode")

    def g_terminate(self):
        self.call("fmi3Terminate")


class MeCase:
    """The Model Exchange part of a case, for both versions (mixed into Case2Me and Case3Me, which
    supply the calls of their version): the solver's calls (time, states, derivatives, event
    indicators, nominals, event and continuous-time mode, directional derivatives) with NaN/Inf/
    huge and unassemblable states, wrong array lengths and value references, NULL pointers, and
    the co-simulation sequence's get/set/state calls. Also checked: OK never comes with a
    non-finite derivative, event indicator, state or sensitivity."""

    ME_WEIGHTS = {"step": 1, "recover": 3, "setTime": 6, "setStates": 8, "getDerivatives": 8,
                  "getEventIndicators": 4, "getStates": 2, "getNominals": 1, "getNumberOf": 1, "completedStep": 3,
                  "enterEventMode": 2, "updateDiscrete": 2, "enterContinuous": 4, "directional": 6}
    # Set after instantiation and after reset: the defaults run too (the plant's Model Exchange
    # integrates the reduced ODE whatever formulation says, the motors with L = 0 hold their
    # currents between events: tests/tests/fmu_me.rs), and these make the sequences exercise the
    # armature dynamics of L > 0 and the formulation the plant's description logs.
    ME_SETUP = {"ParallelRobot": [("formulation", 3)], "DCMotors": [("L", 2e-3)]}

    # Supplied by Case2Me and Case3Me: ME_NAMES, the version's function of each call below;
    # ME_INT and ME_BOOL, the C types of its integer setter and of its flags; ME_N_VALUES, the
    # nValues argument of its setters (FMI 3.0 only); me_instantiate, me_enter_init, me_number_of,
    # me_update and me_directional, the calls whose arguments differ between the versions.
    ME_NAMES: dict[str, str] = {}
    TARGETS = [I, IM, EM, EM, CT, CT, CT, T]

    def g_enter(self):
        super().g_enter()
        self.me_setup()

    def g_ct(self):
        self.me_update(None)
        self.me_enter_ct()

    def __init__(self, fmu, info: dict, seed: int, steps: int, model: str = ""):
        super().__init__(fmu, info, seed, steps)
        self.me_init(info, model)

    def do(self, name: str):
        # the version's co-simulation calls (its WEIGHTS, but recover), the solver's otherwise
        if name in super().WEIGHTS and name != "recover":
            return super().do(name)
        return self.me_do(name)

    def me_init(self, info: dict, model: str):
        self.n_x, self.n_z = info["n_states"], info["n_event_indicators"]
        self.x = [0.0] * self.n_x
        vr = {v["name"]: v["vr"] for v in info["variables"]}
        self.setup = [(vr[n], x) for n, x in self.ME_SETUP.get(model, []) if n in vr]

    def array(self, n: int) -> tuple[C.Array, int]:
        """An output array of n doubles and the length passed: mostly n, sometimes another."""
        k = n if self.rng.random() > 0.08 else self.rng.choice([0, 1, n + 1, max(n - 1, 0)])
        return (C.c_double * max(n + 1, 1))(), k

    def finite_or_fail(self, function: str, status: int, values, k: int):
        if status == OK and not all(math.isfinite(values[i]) for i in range(k)):
            self.failures.append(f"{function} returned OK with {[values[i] for i in range(k)]}")

    # -- the calls both versions make alike ----------------------------------------------------------
    def me_call(self, op: str, *args) -> int:
        """The version's function ME_NAMES[op] on the instance with `args`, its status checked."""
        return self.call(self.ME_NAMES[op], *args)

    def me_free(self, c):
        getattr(self.f.lib, self.ME_NAMES["free"])(c)

    def me_setup(self):
        for vr, x in self.setup:
            op, ct = ("setInt", self.ME_INT) if isinstance(x, int) else ("setFloat", C.c_double)
            self.me_call(op, (C.c_uint * 1)(vr), 1, (ct * 1)(x), *self.ME_N_VALUES)

    def me_reset(self):
        return self.me_call("reset")

    def me_exit_init(self):
        return self.me_call("exit")

    def me_enter_ct(self):
        return self.me_call("ct")

    def me_enter_event(self):
        return self.me_call("event")

    def me_set_time(self, t: float):
        return self.me_call("time", t)

    def me_vector(self, op: str, arr, n: int):
        return self.me_call(op, arr, n)

    def me_completed(self, null: int | None):
        ptrs = [C.byref(self.ME_BOOL()), C.byref(self.ME_BOOL())]
        if null is not None:
            ptrs[null] = None
        return self.me_call("completed", self.rng.choice([False, True]), *ptrs)

    def me_do(self, name: str):
        rng = self.rng
        self.calls += 1
        if name == "recover":
            if rng.random() < 0.5:
                self.me_reset()
            if rng.random() < 0.9:
                self.me_setup()
            if self.me_enter_init() == OK:
                self.t = 0.0
            self.me_exit_init()
            self.me_update(None)
            self.me_enter_ct()
        elif name == "setTime":
            t = rng.choice([self.t + 1e-3, self.t + 1e-3, self.t + 0.1, self.t - 1e-3, 1e9, float("nan"),
                            float("inf"), -1e308])
            if self.me_set_time(t) == OK:
                self.t = t
        elif name == "setStates":
            r = rng.random()
            if r < 0.6:
                # a small move of the last states (mostly regular and assemblable)
                x = [v + rng.gauss(0.0, 0.05) for v in self.x]
            elif r < 0.8:
                x = [rng.uniform(-4.0, 4.0) for _ in self.x]
            else:
                x = [self.value(None) for _ in self.x]
            n = self.n_x if rng.random() > 0.08 else rng.choice([0, self.n_x + 1, max(self.n_x - 1, 0), 2 ** 40])
            if self.me_vector("set", (C.c_double * max(len(x), 1))(*x), n) == OK:
                self.x = x
        elif name in ("getDerivatives", "getEventIndicators", "getStates", "getNominals"):
            op, n = {"getDerivatives": ("der", self.n_x), "getEventIndicators": ("z", self.n_z),
                     "getStates": ("x", self.n_x), "getNominals": ("nominal", self.n_x)}[name]
            out, k = self.array(n)
            s = self.me_vector(op, out, k)
            self.finite_or_fail(self.ME_NAMES[op], s, out, k)
            if s == OK and op == "x":
                self.x = [out[i] for i in range(self.n_x)]
        elif name == "getNumberOf":
            self.me_number_of()
        elif name == "completedStep":
            self.me_completed(rng.randrange(2) if rng.random() < 0.05 else None)
        elif name == "enterEventMode":
            self.me_enter_event()
        elif name == "updateDiscrete":
            self.me_update(rng.randrange(6) if rng.random() < 0.05 else None)
        elif name == "enterContinuous":
            self.me_enter_ct()
        elif name == "directional":
            info = self.info
            nu, nk = rng.choice([(1, 1), (2, 2), (len(info["derivatives"]), self.n_x), (1, 3), (0, 0)])
            unk = [rng.choice(info["derivatives"] + info["outputs"]) for _ in range(nu)]
            kn = [rng.choice(info["states"] + info["inputs"]) for _ in range(nk)]
            wrong = [9999, 2 ** 32 - 1] + [v["vr"] for v in info["variables"]]
            if rng.random() < 0.15 and nu:
                unk[rng.randrange(nu)] = rng.choice(wrong)
            if rng.random() < 0.15 and nk:
                kn[rng.randrange(nk)] = rng.choice(wrong)
            seed = [self.value(None) if rng.random() < 0.1 else rng.uniform(-1, 1) for _ in range(nk)]
            n_u, n_s = nu, nk
            r = rng.random()
            if r < 0.05:
                n_u = rng.choice([2 ** 24 + 1, 2 ** 40, 2 ** 64 - 1])
            elif r < 0.1:
                n_s = nk + 1
            out = (C.c_double * max(nu, 1))()
            s = self.me_directional((C.c_uint * max(nu, 1))(*unk), n_u, (C.c_uint * max(nk, 1))(*kn), nk,
                                    (C.c_double * max(nk, 1))(*seed), n_s, out, nu)
            self.finite_or_fail(self.ME_NAMES["directional"], s, out, nu)

    def start(self) -> bool:
        f = self.f
        if self.rng.random() < 0.2:
            self.calls += 1
            before = len(f.messages)
            bad = self.me_instantiate("{00000000-0000-0000-0000-000000000000}")
            if bad:
                self.failures.append(f"{self.ME_NAMES['instantiate']} with a wrong token gave an instance")
                self.me_free(bad)
            elif len(f.messages) == before:
                self.failures.append(f"{self.ME_NAMES['instantiate']} refused a wrong token without a message")
        self.check_messages()
        f.c = self.me_instantiate(f.guid if hasattr(f, "guid") else f.token)
        if not f.c:
            self.failures.append(f"{self.ME_NAMES['instantiate']} (Model Exchange) returned NULL with the model's own token")
            return False
        if self.rng.random() < 0.9:
            self.me_setup()
            self.check_messages()
        return True


class Case3Me(MeCase, Case3):
    """One seeded FMI 3.0 call sequence on a Model Exchange instance (the FMUs whose description
    has <ModelExchange>)."""

    FMI, ME = 3, True
    WEIGHTS = {**Case3.WEIGHTS, **MeCase.ME_WEIGHTS}
    ME_NAMES = {"set": "fmi3SetContinuousStates", "der": "fmi3GetContinuousStateDerivatives",
                "z": "fmi3GetEventIndicators", "x": "fmi3GetContinuousStates",
                "nominal": "fmi3GetNominalsOfContinuousStates", "directional": "fmi3GetDirectionalDerivative",
                "instantiate": "fmi3InstantiateModelExchange", "free": "fmi3FreeInstance", "reset": "fmi3Reset",
                "exit": "fmi3ExitInitializationMode", "ct": "fmi3EnterContinuousTimeMode",
                "event": "fmi3EnterEventMode", "time": "fmi3SetTime", "completed": "fmi3CompletedIntegratorStep",
                "setInt": "fmi3SetInt64", "setFloat": "fmi3SetFloat64"}
    ME_INT, ME_BOOL, ME_N_VALUES = C.c_int64, C.c_bool, (1,)

    # -- the calls of FMI 3.0 --------------------------------------------------------------------
    def me_instantiate(self, token: str):
        return self.f.lib.fmi3InstantiateModelExchange(b"fuzz", token.encode(), None, False, self.f.logging_on, None,
                                                       self.f._cb)

    def me_enter_init(self):
        return self.st("fmi3EnterInitializationMode",
                       self.f.lib.fmi3EnterInitializationMode(self.f.c, False, 0.0, 0.0, False, 0.0))

    def me_number_of(self):
        n = C.c_size_t(12345)
        f, want = self.rng.choice([("fmi3GetNumberOfContinuousStates", self.n_x),
                                   ("fmi3GetNumberOfEventIndicators", self.n_z)])
        ptr = C.byref(n) if self.rng.random() > 0.05 else None
        if self.st(f, getattr(self.f.lib, f)(self.f.c, ptr)) == OK and n.value != want:
            self.failures.append(f"{f} returned {n.value}, the description says {want}")

    def me_update(self, null: int | None):
        flags = [C.c_bool() for _ in range(5)]
        ptrs = [C.byref(b) for b in flags] + [C.byref(C.c_double())]
        if null is not None:
            ptrs[null] = None
        return self.st("fmi3UpdateDiscreteStates", self.f.lib.fmi3UpdateDiscreteStates(self.f.c, *ptrs))

    def me_directional(self, unk, n_u, kn, n_k, seed, n_s, out, n_o):
        return self.me_call("directional", unk, n_u, kn, n_k, seed, n_s, out, n_o)


class EventInfo2(C.Structure):
    _fields_ = [("newDiscreteStatesNeeded", C.c_int), ("terminateSimulation", C.c_int),
                ("nominalsOfContinuousStatesChanged", C.c_int), ("valuesOfContinuousStatesChanged", C.c_int),
                ("nextEventTimeDefined", C.c_int), ("nextEventTime", C.c_double)]


ME_ARGTYPES2 = {
    "fmi2SetTime": [C.c_void_p, C.c_double],
    "fmi2SetContinuousStates": [C.c_void_p, C.POINTER(C.c_double), C.c_size_t],
    "fmi2GetDerivatives": [C.c_void_p, C.POINTER(C.c_double), C.c_size_t],
    "fmi2GetEventIndicators": [C.c_void_p, C.POINTER(C.c_double), C.c_size_t],
    "fmi2GetContinuousStates": [C.c_void_p, C.POINTER(C.c_double), C.c_size_t],
    "fmi2GetNominalsOfContinuousStates": [C.c_void_p, C.POINTER(C.c_double), C.c_size_t],
    "fmi2CompletedIntegratorStep": [C.c_void_p, C.c_int, C.POINTER(C.c_int), C.POINTER(C.c_int)],
    "fmi2NewDiscreteStates": [C.c_void_p, C.POINTER(EventInfo2)],
    "fmi2EnterEventMode": [C.c_void_p],
    "fmi2EnterContinuousTimeMode": [C.c_void_p],
    "fmi2GetDirectionalDerivative": [C.c_void_p, C.POINTER(C.c_uint), C.c_size_t, C.POINTER(C.c_uint), C.c_size_t,
                                     C.POINTER(C.c_double), C.POINTER(C.c_double)],
}


class Case2Me(MeCase, Case2):
    """One seeded FMI 2.0 call sequence on a Model Exchange instance (fmi2Instantiate with
    fmi2ModelExchange) of the FMUs whose description has <ModelExchange>."""

    FMI, ME = 2, True
    WEIGHTS = {**Case2.WEIGHTS, **MeCase.ME_WEIGHTS}
    ME_NAMES = {"set": "fmi2SetContinuousStates", "der": "fmi2GetDerivatives", "z": "fmi2GetEventIndicators",
                "x": "fmi2GetContinuousStates", "nominal": "fmi2GetNominalsOfContinuousStates",
                "directional": "fmi2GetDirectionalDerivative", "instantiate": "fmi2Instantiate",
                "free": "fmi2FreeInstance", "reset": "fmi2Reset", "exit": "fmi2ExitInitializationMode",
                "ct": "fmi2EnterContinuousTimeMode", "event": "fmi2EnterEventMode", "time": "fmi2SetTime",
                "completed": "fmi2CompletedIntegratorStep", "setInt": "fmi2SetInteger", "setFloat": "fmi2SetReal"}
    # FMI 2.0's setters have no nValues argument; its fmi2Integer and fmi2Boolean are C ints
    ME_INT, ME_BOOL, ME_N_VALUES = C.c_int, C.c_int, ()

    def __init__(self, fmu: Fmu, info: dict, seed: int, steps: int, model: str = ""):
        super().__init__(fmu, info, seed, steps, model)
        for f, args in ME_ARGTYPES2.items():
            getattr(fmu.lib, f).argtypes = args

    # -- the calls of FMI 2.0 ----------------------------------------------------------------------
    def me_instantiate(self, guid: str):
        return self.f.lib.fmi2Instantiate(b"fuzz", 0, guid.encode(), None, C.byref(self.f.callbacks), 0,
                                          int(self.f.logging_on))

    def me_enter_init(self):
        L, c = self.f.lib, self.f.c
        self.st("fmi2SetupExperiment", L.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0))
        return self.st("fmi2EnterInitializationMode", L.fmi2EnterInitializationMode(c))

    def me_number_of(self):
        # FMI 2.0 has no such functions: the counts are in the description; read the states.
        out, _ = self.array(self.n_x)
        self.finite_or_fail("fmi2GetContinuousStates", self.me_vector("x", out, self.n_x), out, self.n_x)

    def me_update(self, null: int | None):
        info = EventInfo2()
        return self.st("fmi2NewDiscreteStates",
                       self.f.lib.fmi2NewDiscreteStates(self.f.c, None if null is not None else C.byref(info)))

    def me_directional(self, unk, n_u, kn, n_k, seed, n_s, out, n_o):
        # fmi2GetDirectionalDerivative has no separate lengths of seed and sensitivity
        return self.me_call("directional", unk, n_u, kn, n_k, seed, out)


# ---------------------------------------------------------------------------------------------
# Driver: one process per case
# ---------------------------------------------------------------------------------------------

def run_case(seed: int, model: str, steps: int, fmu_dir: Path, cache: Path, fmi: int = 2, me: bool = False) -> dict:
    so, info = unpack(fmu_dir, cache, model, fmi)
    if fmi == 2:
        if me:
            return Case2Me(Fmu(so, info["guid"]), info, seed, steps, model).run()
        return Case2(Fmu(so, info["guid"]), info, seed, steps).run()
    # the tokens of the other FMI 3.0 models (the plant's library serves the motors too)
    info["other_tokens"] = [unpack(fmu_dir, cache, m, 3)[1]["guid"] for m in models_for(3) if m != model]
    if me:
        return Case3Me(Fmu3(so, info["guid"]), info, seed, steps, model).run()
    return Case3(Fmu3(so, info["guid"]), info, seed, steps).run()


# The kinds of case: co-simulation and Model Exchange of each version.
KINDS = {"2": (2, False), "2-ME": (2, True), "3": (3, False), "3-ME": (3, True)}


def child(args, seed: int, model: str, kind: str, cache: Path) -> dict:
    fmi, me = KINDS[kind]
    cmd = [sys.executable, __file__, "--case", str(seed), model, "--fmi", str(fmi), "--steps", str(args.steps),
           "--fmu-dir", str(args.fmu_dir), "--cache", str(cache)] + (["--me"] if me else [])
    t0 = time.time()
    out = {"seed": seed, "model": model, "kind": kind}
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        return {**out, "result": "hang", "failures": [f"no result within {args.timeout} s"]}
    out["seconds"] = time.time() - t0
    if p.returncode != 0:
        lines = p.stderr.strip().splitlines() or [""]
        why = next((ln for ln in lines if re.search(r"memory allocation|panicked|fatal|Segmentation|abort", ln, re.I)),
                   lines[-1])
        out.update(result="crash", failures=[f"exit code {p.returncode}: {why.strip()[:300]}"])
        return out
    r = json.loads(p.stdout.strip().splitlines()[-1])
    out.update(result="fail" if r["failures"] else "ok", failures=r["failures"], calls=r["calls"])
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", nargs=2, metavar=("SEED", "MODEL"))
    ap.add_argument("--cases", type=int, default=120, help="number of cases (spread over the versions and the FMUs)")
    ap.add_argument("--seed", type=int, default=1, help="first seed")
    ap.add_argument("--steps", type=int, default=60, help="calls per case")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per case before it counts as a hang")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--fmi", choices=["2", "3", "both"], default="both",
                    help="FMI version of the cases (--case: 2 or 3; default both, alternating)")
    ap.add_argument("--me", action="store_true", help="with --case: a Model Exchange instance")
    ap.add_argument("--fmu-dir", type=Path, default=ROOT / "target" / "fmu")
    ap.add_argument("--cache", type=Path, default=None)
    args = ap.parse_args()
    if args.case:
        if args.fmi == "both":
            ap.error("--case needs --fmi 2 or --fmi 3")
        cache = args.cache or Path(tempfile.mkdtemp(prefix="fivebar-fuzz-"))
        r = run_case(int(args.case[0]), args.case[1], args.steps, args.fmu_dir, cache, int(args.fmi), args.me)
        print(json.dumps(r))
        return 0
    versions = [2, 3] if args.fmi == "both" else [int(args.fmi)]
    path = {2: lambda m: args.fmu_dir / f"{m}.fmu", 3: lambda m: args.fmu_dir / "fmi3" / f"{m}.fmu"}
    missing = [str(path[v](m)) for v in versions for m in models_for(v) if not path[v](m).exists()]
    if missing:
        print(f"[fuzz] missing {', '.join(missing)}: run scripts/build-fmus", file=sys.stderr)
        return 2
    cache = Path(tempfile.mkdtemp(prefix="fivebar-fuzz-"))
    # (kind, model) in turn: each version's co-simulation FMUs, and for FMI 3.0 the Model Exchange
    # interface of the FMUs that have one; case k takes version k mod #versions, then its targets
    # in turn.
    per_version: dict[int, list[tuple[str, str]]] = {}
    for v in versions:
        per_version[v] = [(str(v), m) for m in models_for(v)]
        per_version[v] += [(f"{v}-ME", m) for m in models_for(v) if unpack(args.fmu_dir, cache, m, v)[1]["model_exchange"]]
        for _, m in per_version[v]:
            unpack(args.fmu_dir, cache, m, v)
    jobs = []
    for k in range(args.cases):
        ts = per_version[versions[k % len(versions)]]
        kind, m = ts[(k // len(versions)) % len(ts)]
        jobs.append((args.seed + k, m, kind))
    t0 = time.time()
    with ThreadPoolExecutor(args.jobs) as ex:
        results = list(ex.map(lambda j: child(args, j[0], j[1], j[2], cache), jobs))
    per = {t: {"cases": 0, "calls": 0, "bad": 0} for v in versions for t in per_version[v]}
    for r in results:
        d = per[(r["kind"], r["model"])]
        d["cases"] += 1
        d["calls"] += r.get("calls", 0)
        d["bad"] += r["result"] != "ok"
    total_calls = sum(d["calls"] for d in per.values())
    print(f"[fuzz] {len(results)} cases, seeds {args.seed}..{args.seed + args.cases - 1}, {args.steps} calls each "
          f"({total_calls} calls), {time.time() - t0:.0f} s")
    label = {"2": "FMI 2.0 CS", "2-ME": "FMI 2.0 ME", "3": "FMI 3.0 CS", "3-ME": "FMI 3.0 ME"}
    for (kind, m), d in per.items():
        print(f"[fuzz]   {label[kind]} {m:22s} {d['cases']:5d} cases {d['calls']:7d} calls {d['bad']:3d} failing")
    bad = [r for r in results if r["result"] != "ok"]
    for r in bad:
        fmi, me = KINDS[r["kind"]]
        print(f"[fuzz] {r['result'].upper()} {label[r['kind']]} {r['model']} seed {r['seed']}: "
              f"{'; '.join(r['failures'][:3])}")
        print(f"[fuzz]   reproduce: scripts/fuzz_fmus.py --case {r['seed']} {r['model']} --fmi {fmi}"
              f"{' --me' if me else ''} --steps {args.steps}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
