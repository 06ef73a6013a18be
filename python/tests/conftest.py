"""Shared fixtures. The FMUs must exist (scripts/test builds them first with scripts/build-fmus):
a missing FMU fails the tests that need it with a clear message, it never skips them."""

import pytest

from fivebar.fmu import ALL_FMUS, FMU_DIR
from fivebar.manifest import scripts_dir

# the command-line scripts (scripts/*.py) that tests run as subprocesses
SCRIPTS = scripts_dir()


def require_fmus(names=ALL_FMUS):
    missing = [n for n in names if not (FMU_DIR / f"{n}.fmu").is_file()]
    if missing:
        pytest.fail(f"FMUs missing in {FMU_DIR}: {missing}; build them with scripts/build-fmus "
                    f"(scripts/test does this before pytest)", pytrace=False)


@pytest.fixture(scope="session")
def fmus():
    require_fmus()
    return {n: FMU_DIR / f"{n}.fmu" for n in ALL_FMUS}


def rust_example(name: str):
    """Builds the fivebar-core example `name` (release) and returns the path of its binary."""
    import subprocess
    from fivebar.fmu import ROOT, TARGET
    r = subprocess.run(["cargo", "build", "--release", "-q", "-p", "fivebar-core", "--example", name],
                       cwd=ROOT, capture_output=True, text=True, timeout=3000)
    assert r.returncode == 0, r.stderr
    return TARGET / "release" / "examples" / name
