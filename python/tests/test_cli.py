"""The `fivebar` command of the installed venv (the console entry point of pyproject.toml,
installed by scripts/setup): `fivebar --help` lists every command, each `fivebar COMMAND --help`
has the options of its script (the same option strings as `python scripts/X.py --help`) and
examples, and an unknown command is refused with the valid choices. Run as processes."""

import re
import subprocess
import sys

import pytest

from fivebar.cli import COMMANDS
from fivebar.fmu import ROOT

FIVEBAR = ROOT / ".venv" / "bin" / "fivebar"


def run(args, exe=None, timeout=120):
    exe = [str(FIVEBAR)] if exe is None else exe
    return subprocess.run(exe + args, cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def options(help_text):
    """The option strings (--name) of an argparse help text, examples and epilogs left out."""
    body = help_text.split("\nexamples:\n")[0]
    return set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", body))


@pytest.fixture(scope="module", autouse=True)
def installed():
    if not FIVEBAR.is_file():
        pytest.fail(f"{FIVEBAR} is missing: scripts/setup installs the package with its console entry point "
                    f"(pip install -e .)", pytrace=False)


def test_fivebar_help_lists_every_command_with_an_example():
    r = run(["--help"])
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: fivebar")
    for c in COMMANDS:
        assert re.search(rf"^  {re.escape(c.name)}\s+\S", r.stdout, re.M), c.name
        assert f"  fivebar {c.name} {c.examples[0]}" in r.stdout


@pytest.mark.parametrize("command", [c for c in COMMANDS], ids=[c.name for c in COMMANDS])
def test_each_command_has_its_scripts_options_and_examples(command):
    r = run([command.name, "--help"])
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"usage: fivebar {command.name}"), r.stdout[:200]
    assert "\nexamples:\n" in r.stdout and all(f"  fivebar {command.name} {e}" in r.stdout for e in command.examples)
    script = command.script()
    own = run(["--help"], exe=[sys.executable, str(script)]) if script else \
        run(["--help"], exe=[sys.executable, "-m", command.target])
    assert own.returncode == 0, own.stderr
    assert options(r.stdout) == options(own.stdout) and len(options(own.stdout)) >= 3, \
        (options(r.stdout) ^ options(own.stdout))


def test_ssp_subcommands_answer_help_with_their_options():
    for sub in ("build", "run", "list"):
        r = run(["ssp", sub, "--help"])
        assert r.returncode == 0 and r.stdout.startswith(f"usage: fivebar ssp {sub}"), r.stdout + r.stderr
    assert "--engine" in run(["ssp", "run", "--help"]).stdout


def test_an_unknown_command_is_refused_with_the_valid_choices():
    r = run(["cosimulate"])
    assert r.returncode == 2
    assert "unknown command 'cosimulate'" in r.stderr and all(c.name in r.stderr for c in COMMANDS)
    r = run([])
    assert r.returncode == 2 and "usage: fivebar" in r.stdout
    # an unknown option of a command is its script's argparse error, which names the command
    r = run(["sweep", "--limits", "4"])
    assert r.returncode == 2 and "fivebar sweep" in r.stderr and "--limits" in r.stderr


def test_every_script_runs_from_the_shell_with_its_venv():
    """Every scripts/*.py is executable and starts the project's venv itself (the shebang runs
    ../.venv/bin/python, the Modelica check ../.venv-modelica/bin/python), so `scripts/X.py` works
    from any folder as `.venv/bin/python scripts/X.py` does."""
    import os
    import tempfile
    for script in sorted((ROOT / "scripts").glob("*.py")):
        first = script.read_text().splitlines()[0]
        venv = ".venv-modelica" if script.name == "modelica_check.py" else ".venv"
        assert first == f"#!/usr/bin/env -S sh -c 'exec \"$(dirname \"$0\")/../{venv}/bin/python\" \"$0\" \"$@\"'", \
            (script.name, first)
        assert os.access(script, os.X_OK), f"{script.name} is not executable"
        if not (ROOT / venv / "bin" / "python").exists():
            assert venv == ".venv-modelica", f"{ROOT / venv} is missing: run scripts/setup"
            continue  # no Python >= 3.12 here: scripts/setup made no .venv-modelica
        with tempfile.TemporaryDirectory() as elsewhere:
            r = subprocess.run([str(script), "--help"], cwd=elsewhere, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0 and "usage:" in r.stdout, (script.name, r.stderr[-500:])
