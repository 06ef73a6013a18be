"""The workspace's FMU manifest ``fmus.toml``: the one list of the FMUs this repository builds.

Each ``[[fmu]]`` entry names a model (its FMI modelIdentifier), the cargo crate and cdylib that
serve it, its role in the closed loop (``plant``, ``motor`` or ``controller``) and, for a
controller, the law key used on the command lines (``ABS``, ...). Everything else about a model
(variables, types, units, start values, ranges, value references) is read from its
modelDescription.xml (``fivebar.fmu.FMU``), never from here.

The workspace root is ``$FIVEBAR_ROOT`` when set, else the nearest folder above this package that
holds ``fmus.toml`` and ``Cargo.toml`` (the repository, for the editable install that
``scripts/setup`` makes), else this package's own folder when a copy of ``fmus.toml`` ships in it
(the package zip that ``fivebar.dist`` uploads to remote Dask workers).

Command line (for the shell scripts)::

    python -m fivebar.manifest names        # the model identifiers, one a line
    python -m fivebar.manifest crates       # the cargo crates, each once
    python -m fivebar.manifest libraries    # the cdylib file names, each once
"""

from __future__ import annotations

import os
import sys
import tomllib
from importlib import resources
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

ROLES = ("plant", "motor", "controller")
_KEYS = {"name", "crate", "library", "role", "law", "fmi", "interfaces"}
INTERFACES = ("CoSimulation", "ModelExchange")


class ManifestError(RuntimeError):
    pass


@dataclass(frozen=True)
class Entry:
    name: str
    crate: str
    library: str
    role: str
    law: str | None = None
    #: the FMI versions the FMU is built for (target/fmu/<name>.fmu for 2, target/fmu/fmi3/ for 3)
    fmi: tuple[int, ...] = (2,)
    #: the FMI interfaces: ("CoSimulation",) or ("CoSimulation", "ModelExchange")
    interfaces: tuple[str, ...] = ("CoSimulation",)

    @property
    def model_exchange(self) -> bool:
        return "ModelExchange" in self.interfaces


@dataclass(frozen=True)
class Manifest:
    path: Path
    entries: tuple[Entry, ...]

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


def parse(text: str, path: Path = Path("fmus.toml")) -> Manifest:
    """Parses and checks a manifest; the checks are those of packaging's Rust reader
    (packaging/src/manifest.rs): unique names and law keys, a law for each controller and for
    nothing else, one library per crate, exactly one plant and one motor."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ManifestError(f"{path}: {e}") from None
    extra = set(doc) - {"fmu"}
    if extra:
        raise ManifestError(f"{path}: unknown top-level keys {sorted(extra)}; only [[fmu]] tables belong here")
    entries = []
    for i, t in enumerate(doc.get("fmu", [])):
        unknown = set(t) - _KEYS
        missing = {"name", "crate", "library", "role"} - set(t)
        if unknown or missing:
            raise ManifestError(f"{path}: [[fmu]] #{i + 1} ({t.get('name', '?')}): unknown keys {sorted(unknown)}, "
                                f"missing keys {sorted(missing)}; the keys are {sorted(_KEYS)}")
        if t["role"] not in ROLES:
            raise ManifestError(f"{path}: {t['name']}: role = {t['role']!r}; use one of {list(ROLES)}")
        if (t["role"] == "controller") != ("law" in t):
            raise ManifestError(f"{path}: {t['name']}: role {t['role']} "
                                f"{'needs a law key' if t['role'] == 'controller' else 'has a law key'}; "
                                "exactly the controllers have law = \"...\"")
        fmi = t.get("fmi", [2])
        if (not isinstance(fmi, list) or not fmi or len(set(fmi)) != len(fmi)
                or any(v not in (2, 3) for v in fmi)):
            raise ManifestError(f"{path}: {t['name']}: fmi = {fmi!r}; use [2], [3] or [2, 3] "
                                "(the FMI versions to build it for)")
        interfaces = t.get("interfaces", ["CoSimulation"])
        if (not isinstance(interfaces, list) or "CoSimulation" not in interfaces
                or len(set(interfaces)) != len(interfaces) or any(i not in INTERFACES for i in interfaces)):
            raise ManifestError(f"{path}: {t['name']}: interfaces = {interfaces!r}; use [\"CoSimulation\"] or "
                                "[\"CoSimulation\", \"ModelExchange\"]")
        entries.append(Entry(t["name"], t["crate"], t["library"], t["role"], t.get("law"), tuple(fmi),
                             tuple(interfaces)))
    for attr in ("name", "law"):
        vals = [getattr(e, attr) for e in entries if getattr(e, attr) is not None]
        dup = sorted({v for v in vals if vals.count(v) > 1})
        if dup:
            raise ManifestError(f"{path}: {attr} {dup} listed more than once; list each FMU once")
    for e in entries:
        other = next((o for o in entries if o.crate == e.crate and o.library != e.library), None)
        if other:
            raise ManifestError(f"{path}: crate {e.crate} has library {e.library} for {e.name} and {other.library} "
                                f"for {other.name}; a crate builds one cdylib")
    for role in ("plant", "motor"):
        n = sum(e.role == role for e in entries)
        if n != 1:
            raise ManifestError(f"{path}: {n} FMUs with role {role}; the closed loop needs exactly one")
    return Manifest(path, tuple(entries))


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


@lru_cache(maxsize=None)
def load() -> Manifest:
    """The workspace's manifest, read once per process: the repository's fmus.toml, else the copy
    shipped inside this package (see the module documentation)."""
    try:
        path = manifest_path()
    except ManifestError:
        shipped = resources.files(__package__).joinpath("fmus.toml")
        if not shipped.is_file():
            raise
        return parse(shipped.read_text(), Path(str(shipped)))
    try:
        text = path.read_text()
    except OSError as e:
        raise ManifestError(f"cannot read {path}: {e}") from None
    return parse(text, path)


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
