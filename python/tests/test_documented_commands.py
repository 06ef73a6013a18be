"""Every command line of README.md and docs/python.md runs as written, read from the documents
themselves: the code spans and the lines of code blocks whose first word is `.venv/bin/...`,
`.venv-modelica/bin/...`, `fivebar`, `cargo run` or an executable of scripts/. A long command gets
one of its own documented options that shortens it (SHORTER: a short --duration, --limit, the
chapter-3 part of reproduce with its outputs outside docs/); the few that cannot run inside the test
suite are listed in EXCLUDED with the reason, and a command that is neither run nor excluded cannot
exist: every one found is one of the two."""

import os
import re
import shlex
import subprocess

import pytest

from conftest import require_fmus
from fivebar.fmu import ROOT

DOCS = [ROOT / "README.md", ROOT / "docs" / "python.md"]

# (prefix of the command, why the test does not run it)
EXCLUDED = [
    ("scripts/run", "the main job (setup, build, the README run, the figures and the GIF); the commands it runs are run here"),
    ("scripts/test", "the test suite, which runs this test"),
    ("scripts/setup", "run by scripts/test before everything else"),
    ("scripts/build-fmus", "run by scripts/test before pytest"),
    ("scripts/bench", "regenerates docs/performance.md: an hour of benchmarks"),
    (".venv/bin/python bench/native.py", "the native engine's benchmarks for docs/performance.md: minutes of timed runs"),
    ("scripts/valgrind-fmus", "run by scripts/test (100 cycles) after pytest"),
    (".venv/bin/python -m pytest", "this test suite"),
    (".venv-modelica/bin/python scripts/modelica_check.py", "run by scripts/test after pytest"),
    ("cargo run --release -p fivebar-core --example reproduce_ch5 -- --full --out docs/results.md",
     "rewrites docs/results.md over minutes; its command line is tested by core/tests/examples_cli.rs"),
]
NEEDS_CLUSTER = "--scheduler"  # a command with an existing Dask scheduler's address: none runs here


def shorter(words):
    """The documented options that shorten a command (added only where the command has none)."""
    if words[0].endswith("/fivebar"):
        cmd, rest = (words[1] if len(words) > 1 else ""), words[2:]
    elif words[0].startswith("scripts/"):
        cmd, rest = os.path.basename(words[0])[:-3].replace("_", "-"), words[1:]
    elif words[:2] == [".venv/bin/python", "-m"] or len(words) < 2:
        return []
    elif words[0] == ".venv/bin/python":
        cmd, rest = os.path.basename(words[1])[:-3].replace("_", "-"), words[2:]
    else:
        return []
    has = set(rest)
    add = []
    if cmd in ("cosim", "dae-vs-ode") and "--duration" not in has:
        add += ["--duration", "0.4"]
    if cmd == "cosim" and "--no-progress" not in has:
        add += ["--no-progress"]
    if cmd == "sweep" and "--limit" not in has:
        add += ["--limit", "2"]
    if cmd == "ssp" and rest[:1] == ["run"] and "--duration" not in has:
        add += ["--duration", "0.2"]
    if cmd == "reproduce" and "--only" not in has:
        add += ["--only", "ch3", "--no-figures", "--out", "out/test_results_fmu.md", "--json", "out/test_reproduce.json"]
    if cmd == "animate" and "--duration" not in has:
        add += ["--duration", "1", "--fps", "5"]
    if cmd == "calibrate" and "--render" not in has and "--quick" not in has:
        add += ["--quick"]
    return add


def executable(word):
    p = ROOT / word
    return p.is_file() and os.access(p, os.X_OK)


