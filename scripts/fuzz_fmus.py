#!/usr/bin/env python3
"""Seeded call-sequence fuzzer of the six FMI 2.0 FMUs in target/fmu (ctypes; the list of FMUs from the manifest fmus.toml).

Each case is one seed and one FMU, run in its own process (so a crash or a hang is seen as such):
a random sequence of FMI calls in any order, with valid, wrong and extreme arguments (unknown value
references, NaN/Inf, 1e308, huge counts with short arrays, negative and huge step sizes, skipped
time) and with FMU states that are saved, serialized, corrupted (a changed byte, an inserted byte,
truncation, appended bytes) and restored. A case fails when

* the process crashes (signal or non-zero exit) or exceeds its timeout (a hang),
* fmi2GetReal returns fmi2OK with a NaN or infinite value,
* a corrupted serialized state is accepted by fmi2DeSerializeFMUstate,
* a logged message reports a caught panic ("internal error (panic)").

Usage:
  scripts/fuzz_fmus.py [--cases N] [--seed S] [--steps K] [--timeout T] [--jobs J] [--fmu-dir DIR]
  scripts/fuzz_fmus.py --case SEED MODEL      (one case in this process; used by the driver)
The driver prints the counts per FMU and every failing case with the command that reproduces it.
"""
from __future__ import annotations

import argparse
import ctypes as C
import json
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

MODELS = load_manifest().names()
OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3

# ---------------------------------------------------------------------------------------------
# One FMU through ctypes
# ---------------------------------------------------------------------------------------------

LOGGER = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p)


class Callbacks(C.Structure):
    _fields_ = [("logger", LOGGER), ("allocateMemory", C.c_void_p), ("freeMemory", C.c_void_p),
                ("stepFinished", C.c_void_p), ("componentEnvironment", C.c_void_p)]


def unpack(fmu_dir: Path, cache: Path, model: str) -> tuple[Path, dict]:
    """Extracts binaries/linux64/<model>.so and reads GUID and variables from the .fmu."""
    with zipfile.ZipFile(fmu_dir / f"{model}.fmu") as z:
        xml = z.read("modelDescription.xml").decode()
        so = cache / f"{model}.so"
        if not so.exists():
            tmp = cache / f".{model}.{os.getpid()}.so"
            tmp.write_bytes(z.read(f"binaries/linux64/{model}.so"))
            tmp.rename(so)
    guid = re.search(r'guid="([^"]+)"', xml).group(1)
    variables = []
    for m in re.finditer(r'<ScalarVariable\s([^>]*)>\s*<(Real|Integer|Boolean|String)\s*([^>]*?)/?>', xml):
        attrs = dict(re.findall(r'(\w+)="([^"]*)"', m.group(1) + " " + m.group(3)))
        variables.append({"name": attrs["name"], "vr": int(attrs["valueReference"]), "type": m.group(2),
                          "causality": attrs.get("causality", "local"),
                          "min": float(attrs["min"]) if "min" in attrs else None,
                          "max": float(attrs["max"]) if "max" in attrs else None})
    return so, {"guid": guid, "variables": variables}


class Fmu:
    def __init__(self, so: Path, guid: str):
        self.lib = C.CDLL(str(so))
        self.messages: list[tuple[int, str]] = []
        self._cb = LOGGER(lambda env, name, status, cat, msg: self.messages.append((status, msg.decode(errors="replace"))))
        self.callbacks = Callbacks(self._cb, None, None, None, None)
        L = self.lib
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
                                          C.byref(self.callbacks), 0, 0)
        return bool(self.c)


