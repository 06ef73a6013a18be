"""Running many cases: serially in this process, or as independent tasks on Dask
(a LocalCluster of worker processes by default, or an existing scheduler). Each
worker process keeps its extracted FMUs and FMU instances between tasks (the
module-level pool in fivebar.fmu; fmi2Reset between runs)."""

from __future__ import annotations

import logging
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from . import manifest
from .runner import run_case

PACKAGE = Path(__file__).resolve().parent


def _bar(total, desc):
    from tqdm import tqdm
    return tqdm(total=total, desc=desc, unit="run", mininterval=0.5, file=sys.stderr)


def run_serial(cases, progress=True, desc="runs"):
    out = []
    bar = _bar(len(cases), desc) if progress else None
    for c in cases:
        out.append(run_case(c))
        if bar:
            bar.update(1)
    if bar:
        bar.close()
    return out


def _package_zip() -> str:
    """This package as a zip for remote workers, with a copy of the workspace's fmus.toml inside
    (where fivebar.manifest looks when the package is not in the repository)."""
    d = tempfile.mkdtemp(prefix="fivebar-pkg-")
    shutil.copytree(PACKAGE, os.path.join(d, "fivebar"), ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copyfile(manifest.manifest_path(), os.path.join(d, "fivebar", "fmus.toml"))
    base = os.path.join(d, "fivebar")
    return shutil.make_archive(base, "zip", root_dir=d, base_dir="fivebar")


def run_dask(cases, scheduler: str | None = None, workers: int = 2, progress=True, desc="runs", client=None):
    """Returns (results in the order of cases, info dict). client: an open dask.distributed Client
    to reuse (many batches on one cluster, e.g. an optimizer's evaluations); it stays open."""
    # the worker processes of a LocalCluster run this interpreter, which has this package
    # installed (scripts/setup); remote workers get it uploaded (_package_zip)
    from dask.distributed import Client, LocalCluster, as_completed

    t0 = time.perf_counter()
    cluster = None
    own = client is None
    if own and scheduler:
        client = Client(scheduler)
        client.upload_file(_package_zip())  # the workers get this package; the FMUs must be at
        # the same path on them (or FIVEBAR_FMU_DIR set there)
    elif own:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0", silence_logs=logging.CRITICAL)
        client = Client(cluster)
    t_start = time.perf_counter() - t0
    from . import fmu
    cases = [dict(c, fmu_dir=str(fmu.FMU_DIR)) for c in cases]
    try:
        futs = client.map(run_case, cases, pure=False)
        index = {f.key: i for i, f in enumerate(futs)}
        results = [None] * len(cases)
        bar = _bar(len(cases), desc) if progress else None
        for fut in as_completed(futs):
            results[index[fut.key]] = fut.result()
            if bar:
                bar.update(1)
        if bar:
            bar.close()
        nworkers = len(client.scheduler_info().get("workers", {}))
    finally:
        if cluster is not None:
            # quiet shutdown: workers first, then the scheduler (no heartbeat errors)
            for name in list(logging.root.manager.loggerDict):
                if name.startswith("distributed"):
                    logging.getLogger(name).setLevel(logging.CRITICAL)
            client.close()
            cluster.close()
        elif own:
            client.close()
    info = {"wall_s": time.perf_counter() - t0, "startup_s": t_start, "workers": nworkers,
            "scheduler": scheduler or (f"LocalCluster({workers} processes)" if own else str(client.scheduler.address)),
            "pids": sorted({r["pid"] for r in results})}
    return results, info


def run_cases(cases, scheduler=None, workers=2, serial=False, progress=True, desc="runs", client=None):
    if serial:
        t0 = time.perf_counter()
        res = run_serial(cases, progress, desc)
        return res, {"wall_s": time.perf_counter() - t0, "workers": 1, "scheduler": "serial (this process)",
                     "pids": [os.getpid()]}
    return run_dask(cases, scheduler, workers, progress, desc, client)