def is_command(line):
    """A command line: an executable of the project with at least one argument; a bare name (a
    heading's `scripts/ssp.py`, the package `fivebar`) is a reference to the file, except the
    project's bash commands (scripts/run, scripts/test, ...), which take no arguments."""
    words = line.split()
    if not words:
        return False
    w = words[0]
    program = (w.startswith(".venv/bin/") or w.startswith(".venv-modelica/bin/") or w == "fivebar"
               or line.startswith("cargo run ") or (w.startswith("scripts/") and executable(w)))
    bash = w.startswith("scripts/") and executable(w) and not w.endswith(".py")
    return program and (len(words) > 1 or bash)


def expand(cmd):
    """A template's instances: COMMAND is every fivebar command, NAME (of `cargo run ... --example
    NAME`) every Rust example."""
    from fivebar.cli import COMMANDS as CLI
    if " COMMAND " in f" {cmd} ":
        return [cmd.replace("COMMAND", c.name) for c in CLI]
    if "--example NAME" in cmd:
        names = sorted(p.stem if p.suffix == ".rs" else p.name for p in (ROOT / "core" / "examples").iterdir()
                       if (p.suffix == ".rs") or (p / "main.rs").is_file())
        return [cmd.replace("--example NAME", f"--example {n}") for n in names]
    return [cmd]


def documented_commands(doc):
    text = doc.read_text()
    found = []
    for block in re.findall(r"```[^\n]*\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = " ".join(line.split("#")[0].split())  # without the shell comment
            if is_command(line):
                found.extend(expand(line))
    prose = re.sub(r"```.*?```", "", text, flags=re.S)
    for span in re.findall(r"`([^`]+)`", prose):
        span = " ".join(span.replace("\\|", "|").split())
        if is_command(span):
            found.extend(expand(span))
    return found


def all_commands():
    out = []
    for doc in DOCS:
        for c in documented_commands(doc):
            if c not in out:
                out.append(c)
    return out


COMMANDS = all_commands()


def excluded(cmd):
    if NEEDS_CLUSTER in cmd.split():
        return "needs a running Dask scheduler at the given address"
    for prefix, why in EXCLUDED:
        if cmd == prefix or cmd.startswith(prefix + " "):
            return why
    return None


def test_the_documents_have_commands_and_each_is_run_or_excluded_with_a_reason():
    per_doc = {d.name: documented_commands(d) for d in DOCS}
    assert all(len(v) >= 5 for v in per_doc.values()), per_doc
    run = [c for c in COMMANDS if not excluded(c)]
    assert len(run) >= 15, run
    # the fivebar form is what the documents show for the Python commands
    assert any(c.startswith(".venv/bin/fivebar cosim") for c in COMMANDS)
    assert not any(c.startswith(".venv/bin/python scripts/") for c in COMMANDS), \
        "the documents show the fivebar command (or scripts/X.py) for the Python scripts"


@pytest.fixture(scope="module")
def readme_csv():
    """out/readme.csv, which `fivebar animate out/readme.csv` reads: scripts/run writes it; a short
    README run here when it is absent."""
    require_fmus()
    csv = ROOT / "out" / "readme.csv"
    if not csv.is_file():
        r = subprocess.run([str(ROOT / ".venv" / "bin" / "fivebar"), "cosim", "--controller", "ABS", "--task", "circle",
                            "--radius", "0.15", "--frequency", "0.1", "--load", "100", "--duration", "0.4",
                            "--no-plots", "--no-progress", "--out", str(ROOT / "out"), "--stem", "readme"],
                           cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
    return csv


@pytest.mark.parametrize("cmd", [c for c in COMMANDS if not excluded(c)])
def test_documented_command_runs_as_written(cmd, readme_csv):
    words = shlex.split(cmd)
    if words[0] == "fivebar":
        words[0] = ".venv/bin/fivebar"
    words += shorter(words)
    created = [ROOT / n for n in ("rust.csv", "my_loop.csv") if not (ROOT / n).exists()]
    try:
        r = subprocess.run(words, cwd=ROOT, capture_output=True, text=True, timeout=900)
    finally:
        for p in created:
            p.unlink(missing_ok=True)
    assert r.returncode == 0, f"{' '.join(words)} exited {r.returncode}:\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
