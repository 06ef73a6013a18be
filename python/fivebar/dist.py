"""Running many cases: serially in this process, or as independent tasks on Dask
(a LocalCluster of worker processes by default, or an existing scheduler). Each
worker process keeps its extracted FMUs and FMU instances between tasks (the
module-level pool in fivebar.fmu; fmi2Reset between runs).

run_cases(cases, cache=RunCache(...)) looks every case up in the persistent run cache
(fivebar.runcache) first, runs only the others, and stores each result the moment its run
completes: a batch that is killed and started again recomputes none of the finished runs."""

from __future__ import annotations

import logging
import os
import shutil
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from . import manifest
from .runner import run_case

PACKAGE = Path(__file__).resolve().parent


def _bar(total, desc):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="run", mininterval=0.5, file=sys.stderr)


class _Done:
    """Per completed run: the caller's callback and the batch's progress bar on stderr (runs
    done/total, how many of them came from the cache, tqdm's rate and ETA)."""

    def __init__(self, total, progress, desc, on_result=None):
        self.bar = _bar(total, desc) if progress else None
        self.on_result, self.hits = on_result, 0

    def __call__(self, i, result, hit=False):
        if hit:
            self.hits += 1
        if self.bar:
            if self.hits:
                self.bar.set_postfix_str(f"{self.hits} from the cache", refresh=False)
            self.bar.update(1)
        if self.on_result:
            self.on_result(i, result, hit)

    def close(self):
        if self.bar:
            self.bar.close()


def run_serial(cases, progress=True, desc="runs", done=None):
    """done(i, result): called as each run completes (default: a progress bar)."""
    own = done is None
    if own:
        done = _Done(len(cases), progress, desc)
    out = []
    for i, c in enumerate(cases):
        out.append(run_case(c))
        done(i, out[-1])
    if own:
        done.close()
    return out


def _package_zip() -> str:
    """This package as a zip for remote workers, with the workspace manifest's entries inside as
    the packaging tool gives them (fivebar.manifest.SHIPPED, where fivebar.manifest looks when the
    package is not in the repository)."""
    d = tempfile.mkdtemp(prefix="fivebar-pkg-")
    shutil.copytree(PACKAGE, os.path.join(d, "fivebar"), ignore=shutil.ignore_patterns("__pycache__"))
    Path(d, "fivebar", manifest.SHIPPED).write_text(manifest.to_json(manifest.load()))
    base = os.path.join(d, "fivebar")
    return shutil.make_archive(base, "zip", root_dir=d, base_dir="fivebar")


@contextmanager
def dask_client(scheduler: str | None = None, workers: int = 2, client=None):
    """The dask.distributed Client of one batch, with the batch's description of it, as
    (client, where): `client` itself when given (left open; where is its scheduler's address);
    else a Client of `scheduler`, whose workers get this package uploaded (_package_zip: the
    modules, the built extension and the manifest; the FMUs must be at the same path on them, or
    FIVEBAR_FMU_DIR set there); else a LocalCluster of `workers` single-threaded processes, which
    run this interpreter with this package installed (scripts/setup). What is opened here is closed
    at the end, a LocalCluster quietly (workers first, then the scheduler: no heartbeat errors)."""
    from dask.distributed import Client, LocalCluster

    cluster = None
    own = client is None
    if own and scheduler:
        client = Client(scheduler)
        client.upload_file(_package_zip())
    elif own:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.CRITICAL)
        client = Client(cluster)
    where = scheduler or (f"LocalCluster({workers} processes)" if own else str(client.scheduler.address))
    try:
        yield client, where
    finally:
        if cluster is not None:
            for name in list(logging.root.manager.loggerDict):
                if name.startswith("distributed"):
                    logging.getLogger(name).setLevel(logging.CRITICAL)
            client.close()
            cluster.close()
        elif own:
            client.close()


