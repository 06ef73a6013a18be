#!/usr/bin/env -S sh -c 'exec "$(dirname "$0")/../.venv/bin/python" "$0" "$@"'
"""The closed loop as an SSP 1.0 package: the command line of fivebar.ssp (build, run, list).

  .venv/bin/python scripts/ssp.py build
  .venv/bin/python scripts/ssp.py run --engine libcosim --case readme --duration 10
  .venv/bin/python scripts/ssp.py run --engine ecos --case readme --duration 10
"""

import sys

from fivebar.ssp import main

if __name__ == "__main__":
    sys.exit(main())
