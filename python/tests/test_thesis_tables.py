"""The thesis's numbers used by docs/results_fmu.md are an exact copy of thesis.md's tables."""

import pytest

from fivebar.thesis import parse_tables, thesis_path
from fivebar.thesis_tables import TABLES


def test_copy_equals_thesis():
    p = thesis_path()
    if p is None:
        pytest.fail("thesis.md not found (expected ../shared/thesis.md next to the repository, "
                    "or FIVEBAR_THESIS)", pytrace=False)
    assert parse_tables(p) == TABLES


def test_averages_are_means_of_the_joint_norms():
    """Each 'average' table is the mean of the q1 and q2 columns of its companion table, except
    for cells the thesis itself misprints; those are listed here explicitly (found by this test)."""
    pairs = [("5-1", "5-2"), ("5-3", "5-4"), ("5-5", "5-6"), ("5-7", "5-8"), ("5-9", "5-10")]
    mismatches = []
    for full, avg in pairs:
        for row, vals in TABLES[avg].items():
            for i, law in enumerate(("ABS", "BS", "APD", "PD")):
                m = 0.5 * (TABLES[full][row][i] + TABLES[full][row][4 + i])
                if abs(m - vals[i]) > 6e-4:
                    mismatches.append((avg, row, law))
    # The thesis's own inconsistencies (kept as printed in the results):
    known = KNOWN_MISPRINTS
    assert sorted(mismatches) == sorted(known)


KNOWN_MISPRINTS = [
    ("5-2", "Upward/0", "APD"),   # printed 0.2398, mean of 0.3771 and 0.1125 is 0.2448
    ("5-4", "0.2/161", "APD"),    # printed 30.3963 (the 0.2/100 value again), mean is 33.1087
    ("5-10", "Line/0", "ABS"),    # printed 55.5791, mean of 60.4127 and 50.7545 is 55.5836
]
