"""The README closed loop and the DAE-vs-ODE loop through the built FMUs give, at every step, the
same bits in every Real output and local as the code that made tests/reference/closed_loop_bits.csv.gz
(scripts/reference_signals.py --write). A refactor must keep this test green; a change of
behaviour must regenerate the fingerprint in the same commit and say why."""

import gzip

import numpy as np

from pathlib import Path

from fivebar import fingerprint as rs

REF = Path(__file__).resolve().parents[2] / "tests" / "reference" / "closed_loop_bits.csv.gz"


def test_every_output_at_every_step_is_bit_identical_to_the_reference(fmus):
    problems = rs.check(REF)
    assert not problems, "\n".join(problems)


def test_the_check_sees_a_one_bit_change(fmus, tmp_path):
    """A fingerprint of the README run with one output changed in its last bit at step 1000
    is reported at exactly that step and FMU."""
    cols, t, data = rs.readme_run()
    bent = data.copy()
    k = cols.index("controller.Va1")
    bent[1000, k] = np.nextafter(bent[1000, k], np.inf)
    path = tmp_path / "bent.csv.gz"
    rs.write(path, {"readme": (cols, t, bent)})
    with gzip.open(path, "rt") as f:
        assert sum(1 for line in f if line.startswith("readme,")) == len(t)
    problems = rs.check(path, {"readme": (cols, t, data)})
    assert problems == ["readme: first difference at step 1000 (t = 0.8000 s) in the outputs of ['controller']"]
