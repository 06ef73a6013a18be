#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Sweeps the candidate mechanisms of the speed-proportional error (fivebar.mechanisms) and writes
docs/mechanisms.json, docs/mechanisms.md and docs/figures/calibration/mechanisms_L.png.

  .venv/bin/python scripts/mechanisms.py            # the sweep on 2 Dask workers (about 270 runs)
  .venv/bin/python scripts/mechanisms.py --serial   # in this process
  .venv/bin/python scripts/mechanisms.py --render   # the page and figure from the JSON only
"""

from __future__ import annotations

import argparse
import json

from fivebar import mechanisms as M
from fivebar.dist import run_cases
from fivebar.fmu import ROOT
from fivebar.runcache import RunCache

JSON = ROOT / "docs" / "mechanisms.json"
DOC = ROOT / "docs" / "mechanisms.md"
FIGS = ROOT / "docs" / "figures" / "calibration"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--serial", action="store_true", help="run in this process without Dask")
    ap.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes")
    ap.add_argument("--cache", default=None, help="the run cache's folder (default: fivebar.runcache's, out/run-cache)")
    ap.add_argument("--no-cache", action="store_true", help="run every case, neither reading nor writing the run cache")
    ap.add_argument("--render", action="store_true", help="only render the page and the figure from the JSON")
    ap.add_argument("--json", default=str(JSON), help=f"the JSON (default {JSON.relative_to(ROOT)})")
    ap.add_argument("--doc", default=str(DOC), help=f"the page (default {DOC.relative_to(ROOT)})")
    a = ap.parse_args(argv)
    if not a.render:
        cache = None if a.no_cache else RunCache(a.cache)
        data = M.sweep(lambda cases: run_cases(cases, workers=a.workers, serial=a.serial, desc="mechanisms",
                                               cache=cache)[0])
        with open(a.json, "w") as fh:
            json.dump(data, fh, indent=1)
        print(f"[mechanisms] wrote {a.json}")
    with open(a.json) as fh:
        data = json.load(fh)
    with open(a.doc, "w") as fh:
        fh.write(M.render(data, FIGS))
    print(f"[mechanisms] wrote {a.doc} and {FIGS / 'mechanisms_L.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
