"""fmus.toml is the one list of the FMUs: the package reads it through the packaging tool, the
built FMUs are exactly its entries, and no .py, .rs or bash file of the repository hard-codes the
list again."""

import os
import re
import subprocess
import sys

import pytest

from conftest import require_fmus
from fivebar import manifest
from fivebar.fmu import FMU_DIR, FMU

ROOT = manifest.workspace_root()
M = manifest.load()
# where the names are declared or described, not listed for use: the manifest, the
# documentation and the model crates that serve the FMUs
EXEMPT = ("fmus.toml", "docs/", "fmu-plant/", "fmu-controller/")
WINDOW = 8  # lines


def _is_bash(path) -> bool:
    head = path.read_bytes()[:64]
    return head.startswith(b"#!") and b"bash" in head.split(b"\n", 1)[0]


def hard_coded_lists(text: str, bash: bool, names=None) -> list[int]:
    """1-based lines that complete, within WINDOW lines, a naming of every controller of the manifest:
    as string literals in Python and Rust, as words outside comments in bash. Naming the plant,
    the motor or one or two controllers (a test of one model) is not a list."""
    ctrl = list(M.controllers.values()) if names is None else names
    alt = "|".join(re.escape(n) for n in ctrl)
    pat = re.compile(rf"(?<![\w-])({alt})(?![\w-])" if bash else rf"[\"']({alt})[\"']")
    lines = text.splitlines()
    if bash:
        lines = [ln.split("#", 1)[0] for ln in lines]
    found = [set(pat.findall(ln)) for ln in lines]
    hits = []
    for j in range(len(lines)):
        if found[j] and set().union(*found[max(0, j - WINDOW + 1):j + 1]) >= set(ctrl):
            hits.append(j + 1)  # the line that completes the list
    return hits


def repo_sources():
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "--cached", "--others", "--exclude-standard"],
                         capture_output=True, text=True, check=True).stdout.split("\n")
    for rel in out:
        p = ROOT / rel
        if not rel or rel.startswith(EXEMPT) or not p.is_file():
            continue
        if p.suffix in (".py", ".rs"):
            yield rel, p, False
        elif p.suffix in ("", ".sh") and _is_bash(p):
            yield rel, p, True


def test_no_file_hard_codes_the_list_of_the_fmus():
    offenders = {}
    for rel, p, bash in repo_sources():
        hits = hard_coded_lists(p.read_text(errors="replace"), bash)
        if hits:
            offenders[rel] = hits[0]
    assert not offenders, ("these files list the FMUs again instead of reading fmus.toml "
                           f"(fivebar.manifest, fmu_packaging::Manifest): {offenders}")


def test_the_detector_finds_the_lists_it_is_meant_to_find():
    """The scan above can fail: the lists that existed before the manifest are found (built here
    from the manifest's names, so that this file does not hold such a list itself)."""
    names = M.names()
    rust = "pub const ALL: [&str; 6] = [" + ", ".join(f'"{n}"' for n in names) + "];"
    bash = "FMUS=(" + " ".join(names) + ")"
    python = "CONTROLLERS = {\n" + "".join(f'    "{k}": "{v}",\n' for k, v in M.controllers.items()) + "}\n"
    n = len(M.controllers)
    for text, is_bash, line in ((rust, False, 1), (bash, True, 1), (python, False, 1 + n)):
        assert hard_coded_lists(text, is_bash)[:1] == [line], text
    # not a list: one test case per model spread over the file, a comment in bash, identifiers
    spread = "\n".join(f'let x = "{n}";' + "\n" * WINDOW for n in names)
    assert hard_coded_lists(spread, False) == []
    assert hard_coded_lists("# " + " ".join(names), True) == []
    assert hard_coded_lists(" ".join(names), False) == []


def test_the_built_fmus_are_the_manifest():
    require_fmus(M.names())
    assert sorted(p.stem for p in FMU_DIR.glob("*.fmu")) >= sorted(M.names())
    for e in M.entries:
        f = FMU(e.name, e.role, instance_name=f"manifest-{e.name}")
        try:
            assert f.md.coSimulation.modelIdentifier == e.name
        finally:
            f.free()


