"""The workspace's FMU manifest ``fmus.toml``: the one list of the FMUs this repository builds.

Each ``[[fmu]]`` entry names a model (its FMI modelIdentifier), the cargo crate that serves it
(the cdylib is cargo's name for it), its role in the closed loop (``plant``, ``motor`` or
``controller``) and, for a controller, the law key used on the command lines (``ABS``, ...): what
the code cannot say. The FMI versions it is built for and its FMI interfaces are the library's
own (``Entry.fmi``, ``Entry.interfaces``: what the built libraries serve, None before they are
built). Everything else about a model (variables, types, units, start values, ranges, value
references) is read from its modelDescription.xml (``fivebar.fmu.FMU``), never from here.

The manifest is parsed and checked once, by the packaging tool (packaging/src/manifest.rs): this
module reads the entries it prints, ``fmu-packaging --list --json --manifest <root>/fmus.toml``,
and, when the libraries are built, ``--resolve --lib-dir <target>/release`` for the versions and
interfaces they serve. The tool is ``<cargo target>/release/fmu-packaging``, which
``scripts/build-fmus`` builds; when it is missing (or too old to know ``--json``) it is built
here with ``cargo build --release -p fmu-packaging``. The package zip that ``fivebar.dist``
uploads to remote Dask workers carries those entries as ``manifest.json``, which is read where
there is no workspace.

The workspace root is ``$FIVEBAR_ROOT`` when set, else the nearest folder above this package that
holds ``fmus.toml`` and ``Cargo.toml`` (the repository, for the editable install that
``scripts/setup`` makes).

Command line (for the shell scripts)::

    python -m fivebar.manifest names        # the model identifiers, one a line
    python -m fivebar.manifest crates       # the cargo crates, each once
    python -m fivebar.manifest libraries    # the cdylib file names, each once
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib import resources
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

#: the file name of the entries shipped inside the package zip for remote workers
SHIPPED = "manifest.json"


class ManifestError(RuntimeError):
    pass


@dataclass(frozen=True)
class Entry:
    """One [[fmu]] entry as the packaging tool reads it, with what its library serves."""

    name: str
    crate: str
    library: str
    #: "plant", "motor" or "controller"
    role: str
    #: the controller's law key; None for the plant and the motor
    law: str | None
    #: the FMI versions its library serves it in (target/fmu/<name>.fmu for 2, target/fmu/fmi3/ for
    #: 3); None when the libraries are not built
    fmi: tuple[int, ...] | None = None
    #: the FMI interfaces its library serves: ("CoSimulation",) or ("CoSimulation", "ModelExchange");
    #: None when the libraries are not built
    interfaces: tuple[str, ...] | None = None

    @property
    def model_exchange(self) -> bool:
        if self.interfaces is None:
            raise ManifestError(f"the interfaces of {self.name} are its library's, which is not built: "
                                "run scripts/build-fmus")
        return "ModelExchange" in self.interfaces


@dataclass(frozen=True)
class Manifest:
    path: Path
    entries: tuple[Entry, ...]
    #: the packaging tool's JSON the entries were read from (what the package zip ships)
    json: str = ""

    def names(self) -> list[str]:
        return [e.name for e in self.entries]

    def with_role(self, role: str) -> list[Entry]:
        return [e for e in self.entries if e.role == role]

    @property
    def plant(self) -> str:
        return self.with_role("plant")[0].name

    @property
    def motor(self) -> str:
        return self.with_role("motor")[0].name

    @property
    def controllers(self) -> dict[str, str]:
        """Law key -> model identifier, in manifest order."""
        return {e.law: e.name for e in self.with_role("controller")}

    def crates(self) -> list[str]:
        return list(dict.fromkeys(e.crate for e in self.entries))

    def libraries(self) -> list[str]:
        return list(dict.fromkeys(e.library for e in self.entries))

    def entry(self, name: str) -> Entry:
        for e in self.entries:
            if e.name == name:
                return e
        raise ManifestError(f"{name} is not listed in {self.path} (have {self.names()})")

    def role_of(self, name: str) -> str:
        return self.entry(name).role

    def model_exchange(self) -> list[str]:
        """The FMUs that also have the Model Exchange interface, in manifest order."""
        return [e.name for e in self.entries if e.model_exchange]


def workspace_root() -> Path | None:
    """The fivebar workspace (see the module documentation), None outside of one."""
    env = os.environ.get("FIVEBAR_ROOT")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    for d in here.parents:
        if (d / "fmus.toml").is_file() and (d / "Cargo.toml").is_file():
            return d
    return None


def scripts_dir() -> Path:
    """The repository's command-line scripts (scripts/*.py): in the workspace, else next to the
    folder python/ that holds this package."""
    return (workspace_root() or Path(__file__).resolve().parents[2]) / "scripts"


def manifest_path() -> Path:
    """The workspace's fmus.toml (ManifestError outside of a workspace)."""
    root = workspace_root()
    if root is None:
        raise ManifestError(f"fmus.toml not found above {Path(__file__).resolve().parent}: use the package from "
                            "the fivebar repository (scripts/setup installs it editable) or set FIVEBAR_ROOT to it")
    return root / "fmus.toml"


