#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Writes docs/model_selection.md: the calibrations of the candidate sets side by side, the
cross-validation of the selected one, and the equivalent lag of the twin against f
(fivebar.selection). Reads calibration JSONs only.

  .venv/bin/python scripts/select_twin.py --run "friction, play, noise, delay=docs/calibration_s0.json" \\
      --run "... + clock (slow)=docs/calibration.json" --selected "... + clock (slow)" \\
      --cv 5-3=docs/calibration_cv_5-3.json --cv 5-7=docs/calibration_cv_5-7.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from fivebar import selection as S
from fivebar.fmu import ROOT


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", action="append", required=True, metavar="NAME=JSON",
                    help="a candidate set's calibration fitted to Table 5-5 (repeat)")
    ap.add_argument("--selected", required=True, help="the NAME of the twin")
    ap.add_argument("--cv", action="append", default=[], metavar="TABLE=JSON",
                    help="the selected set fitted to TABLE (repeat); the 5-5 fit is the selected run")
    ap.add_argument("--doc", default=str(ROOT / "docs" / "model_selection.md"))
    a = ap.parse_args(argv)
    runs = {}
    for item in a.run:
        name, _, path = item.rpartition("=")
        runs[name] = json.loads(Path(path).read_text())
    if a.selected not in runs:
        raise SystemExit(f"--selected {a.selected!r} is none of the runs: {list(runs)}")
    cv = {"5-5": runs[a.selected]}
    for item in a.cv:
        t, _, path = item.partition("=")
        cv[t] = json.loads(Path(path).read_text())
    rates = json.loads((ROOT / "docs" / "mechanisms.json").read_text())["rms_rates_deg_s"]
    text = S.render(runs, a.selected, cv, rates, ROOT / "docs" / "figures" / "calibration")
    Path(a.doc).write_text(text)
    print(f"[select_twin] wrote {a.doc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
