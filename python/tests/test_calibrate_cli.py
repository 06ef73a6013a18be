"""scripts/calibrate.py as a user runs it, as a process: --quick on Dask and --smoke on Dask and
with --serial write their JSON and page; a calibration killed after some runs and started again
with the same arguments recomputes none of the runs its run cache holds and ends with the result
of an uninterrupted one."""

import json
import math
import os
import signal
import subprocess
import sys
import time

from conftest import SCRIPTS, require_fmus
from fivebar import calibration as K
from fivebar.runcache import RunCache

CALIBRATE = str(SCRIPTS / "calibrate.py")


def _calibrate(tmp, name, *args, timeout=1500):
    """Runs calibrate.py with its JSON, page and run cache in tmp; returns (JSON, page text, stderr)."""
    j = tmp / f"{name}.json"
    r = subprocess.run([sys.executable, CALIBRATE, *args, "--json", str(j), "--cache", str(tmp / f"{name}_cache")],
                       capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return json.loads(j.read_text()), j.with_suffix(".md").read_text(), r.stderr


def _check_written(data, page, stderr):
    """The JSON has the fit, every table's predictions and the run cache's counts; the page shows
    each interval as the JSON gives it; the progress line was on stderr."""
    assert data["fit"]["params"] and set(data["predictions"]) == {K.FIT_TABLE, *K.HELD_OUT}
    for p in data["fit"]["params"]:
        row = next(ln for ln in page.splitlines() if ln.startswith(f"| {p['key']} |")).split("|")
        for col, which in ((4, "jacobian"), (5, "bootstrap")):
            lo, hi = p[f"ci_{which}"]
            if p[f"identified_{which}"]:
                assert 0 < lo <= hi < math.inf and row[col].strip() != "unbounded"
            else:
                assert [lo, hi] == [0.0, None] and row[col].strip() == "unbounded"
    c = data["cache"]
    assert c["hits"] + c["misses"] == c["requests"] and c["misses"] == data["timing"]["runs_computed"]
    assert "calibration:" in stderr and "from the cache" in stderr and "ETA" in stderr


def test_quick_calibration_on_dask_writes_json_and_page(tmp_path):
    """The documented --quick (a reduced grid) on 2 Dask workers: the path that raised
    OverflowError (unidentified parameters of the 5-parameter fit) runs to the end."""
    require_fmus()
    data, page, err = _calibrate(tmp_path, "quick", "--quick", "--workers", "2")
    _check_written(data, page, err)
    assert data["settings"]["quick"] and data["settings"]["workers"] == 2
    assert len(data["fit"]["params"]) == 5


def _entries(d):
    return {p.stem for p in RunCache(d).entries()}


def test_killed_calibration_resumes_without_recomputing(tmp_path):
    """--smoke on Dask (the reference, uninterrupted), then --smoke --serial killed (SIGKILL) once
    its run cache holds some runs, and started again with the same arguments. The restart
    computes exactly the runs the cache lacked: its misses plus the cached runs are the
    reference's runs, every cached run was hit, and the fit and the predictions are the
    reference's bit for bit (Dask and serial, resumed or not)."""
    require_fmus()
    ref, page, err = _calibrate(tmp_path, "ref", "--smoke", "--workers", "2")
    _check_written(ref, page, err)
    total = ref["cache"]["misses"]           # the distinct runs of the whole calibration
    assert ref["cache"]["distinct"] == total and total >= 20

    j, cache = tmp_path / "resumed.json", tmp_path / "resumed_cache"
    argv = [sys.executable, CALIBRATE, "--smoke", "--serial", "--json", str(j), "--cache", str(cache)]
    p = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.monotonic()
        while len(_entries(cache)) < total // 3:
            assert p.poll() is None, "the calibration ended before it was killed"
            assert time.monotonic() - t0 < 900, "no runs cached after 15 min"
            time.sleep(0.2)
        os.kill(p.pid, signal.SIGKILL)
    finally:
        p.wait(timeout=60)
    assert p.returncode == -signal.SIGKILL and not j.exists()
    cached = _entries(cache)
    assert 0 < len(cached) < total

    r = subprocess.run(argv, capture_output=True, text=True, timeout=1500)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    data = json.loads(j.read_text())
    _check_written(data, j.with_suffix(".md").read_text(), r.stderr)
    c = data["cache"]
    after = _entries(cache)
    # 0 of the cached runs recomputed: every one was asked for again and hit, and each computed
    # run is one the cache lacked (a new entry)
    assert cached <= after and len(after) == c["distinct"] == total
    assert c["misses"] == len(after) - len(cached) == total - len(cached)
    assert c["distinct_hits"] >= len(cached)
    # the result of the uninterrupted calibration
    for a, b in zip(data["fit"]["params"], ref["fit"]["params"]):
        assert (a["key"], a["value"], a["ci_jacobian"]) == (b["key"], b["value"], b["ci_jacobian"])
    assert data["predictions"] == ref["predictions"] and data["fit"]["delay"] == ref["fit"]["delay"]