def run_dask(cases, scheduler: str | None = None, workers: int = 2, progress=True, desc="runs", client=None,
             done=None):
    """Returns (results in the order of cases, info dict). client: an open dask.distributed Client
    to reuse (many batches on one cluster, e.g. an optimizer's evaluations); it stays open.
    done(i, result): called in this process as each run completes (default: a progress bar)."""
    from dask.distributed import as_completed

    t0 = time.perf_counter()
    with dask_client(scheduler, workers, client) as (client, where):
        t_start = time.perf_counter() - t0
        from . import fmu
        cases = [dict(c, fmu_dir=str(fmu.FMU_DIR)) for c in cases]
        own_done = done is None
        if own_done:
            done = _Done(len(cases), progress, desc)
        results = [None] * len(cases)
        nworkers = 0
        if cases:
            futs = client.map(run_case, cases, pure=False)
            index = {f.key: i for i, f in enumerate(futs)}
            for fut in as_completed(futs):
                i = index[fut.key]
                results[i] = fut.result()
                done(i, results[i])
            nworkers = len(client.scheduler_info().get("workers", {}))
        if own_done:
            done.close()
    info = {"wall_s": time.perf_counter() - t0, "startup_s": t_start, "workers": nworkers,
            "scheduler": where, "pids": sorted({r["pid"] for r in results})}
    return results, info


def run_cases(cases, scheduler=None, workers=2, serial=False, progress=True, desc="runs", client=None,
              cache=None, on_result=None):
    """Results of fivebar.runner.run_case for `cases`, in their order, and an info dict.

    cache: a fivebar.runcache.RunCache, or None (no cache). The cases found in it are not run
    (their results carry "cached": True); every computed result is written to it as soon as its
    run completes; cases with the same key in the batch run once. info["cache"]: the batch's hits
    (not run) and misses (run).
    on_result(i, result, hit): called in this process for every case as its result is known
    (the cache's hits first), e.g. for the progress display of a whole calibration."""
    t0 = time.perf_counter()
    n = len(cases)
    done = _Done(n, progress, desc, on_result)
    results = [None] * n
    keys = [None] * n
    todo = []          # indices of the cases to run
    owner = {}         # key -> the index whose result serves it
    dups = {}          # key -> indices of the same key after the first
    for i, c in enumerate(cases):
        if cache is None:
            todo.append(i)
            continue
        k = keys[i] = cache.key(c)
        if k in owner:
            dups.setdefault(k, []).append(i)
            continue
        owner[k] = i
        hit = cache.get(c, k)
        if hit is None:
            todo.append(i)
        else:
            results[i] = hit
            done(i, hit, True)

    def copy_dups(i):
        for d in dups.get(keys[i], ()):
            results[d] = dict(results[i], id=cases[d].get("id"), case=cases[d], cached=True)
            done(d, results[d], True)

    for i in list(owner.values()):
        if results[i] is not None:
            copy_dups(i)

    def finished(j, r):
        i = todo[j]
        results[i] = r
        if cache is not None:
            cache.put(cases[i], r, keys[i])
        done(i, r)
        copy_dups(i)

    sub = [cases[i] for i in todo]
    try:
        if sub and all(c.get("engine") == "native" for c in sub):
            # the native engine: many runs per Dask task (fivebar.native), its results handed on
            # as they come back
            from . import native
            res, info = native.run_cases(sub, scheduler, workers, serial=serial, progress=False, desc=desc,
                                         client=client)
            for j, r in enumerate(res):
                finished(j, r)
        elif serial:
            run_serial(sub, done=finished)
            info = {"workers": 1, "scheduler": "serial (this process)"}
        elif sub or cache is None:
            _, info = run_dask(sub, scheduler, workers, client=client, done=finished)
        else:
            info = {"workers": 0, "scheduler": "none (every run from the cache)"}
    finally:
        done.close()
    info["wall_s"] = time.perf_counter() - t0
    info["pids"] = sorted({r["pid"] for r in results})
    info["cache"] = {"hits": n - len(todo), "misses": len(todo), "dir": str(cache.dir) if cache is not None else None}
    return results, info
