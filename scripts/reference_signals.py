#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""Bit-level fingerprint of the closed loops through the FMUs (fivebar.fingerprint).

  .venv/bin/python scripts/reference_signals.py --write tests/reference/closed_loop_bits.csv.gz
  .venv/bin/python scripts/reference_signals.py --check tests/reference/closed_loop_bits.csv.gz
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fivebar.fingerprint import check, all_runs, write


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", type=Path)
    g.add_argument("--check", type=Path)
    ap.add_argument("--outputs-only", action="store_true", help="leave out the Real locals of the FMUs")
    a = ap.parse_args(argv)
    if a.write:
        write(a.write, all_runs(not a.outputs_only))
        print(f"[reference_signals] wrote {a.write}")
        return 0
    problems = check(a.check, record_locals=not a.outputs_only)
    for p in problems:
        print(f"[reference_signals] {p}")
    print(f"[reference_signals] {'bit-identical' if not problems else 'DIFFERENT'}")
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
