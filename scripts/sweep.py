#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""The chapter-5 virtual experiment grid on Dask: 4 laws x 4 loads x 4 radii x 3
frequencies (192 circles, one period each) plus line and square with 0 and 100 g
(16 runs), as independent tasks. A LocalCluster with --workers processes (default
2) or an existing cluster with --scheduler ADDRESS (tcp://host:8786). Every worker
process extracts each FMU once and reuses its instances (fmi2Reset between runs).

  .venv/bin/python scripts/sweep.py                 # 2 local workers
  .venv/bin/python scripts/sweep.py --workers 1
  .venv/bin/python scripts/sweep.py --scheduler tcp://10.0.0.5:8786
  .venv/bin/python scripts/sweep.py --serial --limit 4   # no Dask, first 4 runs
  .venv/bin/python scripts/sweep.py --engine fmu         # the ctypes loop over the FMU binaries

--engine native (the default) runs the same closed loop over the same models in Rust (fivebar.native:
the FMU loop's signals bit for bit, python/tests/test_native.py), many runs per Dask task (--chunk).

Prints the tables 5-3..5-10 (ours (thesis)), the wall time and writes JSON
(--json, default out/sweep.json).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fivebar.cases import FREQS, chapter5_grid
from fivebar.native import engine_arg, run_cases_with
from fivebar import tables


def strip(r):
    return {k: v for k, v in r.items() if k != "result"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    ap.add_argument("--serial", action="store_true", help="run in this process without Dask")
    ap.add_argument("--limit", type=int, default=None, help="only the first N runs (smoke test)")
    ap.add_argument("--json", default="out/sweep.json")
    ap.add_argument("--no-progress", action="store_true")
    ap.add_argument("--quiet", action="store_true", help="do not print the tables")
    engine_arg(ap)
    ap.add_argument("--chunk", type=int, default=None,
                    help="native engine: runs per Dask task (default: about four tasks per worker)")
    a = ap.parse_args(argv)
    cases = chapter5_grid()
    if a.limit:
        cases = cases[: a.limit]
    extra = {"chunk": a.chunk} if a.engine == "native" else {}
    results, info = run_cases_with(a.engine, cases, scheduler=a.scheduler, workers=a.workers, serial=a.serial,
                                   progress=not a.no_progress, desc="chapter-5 grid", **extra)
    res = {r["id"]: r for r in results}
    sim = sum(r["duration"] for r in results)
    steps = sum(r["timing"]["steps"] for r in results)
    print(f"[sweep] {len(results)} runs, {sim:.0f} s simulated ({steps} steps of 0.8 ms) in {info['wall_s']:.1f} s wall "
          f"on {info['scheduler']} ({info['workers']} workers, cluster start {info.get('startup_s', 0):.1f} s, "
          f"engine {a.engine}); "
          f"worker processes {info['pids']}")
    for f in tables.failures(res):
        print(f"[sweep] failed: {f}")
    if not a.quiet and not a.limit:
        for f in FREQS:
            t1, t2 = tables.table_circle(res, f)
            print(f"\nf = {f:g} Hz: norms, ours (thesis)\n{t1}\n\naverages\n{t2}")
        t1, t2 = tables.table_5_9(res)
        print(f"\nline and square\n{t1}\n\n{t2}")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"info": info, "results": [strip(r) for r in results]}, indent=1, default=str))
        print(f"[sweep] wrote {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