def test_the_shell_scripts_read_the_manifest():
    r = subprocess.run([sys.executable, "-m", "fivebar.manifest", "names"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.split() == M.names(), r.stderr
    r = subprocess.run([sys.executable, "-m", "fivebar.manifest", "crates"], capture_output=True, text=True)
    assert r.stdout.split() == M.crates()
    r = subprocess.run([sys.executable, "-m", "fivebar.manifest", "everything"], capture_output=True, text=True)
    assert r.returncode == 2 and "usage" in r.stderr


def test_the_package_reads_the_packaging_tools_entries(fmus):
    """The entries are the packaging tool's JSON with what the built libraries serve, and the
    package writes them back byte for byte (the copy its zip ships to remote Dask workers); the
    versions and interfaces are those of the built FMUs."""
    lib_dir = manifest.target_dir(ROOT) / "release"
    tool = lib_dir / "fmu-packaging"
    r = subprocess.run([str(tool), "--list", "--json", "--resolve", "--lib-dir", str(lib_dir)], capture_output=True,
                       text=True, check=True)
    assert manifest.to_json(M) == r.stdout
    assert manifest.from_json(r.stdout, M.path) == M
    plain = subprocess.run([str(tool), "--list", "--json"], capture_output=True, text=True, check=True).stdout
    assert all(e.fmi is None and e.interfaces is None for e in manifest.from_json(plain, M.path).entries)
    for e in M.entries:
        assert e.fmi == tuple(v for v in (2, 3) if (FMU_DIR / ("" if v == 2 else "fmi3") / f"{e.name}.fmu").is_file())
        has_me = FMU(e.name, e.role, instance_name=f"manifest-me-{e.name}")
        try:
            assert e.model_exchange == (has_me.md.modelExchange is not None)
        finally:
            has_me.free()
    assert [e.law is None for e in M.entries] == [e.role != "controller" for e in M.entries]


def test_the_package_zip_carries_the_manifest_for_remote_workers(tmp_path):
    """Outside of a workspace (a remote worker with the uploaded zip on its path) the package
    reads the entries shipped in the zip."""
    from fivebar.dist import _package_zip
    env = {k: v for k, v in os.environ.items() if k != "FIVEBAR_ROOT"}
    # an isolated interpreter that imports the package from the zip alone, as a worker does
    code = ("import importlib.util, sys, zipimport\n"
            "spec = zipimport.zipimporter(sys.argv[1]).find_spec('fivebar')\n"
            "sys.modules['fivebar'] = pkg = importlib.util.module_from_spec(spec)\n"
            "spec.loader.exec_module(pkg)\n"
            "import fivebar.manifest as m\n"
            "M = m.load()\n"
            "print(m.__file__); print(m.workspace_root()); print(' '.join(M.names())); print(M.path)\n")
    r = subprocess.run([sys.executable, "-I", "-c", code, _package_zip()], cwd=tmp_path, env=env,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    module, root, names, path = r.stdout.splitlines()
    assert ".zip" in module and root == "None", r.stdout
    assert names.split() == M.names() and path.endswith(manifest.SHIPPED), r.stdout


GOOD = """
[[fmu]]
name = "P"
crate = "a"
role = "plant"
[[fmu]]
name = "M"
crate = "a"
role = "motor"
"""


@pytest.mark.parametrize("extra, message", [
    ('[[fmu]]\nname = "P"\ncrate = "b"\nrole = "controller"\nlaw = "X"\n', 'FMU "P" is listed twice'),
    ('[[fmu]]\nname = "C"\ncrate = "b"\nrole = "controller"\n', 'controller "C" has no law key'),
    ('[[fmu]]\nname = "C"\ncrate = "b"\nrole = "observer"\n',
     "unknown variant `observer`, expected one of `plant`, `motor`, `controller`"),
    ('[[fmu]]\nname = "C"\ncrate = "b"\nrole = "controller"\nlaw = "X"\ncolour = 1\n',
     "unknown field `colour`"),
    ('[[fmu]]\nname = "M2"\ncrate = "a"\nrole = "motor"\n', "exactly one"),
    ('[[fmu]]\nname = "C"\ncrate = "b"\nrole = "controller"\nlaw = "X"\nfmi = [2, 3]\n',
     "unknown field `fmi`"),
    ('[[fmu]]\nname = "C"\ncrate = "b"\nrole = "controller"\nlaw = "X"\nlibrary = "libb.so"\n',
     "unknown field `library`"),
])
def test_a_bad_manifest_is_refused_with_the_reason(tmp_path, extra, message):
    """The packaging tool's checks are the package's: the reason names the file, the entry or
    the key, and the remedy."""
    good, bad = tmp_path / "good.toml", tmp_path / "bad.toml"
    good.write_text(GOOD)
    bad.write_text(GOOD + extra)
    m = manifest.read(good, ROOT)
    # no library of crate "a" is built: the versions and interfaces are unknown, and say so
    assert m.names() == ["P", "M"] and m.entry("P").fmi is None and m.entry("P").library == "liba.so"
    with pytest.raises(manifest.ManifestError, match="not built"):
        m.entry("P").model_exchange
    with pytest.raises(manifest.ManifestError, match=re.escape(message)) as e:
        manifest.read(bad, ROOT)
    assert str(e.value).startswith(f"{bad}: ")
