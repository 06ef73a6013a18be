"""FMU handling for the closed loop: locate, extract (cached), read the
modelDescription, instantiate once, set parameters by name, and fast
get/set/doStep through raw ctypes prototypes -- through FMI 2.0
(target/fmu/<name>.fmu, fmpy's FMU2Slave) or FMI 3.0 (target/fmu/fmi3/<name>.fmu,
FMU3Slave; same model names and variable names, Float64 value references equal
to the FMI 2.0 Real ones, the enumerations set as Int64).

Speed: fmpy's FMU2Slave.getReal/setReal allocate ctypes arrays and Python
lists on every call. The closed loop instead calls the FMI functions of the
shared library directly with ``c_void_p`` prototypes, pre-computed value
reference arrays and plain integer addresses into preallocated numpy record
buffers, so one get/set costs one ctypes call and no allocation.
"""

from __future__ import annotations

import collections
import ctypes
import functools
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

from . import manifest as _manifest

# the repository (fivebar.manifest.workspace_root); outside of one, the current folder
ROOT = _manifest.workspace_root() or Path.cwd()


TARGET = _manifest.target_dir(ROOT)
# where scripts/build-fmus writes the FMUs: target/fmu of the repository whatever the cargo
# target directory (the contract of scripts/build-fmus); FIVEBAR_FMU_DIR overrides
FMU_DIR = Path(os.environ.get("FIVEBAR_FMU_DIR", ROOT / "target" / "fmu"))

# prefixes accepted in --param robot.rtol=1e-9 style names (besides the lowercased model
# identifiers of the manifest, e.g. parallelrobot.rtol)
ROLE_ALIASES = {
    "robot": "plant", "plant": "plant",
    "motor": "motor", "motors": "motor",
    "controller": "controller", "ctrl": "controller",
}


def role_of_prefix(prefix: str) -> str | None:
    """The role a --param prefix names (ROLE_ALIASES or a model identifier of the manifest)."""
    p = prefix.lower()
    if p in ROLE_ALIASES:
        return ROLE_ALIASES[p]
    try:
        m = _manifest.load()
    except _manifest.ManifestError:
        return None
    return next((e.role for e in m.entries if e.name.lower() == p), None)


