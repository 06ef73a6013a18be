"""A persistent cache of closed-loop runs: case dict (fivebar.cases) -> result dict of
fivebar.runner.run_case, on disk, keyed by a content hash of everything that determines the run.

fivebar.dist.run_cases(cases, cache=RunCache(...)) looks every case up before it runs anything and
writes each result as soon as its run completes, so a sweep or a calibration that is killed and
restarted with the same arguments recomputes none of the runs it had finished. The cache is shared
by everything that goes through run_cases (calibration, sweeps, reproduce) and by concurrent
processes.

The key is the SHA-256 of a canonical JSON text (sorted keys, exact float repr) of:

* the case dict without the keys of EXCLUDED: every other key, so every parameter ("param",
  "settings"), the formulation, the task, radius, frequency, load, the duration, the noise seed
  (a "param" item) and any key a future case carries plug in without a change here;
* the identity of the FMUs the run loads (plant, motor and the case's controller, in the FMI
  version of the case): the SHA-256 of each FMU's modelDescription.xml and of its binaries, so a
  rebuilt FMU whose library changed invalidates every run that used it (the GUID alone does not:
  it hashes the variable table, not the code; docs/fmi.md "GUID policy");
* the identity of the Python master that steps them and computes the norms (the sources of
  MASTER_MODULES) and the communication step H;
* FORMAT, the version of this file format.

EXCLUDED: "id" (a label: the calibration numbers its runs per batch), "fmu_dir" (where the FMUs
are, not what they are: their identity is hashed instead) and "engine" (which engine steps the
loop, the Python master or a native one: the engines give bit-identical results, so a run computed
by one is a hit for the other; an engine that is not bit-identical must not be listed here).

Layout: <dir>/<key[:2]>/<key>.json, one small file per run, written to a temporary file in the same
folder and renamed into place (atomic on POSIX), so concurrent writers and a process killed while
writing never leave a partial entry. Each file holds the key material (readable: what the run was)
and the result without its "case" (the caller's case is put back on a hit). Results are stored as
JSON: the doubles of the norms round-trip exactly (repr), so a hit is bit-identical to the run.

Default folder (default_dir()): <repository>/out/run-cache, or $FIVEBAR_RUN_CACHE. Remove the folder
to empty the cache; entries of older FMUs or code are never hit again and can go with it.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import tempfile
import time
import zipfile
from pathlib import Path

FORMAT = 1
EXCLUDED = frozenset({"id", "fmu_dir", "engine"})
# the modules whose code computes a run's result from its case (fivebar.runner.run_case and what it
# calls); a change to any of them invalidates the cache
MASTER_MODULES = ("runner", "loop", "config", "metrics", "fmu", "manifest")
PACKAGE = Path(__file__).resolve().parent


def default_dir() -> Path:
    env = os.environ.get("FIVEBAR_RUN_CACHE")
    if env:
        return Path(env)
    from .fmu import ROOT
    return ROOT / "out" / "run-cache"


def _canonical(obj) -> str:
    def default(o):
        if hasattr(o, "tolist"):       # numpy scalars and arrays
            return o.tolist()
        if isinstance(o, (set, frozenset)):
            return sorted(o)
        raise TypeError(f"run cache: a case value of type {type(o).__name__} ({o!r}) has no canonical JSON form; "
                        f"use numbers, strings, lists and dicts in case dicts")
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=default, allow_nan=True)


_FMU_IDS: dict[tuple, str] = {}


def fmu_identity(path: Path) -> str:
    """SHA-256 over the modelDescription.xml and the binaries/ members of an FMU (names and bytes),
    memoized per process by (path, size, mtime). Zip timestamps and documentation do not enter it."""
    path = Path(path).resolve()
    st = path.stat()
    memo = (str(path), st.st_size, st.st_mtime_ns)
    hit = _FMU_IDS.get(memo)
    if hit:
        return hit
    h = hashlib.sha256()
    with zipfile.ZipFile(path) as z:
        names = sorted(n for n in z.namelist() if n == "modelDescription.xml" or n.startswith("binaries/"))
        for n in names:
            if n.endswith("/"):
                continue
            h.update(n.encode() + b"\0")
            with z.open(n) as f:
                for chunk in iter(lambda: f.read(1 << 20), b""):
                    h.update(chunk)
            h.update(b"\0")
    out = h.hexdigest()
    _FMU_IDS[memo] = out
    return out


def fmus_of(case: dict) -> dict[str, str]:
    """{model identifier: identity} of the FMUs the run of `case` loads."""
    from . import fmu
    fmi = int(case.get("fmi", 2))
    names = [fmu.PLANT, fmu.MOTOR, fmu.CONTROLLERS[case["controller"]]]
    return {n: fmu_identity(fmu.fmu_path(n, fmi)) for n in names}


_CODE_ID: str | None = None


def code_identity() -> str:
    """SHA-256 of the sources of MASTER_MODULES (this process's package)."""
    global _CODE_ID
    if _CODE_ID is None:
        h = hashlib.sha256()
        for m in MASTER_MODULES:
            h.update(m.encode() + b"\0" + (PACKAGE / f"{m}.py").read_bytes() + b"\0")
        _CODE_ID = h.hexdigest()
    return _CODE_ID


def key_material(case: dict) -> dict:
    """What the key hashes (also stored in the entry, to read what a cached run was)."""
    from .loop import H
    return {"format": FORMAT, "case": {k: v for k, v in case.items() if k not in EXCLUDED},
            "fmus": fmus_of(case), "master": code_identity(), "h": H}


def case_key(case: dict) -> str:
    return hashlib.sha256(_canonical(key_material(case)).encode()).hexdigest()


class RunCache:
    """The on-disk cache of one folder, with this process's hit and miss counts.

      cache = RunCache()                   # DEFAULT_DIR
      results, info = run_cases(cases, cache=cache)
      cache.stats()                        # {"dir", "requests", "hits", "misses", "writes", ...}

    get(case) -> result or None and put(case, result) are what run_cases calls; key(case) is
    case_key."""

    def __init__(self, directory: Path | str | None = None):
        self.dir = Path(directory) if directory is not None else default_dir()
        self.requests = self.hits = self.misses = self.writes = 0
        self.keys: set[str] = set()        # distinct keys asked for in this process
        self.hit_keys: set[str] = set()

    def key(self, case: dict) -> str:
        return case_key(case)

    def path(self, key: str) -> Path:
        return self.dir / key[:2] / f"{key}.json"

    def get(self, case: dict, key: str | None = None) -> dict | None:
        """The cached result of `case` with the caller's case and id put back (and "cached": True),
        or None. Counts a hit or a miss."""
        key = key or self.key(case)
        self.requests += 1
        self.keys.add(key)
        try:
            entry = json.loads(self.path(key).read_text())
            res = entry["result"]
        except (OSError, ValueError, KeyError):
            # absent, or unreadable (not written by this format): recomputed and overwritten
            self.misses += 1
            return None
        self.hits += 1
        self.hit_keys.add(key)
        res = dict(res, id=case.get("id"), case=case, cached=True)
        return res

    def put(self, case: dict, result: dict, key: str | None = None) -> None:
        """Stores a result of fivebar.runner.run_case (without "case" and a kept "result" object)."""
        if "result" in result:
            return  # run_case(keep=True): the full signals are not cached
        key = key or self.key(case)
        body = {k: v for k, v in result.items() if k not in ("case", "cached")}
        entry = {"key": key, "material": key_material(case), "result": body,
                 "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "host": socket.gethostname(),
                 "pid": os.getpid()}
        p = self.path(key)
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{key[:16]}.", suffix=".tmp", dir=p.parent)
        try:
            with os.fdopen(fd, "w") as f:
                f.write(_canonical(entry))
            os.replace(tmp, p)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
        self.writes += 1

    def entries(self) -> list[Path]:
        """The entry files in the folder (every process's)."""
        return sorted(self.dir.glob("??/*.json")) if self.dir.is_dir() else []

    def stats(self) -> dict:
        return {"dir": str(self.dir), "requests": self.requests, "hits": self.hits, "misses": self.misses,
                "writes": self.writes, "distinct": len(self.keys), "distinct_hits": len(self.hit_keys)}
