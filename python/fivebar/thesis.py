"""Parser of the thesis's result tables (thesis.md, markdown with LaTeX cells such as
``$\\mathbf{9 . 6 7 7 3}$`` or ``$1.608 \\times 10^{-3}$``). Used to check the copy in
thesis_tables.py, and to locate the thesis."""

from __future__ import annotations

import os
import re
from pathlib import Path

from .fmu import ROOT


def thesis_path() -> Path | None:
    for p in (os.environ.get("FIVEBAR_THESIS"), ROOT.parent / "shared" / "thesis.md",
              Path("/work/shared/thesis.md")):
        if p and Path(p).is_file():
            return Path(p)
    return None


def _clean(c: str) -> str:
    for s in ("$", "\\mathbf", "\\mathrm", "\\operatorname", "{", "}", " ", "~"):
        c = c.replace(s, "")
    return re.sub(r"\\times10\^(-?\d+)", r"e\1", c)


def parse_tables(path) -> dict:
    lines = Path(path).read_text().splitlines()
    raw = {}
    i = 0
    while i < len(lines):
        m = re.match(r"^Table\s*(\d-\d+)", lines[i])
        if not m:
            i += 1
            continue
        j = i + 1
        while j < len(lines) and not lines[j].startswith("|"):
            j += 1
        rows = []
        while j < len(lines) and lines[j].startswith("|"):
            rows.append([_clean(c) for c in lines[j].strip().strip("|").split("|")])
            j += 1
        raw[m.group(1)] = rows
        i = j
    out = {}
    for name, rows in raw.items():
        if name == "2-1":
            continue
        data = {}
        for r in rows:
            if not r or not r[-1]:
                continue
            try:
                if name == "3-1":
                    if r[0] not in ("D", "U"):
                        continue
                    data[(r[0], int(r[1]))] = [float(x) for x in r[2:6]]
                elif name == "4-1":
                    if not r[0].startswith("Case"):
                        continue
                    data[int(r[0][4:])] = [float(x) for x in r[1:5]]
                else:
                    data[r[0]] = [float(x) for x in r[1:]]
            except ValueError:
                continue
        out[name] = data
    return out
