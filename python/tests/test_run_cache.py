"""The persistent run cache (fivebar.runcache) under fivebar.dist.run_cases: a hit is the run's
result bit for bit and runs nothing; the key sees every parameter and the FMUs' binaries, and
ignores the labels (id), the FMUs' folder and the engine; entries are written whole."""

import json
import shutil
import zipfile

import pytest

from conftest import require_fmus
from fivebar import dist, fmu
from fivebar import runcache as RC
from fivebar.cases import chapter5_grid
from fivebar.dist import run_cases


def _short_cases():
    g = chapter5_grid()
    return [dict(c, duration=0.4) for c in (g[0], g[5], g[52])]


def test_hits_are_bit_identical_and_run_nothing(tmp_path, monkeypatch):
    require_fmus()
    cases = _short_cases()
    cases.append(dict(cases[0], id="the first case again"))
    cache = RC.RunCache(tmp_path)
    first, info = run_cases(cases, serial=True, progress=False, cache=cache)
    # the repeated case ran once: 3 runs, 3 entries
    assert info["cache"] == {"hits": 1, "misses": 3, "dir": str(tmp_path)}
    assert len(cache.entries()) == 3 and cache.writes == 3
    assert first[3]["norms"] == first[0]["norms"] and first[3]["id"] == "the first case again"

    def no_run(c):
        raise AssertionError(f"run_case called for {c['id']}: it is in the cache")
    monkeypatch.setattr(dist, "run_case", no_run)
    again = RC.RunCache(tmp_path)
    second, info = run_cases(cases, serial=False, progress=False, cache=again)   # no Dask cluster needed
    assert info["cache"]["hits"] == 4 and info["cache"]["misses"] == 0
    assert again.stats()["hits"] == 3 and again.stats()["misses"] == 0
    for a, b, c in zip(first, second, cases):
        assert b["cached"] is True and b["id"] == c["id"] and b["case"] == c
        assert a["norms"] == b["norms"]           # the doubles round-trip exactly
        assert a["final_phi_norm"] == b["final_phi_norm"]


def test_key_sees_every_parameter_and_not_the_labels():
    require_fmus()
    c = _short_cases()[0]
    k = RC.case_key(c)
    # labels, the FMUs' folder and the engine (bit-identical engines share the entries)
    assert RC.case_key(dict(c, id="other", fmu_dir="/elsewhere", engine="native")) == k
    changed = [
        dict(c, param=c["param"] + ["controller.noise_seed=2"]),
        dict(c, param=c["param"] + ["plant.friction_coulomb1=0.5"]),
        dict(c, formulation="ode"),
        dict(c, duration=0.48),
        dict(c, load=100),
        dict(c, settings=dict(c["settings"], tau=0.05)),
        dict(c, controller="PD"),                      # another law, another controller FMU
        dict(c, some_future_option=1),                 # any new key of a case enters the key
    ]
    keys = {RC.case_key(x) for x in changed}
    assert k not in keys and len(keys) == len(changed)


def _rezip(src, dst, touch_library=False):
    """A copy of an FMU written again (new zip timestamps); touch_library: one byte appended to its
    binaries, as a rebuild with changed code would."""
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zo:
        for info in zi.infolist():
            data = zi.read(info.filename)
            if touch_library and info.filename.startswith("binaries/") and info.filename.endswith(".so"):
                data += b"\0"
            zo.writestr(zipfile.ZipInfo(info.filename, date_time=(2001, 2, 3, 4, 5, 6)), data)


def test_a_rebuilt_fmu_invalidates_the_key(tmp_path, monkeypatch):
    require_fmus()
    c = _short_cases()[0]
    k = RC.case_key(c)
    orig = fmu.FMU_DIR / f"{fmu.PLANT}.fmu"
    same, rebuilt = tmp_path / "same", tmp_path / "rebuilt"
    for d in (same, rebuilt):
        shutil.copytree(fmu.FMU_DIR, d, ignore=shutil.ignore_patterns("fmi3", "*.ssp"))
    # the same binaries zipped again elsewhere: the same key
    _rezip(orig, same / f"{fmu.PLANT}.fmu")
    monkeypatch.setattr(fmu, "FMU_DIR", same)
    assert RC.case_key(c) == k
    # the plant's library changed: another key
    _rezip(orig, rebuilt / f"{fmu.PLANT}.fmu", touch_library=True)
    monkeypatch.setattr(fmu, "FMU_DIR", rebuilt)
    assert RC.case_key(c) != k


def test_torn_or_foreign_entries_are_misses_and_rewritten(tmp_path):
    require_fmus()
    c = _short_cases()[0]
    cache = RC.RunCache(tmp_path)
    p = cache.path(cache.key(c))
    p.parent.mkdir(parents=True)
    p.write_text('{"key": "half a fi')
    res, info = run_cases([c], serial=True, progress=False, cache=cache)
    assert info["cache"]["misses"] == 1 and "norms" in res[0]
    entry = json.loads(p.read_text())
    assert entry["result"]["norms"] == res[0]["norms"] and entry["material"]["case"]["task"] == "circle"
    assert not list(p.parent.glob("*.tmp"))


def test_a_case_value_without_a_canonical_form_is_refused():
    require_fmus()
    c = dict(_short_cases()[0], settings={"tau": object()})
    with pytest.raises(TypeError, match="canonical JSON"):
        RC.case_key(c)
