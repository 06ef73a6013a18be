"""The `fivebar` command (console entry point of pyproject.toml): one subcommand per script of
scripts/, each run through that script's own argument handling, so a subcommand has exactly the
options of its script and follows every change to it.

  fivebar cosim ...        scripts/cosim.py
  fivebar dae-vs-ode ...   scripts/dae_vs_ode.py
  fivebar ssp ...          scripts/ssp.py (build, run, list)
  fivebar sweep ...        scripts/sweep.py
  fivebar calibrate ...    scripts/calibrate.py
  fivebar reproduce ...    scripts/reproduce.py
  fivebar animate CSV      fivebar.animate (the linkage of a run, as a GIF)

A script's `main(argv)` is called with the arguments after the subcommand; a script without one
is run as `__main__` with sys.argv set. argparse's program name is `fivebar <command>`, and
`--help` ends with the subcommand's examples.
"""

from __future__ import annotations

import argparse
import importlib.util
import inspect
import runpy
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .manifest import scripts_dir

# the command-line scripts of the repository (scripts/*.py) that the subcommands run
SCRIPTS = scripts_dir()


@dataclass(frozen=True)
class Command:
    """A subcommand: the script it runs (a file of scripts/, or a module of the package), what it
    does, and examples (arguments after `fivebar <name>`)."""

    name: str
    target: str
    summary: str
    examples: tuple[str, ...] = field(default_factory=tuple)

    def script(self) -> Path | None:
        return SCRIPTS / self.target if self.target.endswith(".py") else None


COMMANDS: tuple[Command, ...] = (
    Command("cosim", "cosim.py", "one closed-loop co-simulation controller -> DCMotors -> ParallelRobot through the "
            "FMUs: CSV, figures, the thesis's error norms, the time breakdown",
            ("--controller ABS --task circle --radius 0.15 --frequency 0.1 --load 100 --duration 2",
             "--controller PD --task square --load 0 --fmi 3 --no-plots",
             "--twin --duration 2 --out out/twin")),
    Command("dae-vs-ode", "dae_vs_ode.py", "the same loop with the GGL DAE, index-1 DAE, reduced ODE and the "
            "Model Exchange plant: max |dq| between them and the constraint residuals",
            ("--duration 1", "--controller APD --task line --duration 1 --json out/dae_vs_ode.json")),
    Command("ssp", "ssp.py", "the closed loop as an SSP 1.0 package: build it, run it in an SSP master, list the cases",
            ("build", "run --engine libcosim --law ABS --case readme --duration 2", "list")),
    Command("sweep", "sweep.py", "the chapter-5 grid (208 runs) on a Dask cluster",
            ("--workers 2", "--serial --limit 4", "--scheduler tcp://127.0.0.1:8786")),
    Command("calibrate", "calibrate.py", "friction, play, encoder noise and delay fitted to Table 5-5 on Dask "
            "(docs/calibration.md)",
            ("--render", "--quick --serial", "--workers 2")),
    Command("reproduce", "reproduce.py", "chapters 3, 4, 5 through the FMUs on Dask into docs/results_fmu.md",
            ("--only ch3 --serial --out out/results_ch3.md --json out/reproduce_ch3.json", "--workers 2")),
    Command("animate", "fivebar.animate", "a GIF of the linkage of a run drawn from its CSV: base, links, joints, "
            "the end-effector trail against the reference path, the time",
            ("out/readme.csv", "out/readme.csv --fps 10 --duration 5 --out out/readme_robot.gif")),
)

BY_NAME = {c.name: c for c in COMMANDS}


def examples_text(c: Command) -> str:
    return "examples:\n" + "\n".join(f"  fivebar {c.name} {e}" for e in c.examples) + "\n"


def top_parser() -> argparse.ArgumentParser:
    lines = [f"  {c.name:<11} {c.summary}" for c in COMMANDS]
    epilog = ("commands:\n" + "\n".join(lines) + "\n\n`fivebar COMMAND --help` shows a command's options and "
              "examples.\n\nexamples:\n" + "\n".join(f"  fivebar {c.name} {c.examples[0]}" for c in COMMANDS)
              + "\n\nThe FMUs come from target/fmu (scripts/build-fmus); docs/python.md describes every command.")
    ap = argparse.ArgumentParser(prog="fivebar", description="The Python side of the five-bar robot project: "
                                 "closed loops through the FMUs, the thesis's tables, Dask sweeps, SSP, animations.",
                                 epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", nargs="?", metavar="COMMAND", help="one of: " + ", ".join(BY_NAME))
    ap.add_argument("args", nargs=argparse.REMAINDER, help="the command's own options (fivebar COMMAND --help)")
    return ap


def _with_examples(c: Command):
    """Appends the subcommand's examples to every help argparse prints while the script runs."""
    orig = argparse.ArgumentParser.format_help

    def format_help(self):
        text = orig(self)
        return text if "examples:\n  fivebar" in text else text.rstrip("\n") + "\n\n" + examples_text(c)

    return orig, format_help


def run_command(c: Command, argv: list[str]) -> int:
    """Runs the script of `c` with `argv` (the arguments after the subcommand); its exit status."""
    orig, patched = _with_examples(c)
    old_argv = sys.argv
    sys.argv = [f"fivebar {c.name}", *argv]
    argparse.ArgumentParser.format_help = patched
    try:
        path = c.script()
        if path is None:
            module = importlib.import_module(c.target)
            return int(module.main(argv) or 0)
        if not path.is_file():
            print(f"fivebar {c.name}: {path} is missing (the package is installed from a repository checkout: "
                  f"pip install -e .)", file=sys.stderr)
            return 2
        spec = importlib.util.spec_from_file_location(f"fivebar_script_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
        main = getattr(module, "main", None)
        if main is None:
            runpy.run_path(str(path), run_name="__main__")
            return 0
        if inspect.signature(main).parameters:
            return int(main(argv) or 0)
        return int(main() or 0)  # a main() that reads sys.argv itself (set above)
    except SystemExit as e:
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    finally:
        argparse.ArgumentParser.format_help = orig
        sys.argv = old_argv


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = top_parser()
    if not argv or argv[0] in ("-h", "--help"):
        ap.print_help()
        return 0 if argv else 2
    name = argv[0]
    if name not in BY_NAME:
        print(f"fivebar: unknown command {name!r}; the commands are: {', '.join(BY_NAME)} "
              f"(fivebar --help describes them)", file=sys.stderr)
        return 2
    return run_command(BY_NAME[name], argv[1:])



if __name__ == "__main__":
    sys.exit(main())