class Case:
    """One seeded call sequence on one FMU."""

    def __init__(self, fmu: Fmu, info: dict, seed: int, steps: int):
        self.f, self.info, self.rng, self.steps = fmu, info, random.Random(seed), steps
        self.reals = [v for v in info["variables"] if v["type"] == "Real"]
        self.n_real = len(self.reals)
        self.t = 0.0
        self.states: list[C.c_void_p] = []
        self.blobs: list[bytes] = []
        self.failures: list[str] = []
        self.calls = 0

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

    def vrs(self, count: int) -> list[int]:
        out = []
        for _ in range(count):
            if self.rng.random() < 0.05:
                out.append(self.rng.choice([self.n_real, 9999, 2 ** 32 - 1]))
            else:
                out.append(self.rng.randrange(self.n_real))
        return out

    # -- checks -----------------------------------------------------------------------------
    def check_reals(self):
        vr = (C.c_uint * self.n_real)(*range(self.n_real))
        v = (C.c_double * self.n_real)()
        st = self.f.lib.fmi2GetReal(self.f.c, vr, self.n_real, v)
        if st == OK:
            bad = [(self.reals[k]["name"], v[k]) for k in range(self.n_real) if v[k] != v[k] or abs(v[k]) == float("inf")]
            if bad:
                self.failures.append(f"fmi2GetReal returned fmi2OK with non-finite values {bad[:3]}")

    def check_messages(self):
        for st, m in self.f.messages:
            if "internal error (panic)" in m:
                self.failures.append(f"panic caught: {m}")
        self.f.messages.clear()

    # -- the calls ----------------------------------------------------------------------------
    def do(self, name: str):
        L, c, rng = self.f.lib, self.f.c, self.rng
        self.calls += 1
        if name == "setReal":
            n = rng.choice([1, 1, 2, 3])
            vr = self.vrs(n)
            vals = [self.value(self.reals[r] if r < self.n_real else None) for r in vr]
            nvr = n if rng.random() > 0.03 else rng.choice([2 ** 40, 2 ** 63])
            L.fmi2SetReal(c, (C.c_uint * n)(*vr), nvr, (C.c_double * n)(*vals))
        elif name == "setInteger":
            v = rng.choice([0, 1, 2, 3, 4, 9, -1, 2 ** 31 - 1])
            L.fmi2SetInteger(c, (C.c_uint * 1)(rng.choice([0, 0, 5])), 1, (C.c_int * 1)(v))
        elif name == "setBoolean":
            L.fmi2SetBoolean(c, (C.c_uint * 1)(rng.choice([0, 0, 3])), 1, (C.c_int * 1)(rng.choice([0, 1, 7])))
        elif name == "setString":
            L.fmi2SetString(c, (C.c_uint * 1)(0), rng.choice([1, 2 ** 40]), (C.c_char_p * 1)(b"x"))
        elif name == "setDebugLogging":
            cats = (C.c_char_p * 1)(rng.choice([b"logAll", b"logEvents", b"nonsense"]))
            L.fmi2SetDebugLogging(c, rng.choice([0, 1]), rng.choice([0, 1, 2 ** 40]), cats)
        elif name == "setup":
            L.fmi2SetupExperiment(c, 0, 0.0, rng.choice([0.0, 0.0, 1.0, float("nan")]), rng.choice([0, 1]),
                                  rng.choice([10.0, 0.5, -1.0]))
        elif name in ("enter", "exit", "terminate", "reset", "cancel"):
            f = {"enter": L.fmi2EnterInitializationMode, "exit": L.fmi2ExitInitializationMode,
                 "terminate": L.fmi2Terminate, "reset": L.fmi2Reset, "cancel": L.fmi2CancelStep}[name]
            if f(c) == OK and name in ("exit", "reset"):
                self.t = 0.0
        elif name == "step":
            h = rng.choice([0.8e-3, 0.8e-3, 1e-3, 4e-3, 0.05, -1e-3, 0.0, float("nan"), 1e10, 7999.0])
            t = self.t if rng.random() > 0.1 else rng.choice([self.t + 1.0, -1.0, float("inf")])
            if h == 7999.0 or (h > 1.0 and rng.random() < 0.9):
                h = 0.8e-3  # long steps are rare: they take seconds on a controller
            st = L.fmi2DoStep(c, t, h, 1)
            if st in (OK, WARNING):
                self.t = t + h
        elif name == "getReal":
            self.check_reals()
        elif name == "getState":
            s = C.c_void_p()
            if L.fmi2GetFMUstate(c, C.byref(s)) == OK:
                self.states.append(s)
                size = C.c_size_t()
                if L.fmi2SerializedFMUstateSize(c, s, C.byref(size)) == OK:
                    b = C.create_string_buffer(size.value)
                    if L.fmi2SerializeFMUstate(c, s, b, size.value) == OK:
                        self.blobs.append(b.raw)
        elif name == "setState" and self.states:
            L.fmi2SetFMUstate(c, rng.choice(self.states))
        elif name == "freeState" and self.states:
            s = self.states.pop(rng.randrange(len(self.states)))
            L.fmi2FreeFMUstate(c, C.byref(s))
        elif name == "deserialize" and self.blobs:
            b = rng.choice(self.blobs)
            corrupt = rng.random() < 0.7
            if corrupt:
                b = self.mutate(b)
            s = C.c_void_p()
            st = L.fmi2DeSerializeFMUstate(c, b, len(b), C.byref(s))
            if st == OK:
                if corrupt:
                    self.failures.append(f"a corrupted serialized state ({len(b)} bytes) was accepted")
                self.states.append(s)
        elif name == "status":
            kind = rng.choice([0, 1, 2, 3, 7])
            which = rng.choice(["fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
                                "fmi2GetStringStatus"])
            ct = {"fmi2GetRealStatus": C.c_double, "fmi2GetStringStatus": C.c_char_p}.get(which, C.c_int)
            getattr(L, which)(c, kind, C.byref(ct()))
        self.check_messages()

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

    def run(self) -> dict:
        if not self.f.instantiate():
            return {"failures": ["fmi2Instantiate returned NULL with the model's own GUID"], "calls": 0}
        weights = {"setReal": 10, "setInteger": 2, "setBoolean": 1, "setString": 1, "setDebugLogging": 1,
                   "setup": 2, "enter": 4, "exit": 4, "terminate": 1, "reset": 1, "cancel": 1, "step": 14,
                   "getReal": 8, "getState": 3, "setState": 3, "freeState": 1, "deserialize": 4, "status": 2}
        names, w = list(weights), list(weights.values())
        for _ in range(self.steps):
            self.do(self.rng.choices(names, w)[0])
        self.check_reals()
        self.check_messages()
        for s in self.states:
            self.f.lib.fmi2FreeFMUstate(self.f.c, C.byref(s))
        self.f.lib.fmi2FreeInstance(self.f.c)
        return {"failures": self.failures, "calls": self.calls}