def __getattr__(name: str):
    """The workspace's FMUs from fmus.toml, read when first asked for (so that the package also
    serves FMUs of one's own outside of this repository): PLANT and MOTOR (model identifiers),
    CONTROLLERS (law key -> model identifier) and ALL_FMUS (every model, manifest order)."""
    if name in ("PLANT", "MOTOR", "CONTROLLERS", "ALL_FMUS"):
        m = _manifest.load()
        return {"PLANT": m.plant, "MOTOR": m.motor, "CONTROLLERS": m.controllers, "ALL_FMUS": m.names()}[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class FMUError(RuntimeError):
    pass


def fmu_path(name: str, fmi: int = 2) -> Path:
    """Path of target/fmu/<name>.fmu (FMI 2.0) or target/fmu/fmi3/<name>.fmu (FMI 3.0); a clear
    error when it is missing."""
    if fmi not in (2, 3):
        raise FMUError(f"FMI version {fmi} is not built; use 2 or 3")
    d = globals()["FMU_DIR"]  # may be redirected at run time (runner.run_case on a Dask worker)
    if fmi == 3:
        d = d / "fmi3"
    p = d / f"{name}.fmu"
    if not p.is_file():
        have = sorted(x.name for x in d.glob("*.fmu")) if d.is_dir() else []
        raise FMUError(
            f"FMU {p} not found (have: {have or 'nothing'}); build the FMUs first: scripts/build-fmus"
        )
    return p


# -- extraction cache (per process) -------------------------------------------

_EXTRACTED: dict[str, tuple[float, str]] = {}
_CACHE_ROOT = None


def extract(path: Path) -> str:
    """Extract an FMU once per process (re-extract if the file changed)."""
    global _CACHE_ROOT
    path = Path(path).resolve()
    key = str(path)
    mtime = path.stat().st_mtime
    hit = _EXTRACTED.get(key)
    if hit and hit[0] == mtime and os.path.isdir(hit[1]):
        return hit[1]
    if _CACHE_ROOT is None:
        _CACHE_ROOT = tempfile.mkdtemp(prefix="fivebar-fmu-")
        # the extracted FMUs (about 74 MB per process) go when the process exits: a sweep or a
        # calibration starts many worker processes
        import atexit
        atexit.register(shutil.rmtree, _CACHE_ROOT, True)
    d = os.path.join(_CACHE_ROOT, f"{path.stem}-{len(_EXTRACTED)}")
    if os.path.isdir(d):
        shutil.rmtree(d)
    with zipfile.ZipFile(path) as z:
        z.extractall(d)
    _EXTRACTED[key] = (mtime, d)
    return d


# -- raw FMI prototypes ---------------------------------------------------------

_VP = ctypes.c_void_p
_PROTO = {
    "fmi2GetReal": (ctypes.c_int, [_VP, _VP, ctypes.c_size_t, _VP]),
    "fmi2SetReal": (ctypes.c_int, [_VP, _VP, ctypes.c_size_t, _VP]),
    "fmi2GetInteger": (ctypes.c_int, [_VP, _VP, ctypes.c_size_t, _VP]),
    "fmi2SetInteger": (ctypes.c_int, [_VP, _VP, ctypes.c_size_t, _VP]),
    "fmi2DoStep": (ctypes.c_int, [_VP, ctypes.c_double, ctypes.c_double, ctypes.c_int]),
}
# FMI 3.0: get/set take nValues after the values; fmi3DoStep returns four flags through pointers
_PROTO3 = {
    "fmi3GetFloat64": (ctypes.c_int, [_VP, _VP, ctypes.c_size_t, _VP, ctypes.c_size_t]),
    "fmi3SetFloat64": (ctypes.c_int, [_VP, _VP, ctypes.c_size_t, _VP, ctypes.c_size_t]),
    "fmi3DoStep": (ctypes.c_int, [_VP, ctypes.c_double, ctypes.c_double, ctypes.c_bool,
                                  _VP, _VP, _VP, _VP]),
}


_LOG: collections.deque = collections.deque(maxlen=200)  # every FMU's messages, this process
_LABEL = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


def _callbacks(store):
    """fmi2CallbackFunctions whose logger keeps the FMU's messages in `store` (the reason of a
    failed call is then part of the Python exception)."""
    from fmpy import fmi2

    def logger(env, instance, status, category, message):
        lab = _LABEL[status] if 0 <= status < len(_LABEL) else str(status)
        store.append(f"[{lab}] {(instance or b'').decode(errors='replace')}: "
                     f"{(message or b'').decode(errors='replace')}")

    cb = fmi2.fmi2CallbackFunctions()
    cb.logger = fmi2.fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(fmi2.calloc)
    cb.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(fmi2.free)
    try:
        from fmpy.logging import addLoggerProxy
        addLoggerProxy(ctypes.byref(cb))
    except Exception:
        pass
    cb._keep = logger  # keep the Python function alive with the struct
    return cb


_CALLBACKS = None


def _shared_callbacks():
    """The one callbacks struct of this process, never freed: fmpy's native logger proxy keeps the
    logger of the last struct it wrapped in a process-wide pointer, so a struct freed with its
    instance would leave every other instance logging through a dangling pointer."""
    global _CALLBACKS
    if _CALLBACKS is None:
        _CALLBACKS = _callbacks(_LOG)
    return _CALLBACKS


# The FMUs call the logger only for the log categories that are on: with loggingOn = False none
# (FMI 3.0 section 2.3.1, FMI 2.0 section 2.1.5). An instance is therefore instantiated with
# logging on and its debug categories switched off, so that the reasons of warnings and errors
# reach the logger and the per-step debug output does not.
DEBUG_CATEGORIES = ["logEvents", "logAll"]


def quiet_debug(slave) -> None:
    """Switches off the debug log categories of an instance instantiated with loggingOn = True
    (its warnings and errors stay logged)."""
    slave.setDebugLogging(False, DEBUG_CATEGORIES)


def last_message(slave, fmi: int) -> tuple[int, str] | None:
    """The status and reason of the last call on the instance that did not return OK, whatever
    its log categories (the non-FMI function fivebar_fmi2_last_message / fivebar_fmi3_last_message
    of this project's FMUs); None for an FMU without it."""
    f = getattr(slave.dll, f"fivebar_fmi{fmi}_last_message", None)
    if f is None:
        return None
    f.restype = ctypes.c_char_p
    f.argtypes = [_VP, ctypes.POINTER(ctypes.c_int)]
    st = ctypes.c_int(0)
    m = f(slave.component, ctypes.byref(st))
    return (st.value, (m or b"").decode(errors="replace")) if m is not None else None


def _bound(v, key: str) -> float | None:
    """min or max of a scalar variable (its own, else its declared type's), as a float."""
    b = getattr(v, key, None)
    if b is None and v.declaredType is not None:
        b = getattr(v.declaredType, key, None)
    return None if b is None else float(b)


@dataclass
class Var:
    name: str
    vr: int
    type: str  # Real, Integer, Boolean, String, Enumeration
    causality: str
    variability: str
    start: str | None
    description: str | None
    unit: str | None
    min: float | None = None
    max: float | None = None


def _log_message3(store, instance_name: str):
    """An fmi3LogMessageCallback keeping the FMU's messages in `store`, labelled like the FMI 2.0
    ones (FMI 3.0 passes no instance name: the callback knows it)."""
    def log(env, status, category, message):
        lab = _LABEL[status] if 0 <= status < len(_LABEL) else str(status)
        store.append(f"[{lab}] {instance_name}: {(message or b'').decode(errors='replace')}")
    return log


class FMU:
    """One instantiated co-simulation FMU, reusable across runs (fmi2Reset / fmi3Reset).

    fmi = 2 or 3: the version it is driven through (the FMU file of that version). The methods
    below (set_value, get_reals, enter_initialization, ..., fast_get/fast_set/fast_step) are the
    same for both. A subclass with MODEL_EXCHANGE = True instantiates the Model Exchange
    interface instead (fivebar.me.MeFMU)."""

    MODEL_EXCHANGE = False

    def __init__(self, name: str, role: str, instance_name: str | None = None, path: Path | None = None,
                 fmi: int = 2):
        self.name = name
        self.role = role
        self.fmi = fmi
        self.path = Path(path) if path else fmu_path(name, fmi)
        self.dir = extract(self.path)
        self.md = read_model_description(self.dir)
        interface = self.md.modelExchange if self.MODEL_EXCHANGE else self.md.coSimulation
        if self.md.fmiVersion != f"{fmi}.0" or interface is None:
            kind = "model exchange" if self.MODEL_EXCHANGE else "co-simulation"
            raise FMUError(f"{self.path}: not an FMI {fmi}.0 {kind} FMU")
        self.vars: dict[str, Var] = {}
        for v in self.md.modelVariables:
            unit = None
            if v.declaredType is not None and getattr(v.declaredType, "unit", None):
                unit = v.declaredType.unit
            if getattr(v, "unit", None):
                unit = v.unit
            lo, hi = (_bound(v, k) for k in ("min", "max"))
            # one type vocabulary for both versions: FMI 3.0's Float64 and Int32 are FMI 2.0's
            # Real and Integer (the enumerations are Enumeration in both)
            vtype = {"Float64": "Real", "Int32": "Integer"}.get(v.type, v.type)
            self.vars[v.name] = Var(v.name, v.valueReference, vtype, v.causality,
                                    v.variability, v.start, v.description, unit, lo, hi)
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.inputs = [v.name for v in self.md.modelVariables if v.causality == "input"]
        self.parameters = [v.name for v in self.md.modelVariables if v.causality == "parameter"]
        slave = {(2, False): FMU2Slave, (3, False): FMU3Slave, (2, True): FMU2Model, (3, True): FMU3Model}[
            (fmi, self.MODEL_EXCHANGE)]
        self.slave = slave(guid=self.md.guid,
                           unzipDirectory=self.dir,
                           modelIdentifier=interface.modelIdentifier,
                           instanceName=instance_name or name)
        if fmi == 2:
            self._callbacks = _shared_callbacks()
            self.slave.instantiate(loggingOn=True, callbacks=self._callbacks)
        else:
            self.slave.instantiate(loggingOn=True, logMessage=_log_message3(_LOG, self.slave.instanceName))
        quiet_debug(self.slave)
        lib = self.slave.dll
        self._f = {}
        for fname, (res, args) in (_PROTO if fmi == 2 else _PROTO3).items():
            f = getattr(lib, fname)
            # a private function object so fmpy's own prototypes stay intact
            f = ctypes.CFUNCTYPE(res, *args)(ctypes.cast(f, ctypes.c_void_p).value)
            self._f[fname] = f
        self.comp = self.slave.component
        self.state = "instantiated"

    # ---- parameter handling ---------------------------------------------------
    def has(self, name: str) -> bool:
        return name in self.vars

    def var(self, name: str) -> Var:
        try:
            return self.vars[name]
        except KeyError:
            raise FMUError(f"{self.name} declares no variable '{name}' "
                           f"(parameters: {', '.join(self.parameters)})") from None

    def set_value(self, name: str, value) -> None:
        """Set a parameter / start value by name, typed from the modelDescription; a value outside
        the declared [min, max] is refused before it reaches the FMU."""
        v = self.var(name)
        if v.causality not in ("parameter", "input") and not (v.causality == "output" and v.start is not None) \
                and not (v.causality == "local" and v.start is not None):
            raise FMUError(f"{self.name}.{name} (causality {v.causality}) cannot be set")
        if v.type in ("Real", "Integer", "Enumeration"):
            try:
                fv = float(value)
            except (TypeError, ValueError):
                raise FMUError(f"{self.name}.{name} is {v.type}, got {value!r}") from None
            if (v.min is not None and fv < v.min) or (v.max is not None and fv > v.max):
                unit = f" {v.unit}" if v.unit else ""
                raise FMUError(f"{self.name}.{name} = {value}{unit} is outside the declared range "
                               f"[{'-inf' if v.min is None else v.min}, {'inf' if v.max is None else v.max}]"
                               f"{unit} of its modelDescription; give a value in that range")
        if v.type == "Real":
            self.set_reals([v.vr], [fv])
        elif v.type in ("Integer", "Enumeration"):
            if fv != int(fv):
                raise FMUError(f"{self.name}.{name} is an Integer, got {value}")
            if self.fmi == 2:
                self.slave.setInteger([v.vr], [int(fv)])
            elif v.type == "Enumeration":
                self.slave.setInt64([v.vr], [int(fv)])
            else:  # FMI 3.0 Int32
                self.slave.setInt32([v.vr], [int(fv)])
        elif v.type == "Boolean":
            if isinstance(value, str):
                value = value.strip().lower() in ("1", "true", "yes", "on")
            self.slave.setBoolean([v.vr], [bool(value)])
        elif v.type == "String":
            self.slave.setString([v.vr], [str(value)])
        else:
            raise FMUError(f"{self.name}.{name}: unsupported type {v.type}")

    def get_value(self, name: str):
        v = self.var(name)
        if v.type == "Real":
            return self.get_reals([v.vr])[0]
        if v.type in ("Integer", "Enumeration"):
            if self.fmi == 2:
                return self.slave.getInteger([v.vr])[0]
            return (self.slave.getInt64 if v.type == "Enumeration" else self.slave.getInt32)([v.vr])[0]
        if v.type == "Boolean":
            return self.slave.getBoolean([v.vr])[0]
        return self.slave.getString([v.vr])[0]

    def start_value(self, name: str):
        v = self.var(name)
        if v.start is None:
            return None
        if v.type == "Real":
            return float(v.start)
        if v.type in ("Integer", "Enumeration"):
            return int(v.start)
        return v.start

    # ---- version-independent calls ---------------------------------------------------
    def get_reals(self, vrs) -> list:
        """fmi2GetReal / fmi3GetFloat64."""
        return list(self.slave.getReal(vrs) if self.fmi == 2 else self.slave.getFloat64(vrs))

    def set_reals(self, vrs, values) -> None:
        """fmi2SetReal / fmi3SetFloat64."""
        (self.slave.setReal if self.fmi == 2 else self.slave.setFloat64)(list(vrs), list(values))

    def enter_initialization(self, start: float, stop: float | None, tolerance: float | None = None) -> None:
        """fmi2SetupExperiment + fmi2EnterInitializationMode / fmi3EnterInitializationMode."""
        if self.fmi == 2:
            self.slave.setupExperiment(tolerance=tolerance, startTime=start, stopTime=stop)
            self.slave.enterInitializationMode()
        else:
            self.slave.enterInitializationMode(tolerance=tolerance, startTime=start, stopTime=stop)

    def exit_initialization(self) -> None:
        self.slave.exitInitializationMode()
        self.state = "running"

    # ---- life cycle -------------------------------------------------------------
    def reset(self) -> None:
        """Back to the instantiated state with the default start values. fmi2Reset / fmi3Reset is
        called from every state, "instantiated" included: a call the FMU refused there (a value out
        of range) ended the instance in FMI's error state / Terminated (docs/fmi.md, "An error ends
        the instance"), which only a reset leaves."""
        if self.state == "running":
            from fmpy.fmi1 import FMICallException
            try:
                self.slave.terminate()
            except FMICallException:
                # an instance whose step failed is in FMI's error state, where fmi2Terminate is
                # not allowed and fmi2Reset is (a failed run is followed by the next one)
                pass
        self.slave.reset()
        self.state = "instantiated"

    def initialize(self, params: dict, start: float, stop: float | None, tolerance: float | None = None):
        for k, val in params.items():
            self.set_value(k, val)
        self.enter_initialization(start, stop, tolerance)
        self.exit_initialization()

    def free(self):
        try:
            if self.state == "running":
                self.slave.terminate()
        finally:
            self.slave.freeInstance()
            self.state = "freed"

    def last_messages(self, n=5) -> str:
        """This instance's last n log messages (the logger callback is shared by all instances);
        when none was logged, the reason of its last call that did not return OK."""
        mine = [m for m in _LOG if f"] {self.slave.instanceName}:" in m]
        if not mine:
            last = last_message(self.slave, self.fmi)
            if last and last[1]:
                lab = _LABEL[last[0]] if 0 <= last[0] < len(_LABEL) else str(last[0])
                mine = [f"[{lab}] {self.slave.instanceName}: {last[1]}"]
        return " | ".join(mine[-n:])

    # ---- fast path ------------------------------------------------------------------
    def vr_array(self, names) -> ctypes.Array:
        arr = (ctypes.c_uint32 * len(names))(*[self.var(n).vr for n in names])
        for n in names:
            if self.var(n).type != "Real":
                raise FMUError(f"{self.name}.{n} is not Real")
        return arr

    @property
    def raw(self):
        return self._f

    def fast_get(self):
        """get(vrs, n, address): fmi2GetReal / fmi3GetFloat64 of this instance into memory."""
        c = self.comp
        if self.fmi == 2:
            return functools.partial(self._f["fmi2GetReal"], c)
        f = self._f["fmi3GetFloat64"]
        return lambda vrs, n, a: f(c, vrs, n, a, n)

    def fast_set(self):
        """set(vrs, n, address): fmi2SetReal / fmi3SetFloat64 of this instance from memory."""
        c = self.comp
        if self.fmi == 2:
            return functools.partial(self._f["fmi2SetReal"], c)
        f = self._f["fmi3SetFloat64"]
        return lambda vrs, n, a: f(c, vrs, n, a, n)

    def fast_step(self):
        """step(t, h): fmi2DoStep / fmi3DoStep (its flags into buffers of this instance; the FMUs
        never request event handling or return early, terminateSimulation comes with fmi3Discard)."""
        c = self.comp
        if self.fmi == 2:
            f2 = self._f["fmi2DoStep"]
            return lambda t, h: f2(c, t, h, 1)
        f3 = self._f["fmi3DoStep"]
        flags = (ctypes.c_bool * 3)()
        last = ctypes.c_double()
        self._step_out = (flags, last)
        a = ctypes.addressof(flags)
        p = (a, a + 1, a + 2, ctypes.addressof(last))
        return lambda t, h: f3(c, t, h, True, *p)


def address(arr: np.ndarray, row: int = 0, col: int = 0) -> int:
    """Integer address of arr[row, col] (C-contiguous float64 2-D array)."""
    return arr.ctypes.data + (row * arr.shape[1] + col) * 8


class FMUPool:
    """Per-process cache of FMU instances by (role, name): instantiate once,
    fmi2Reset between runs. Used by the Dask workers and the scripts."""

    def __init__(self):
        self._inst: dict[tuple[str, str, int], FMU] = {}

    def get(self, name: str, role: str, fmi: int = 2) -> FMU:
        key = (role, name, fmi)
        f = self._inst.get(key)
        if f is None:
            f = FMU(name, role, fmi=fmi)
            self._inst[key] = f
        else:
            f.reset()
        return f

    def close(self):
        for f in self._inst.values():
            try:
                f.free()
            except Exception:
                pass
        self._inst.clear()


_POOL: FMUPool | None = None


def pool() -> FMUPool:
    global _POOL
    if _POOL is None:
        _POOL = FMUPool()
    return _POOL