def target_dir(root: Path) -> Path:
    """The cargo target directory of the workspace at `root`: $CARGO_TARGET_DIR (relative to
    root when relative), else root/target."""
    t = os.environ.get("CARGO_TARGET_DIR")
    if not t:
        return root / "target"
    return Path(t) if os.path.isabs(t) else root / t


def from_json(text: str, path: Path) -> Manifest:
    """The manifest of the packaging tool's JSON (``fmu-packaging --list --json``)."""
    try:
        doc = json.loads(text)
        def served(f, key):
            return tuple(f[key]) if key in f else None
        entries = tuple(Entry(f["name"], f["crate"], f["library"], f["role"], f["law"], served(f, "fmi"),
                              served(f, "interfaces")) for f in doc["fmu"])
    except (ValueError, KeyError, TypeError) as e:
        raise ManifestError(f"{path}: not the JSON of fmu-packaging --list --json ({e!r}); "
                            "rebuild the tool with scripts/build-fmus") from None
    return Manifest(path, entries, text)


def _run_tool(tool: Path, path: Path, lib_dir: Path | None = None) -> subprocess.CompletedProcess | None:
    """The tool's reading of the manifest at `path` (with what the libraries in `lib_dir` serve,
    when given); None when the tool is missing or does not know the options (an older build)."""
    if not tool.is_file():
        return None
    resolve = [] if lib_dir is None else ["--resolve", "--lib-dir", str(lib_dir)]
    r = subprocess.run([str(tool), "--list", "--json", *resolve, "--manifest", str(path)], capture_output=True,
                       text=True)
    return None if r.returncode == 2 else r


def read(path: Path, root: Path) -> Manifest:
    """The manifest file `path` as the packaging tool of the workspace at `root` reads and checks
    it (ManifestError with the tool's reason: the entry, the key and the remedy)."""
    tool = target_dir(root) / "release" / "fmu-packaging"
    r = _run_tool(tool, path)
    if r is None:
        print(f"[manifest] building the packaging tool that reads {path.name} "
              "(cargo build --release -p fmu-packaging)", file=sys.stderr)
        try:
            b = subprocess.run(["cargo", "build", "--release", "-q", "-p", "fmu-packaging"], cwd=root,
                               capture_output=True, text=True)
        except OSError as e:
            raise ManifestError(f"cannot run cargo to build {tool} ({e}); build it with scripts/build-fmus") from None
        if b.returncode != 0:
            raise ManifestError(f"cargo build --release -p fmu-packaging failed:\n{b.stderr.strip()}")
        r = _run_tool(tool, path)
        if r is None:
            raise ManifestError(f"{tool} does not read {path} with --list --json after cargo build; "
                                "run scripts/build-fmus")
    if r.returncode != 0:
        reason = r.stderr.strip().removeprefix("[build-fmus] ").removeprefix("fmus.toml: ")
        raise ManifestError(f"{path}: {reason}")
    m = from_json(r.stdout, path)
    lib_dir = target_dir(root) / "release"
    if not all((lib_dir / lib).is_file() for lib in m.libraries()):
        return m
    r = _run_tool(tool, path, lib_dir)
    if r is None or r.returncode != 0:
        reason = "an older packaging tool" if r is None else r.stderr.strip().removeprefix("[build-fmus] ")
        raise ManifestError(f"{path}: what the libraries in {lib_dir} serve cannot be read: {reason}")
    return from_json(r.stdout, path)


def to_json(m: Manifest) -> str:
    """`m` as the packaging tool's JSON (what the package zip ships as manifest.json): the text
    the tool printed, kept as read."""
    return m.json


@lru_cache(maxsize=None)
def load() -> Manifest:
    """The workspace's manifest, read once per process: the repository's fmus.toml through the
    packaging tool, else the entries shipped inside this package (see the module documentation)."""
    try:
        path = manifest_path()
    except ManifestError:
        shipped = resources.files(__package__).joinpath(SHIPPED)
        if not shipped.is_file():
            raise
        return from_json(shipped.read_text(), Path(str(shipped)))
    if not path.is_file():
        raise ManifestError(f"cannot read {path}: no such file")
    return read(path, path.parent)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    what = {"names": Manifest.names, "crates": Manifest.crates, "libraries": Manifest.libraries}
    if len(argv) != 1 or argv[0] not in what:
        print(f"usage: python -m fivebar.manifest {{{'|'.join(what)}}}", file=sys.stderr)
        return 2
    try:
        m = load()
    except ManifestError as e:
        print(f"[manifest] {e}", file=sys.stderr)
        return 1
    print("\n".join(what[argv[0]](m)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