# ---------------------------------------------------------------------------------------------
# Driver: one process per case
# ---------------------------------------------------------------------------------------------

def run_case(seed: int, model: str, steps: int, fmu_dir: Path, cache: Path) -> dict:
    so, info = unpack(fmu_dir, cache, model)
    return Case(Fmu(so, info["guid"]), info, seed, steps).run()


def child(args, seed: int, model: str, cache: Path) -> dict:
    cmd = [sys.executable, __file__, "--case", str(seed), model, "--steps", str(args.steps),
           "--fmu-dir", str(args.fmu_dir), "--cache", str(cache)]
    t0 = time.time()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        return {"seed": seed, "model": model, "result": "hang", "failures": [f"no result within {args.timeout} s"]}
    out = {"seed": seed, "model": model, "seconds": time.time() - t0}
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
    ap.add_argument("--cases", type=int, default=120, help="number of cases (spread over the six FMUs)")
    ap.add_argument("--seed", type=int, default=1, help="first seed")
    ap.add_argument("--steps", type=int, default=60, help="calls per case")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per case before it counts as a hang")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--fmu-dir", type=Path, default=ROOT / "target" / "fmu")
    ap.add_argument("--cache", type=Path, default=None)
    args = ap.parse_args()
    if args.case:
        cache = args.cache or Path(tempfile.mkdtemp(prefix="fivebar-fuzz-"))
        print(json.dumps(run_case(int(args.case[0]), args.case[1], args.steps, args.fmu_dir, cache)))
        return 0
    missing = [m for m in MODELS if not (args.fmu_dir / f"{m}.fmu").exists()]
    if missing:
        print(f"[fuzz] missing {', '.join(missing)} in {args.fmu_dir}: run scripts/build-fmus", file=sys.stderr)
        return 2
    cache = Path(tempfile.mkdtemp(prefix="fivebar-fuzz-"))
    for m in MODELS:
        unpack(args.fmu_dir, cache, m)
    jobs = [(args.seed + k, MODELS[k % len(MODELS)]) for k in range(args.cases)]
    t0 = time.time()
    with ThreadPoolExecutor(args.jobs) as ex:
        results = list(ex.map(lambda j: child(args, j[0], j[1], cache), jobs))
    per = {m: {"cases": 0, "calls": 0, "bad": 0} for m in MODELS}
    for r in results:
        d = per[r["model"]]
        d["cases"] += 1
        d["calls"] += r.get("calls", 0)
        d["bad"] += r["result"] != "ok"
    print(f"[fuzz] {len(results)} cases, seeds {args.seed}..{args.seed + args.cases - 1}, {args.steps} calls each, "
          f"{time.time() - t0:.0f} s")
    for m, d in per.items():
        print(f"[fuzz]   {m:22s} {d['cases']:5d} cases {d['calls']:7d} calls {d['bad']:3d} failing")
    bad = [r for r in results if r["result"] != "ok"]
    for r in bad:
        print(f"[fuzz] {r['result'].upper()} {r['model']} seed {r['seed']}: {'; '.join(r['failures'][:3])}")
        print(f"[fuzz]   reproduce: scripts/fuzz_fmus.py --case {r['seed']} {r['model']} --steps {args.steps}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
