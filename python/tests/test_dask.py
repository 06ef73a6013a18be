"""The chapter-5 runs as Dask tasks: a LocalCluster of 2 worker processes gives the same numbers
as the serial run in this process, and each worker reuses its FMU instances across tasks."""

from conftest import require_fmus
from fivebar.cases import chapter5_grid
from fivebar.dist import run_cases


def test_dask_equals_serial_and_reuses_workers():
    require_fmus()
    grid = chapter5_grid()
    # short versions of 6 grid cases (two laws, several radii), 0.4 s each
    cases = [dict(c, duration=0.4) for c in (grid[0], grid[1], grid[5], grid[52], grid[60], grid[100])]
    serial, _ = run_cases(cases, serial=True, progress=False)
    dist, info = run_cases(cases, workers=2, progress=False)
    assert info["workers"] == 2
    assert len(info["pids"]) <= 2          # 6 tasks ran in at most 2 processes: instances reused
    for a, b in zip(serial, dist):
        assert a["id"] == b["id"]
        assert "error" not in a and "error" not in b
        assert a["norms"] == b["norms"]    # bit-identical
