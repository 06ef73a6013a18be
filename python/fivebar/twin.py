"""The calibrated virtual robot ("twin"): the named preset of FMU start values that
scripts/calibrate.py identified against the thesis's measured tables (docs/calibration.json, its
"twin" entry; documented in docs/calibration.md).

The preset is the chapter-5 virtual experiment (cases.TRACKING_EXP: sections 5.1/5.3 settings, the
motor's voltage dead zone and the controller's compensation of it) plus the calibrated values:
drive-train friction and play of the ParallelRobot (or the DCMotors' friction), the controller's
encoder noise with its seed and its computation delay, and the plant formulation of the fit.

  from fivebar.twin import preset_param_args
  loop.run(...)  # with apply_param_args(loop, params, preset_param_args())

scripts/cosim.py --twin runs the README loop with it; the SSP parameter set ssp/parameters/twin.*
is written from it (fivebar.ssp.ssp_cases).
"""

from __future__ import annotations

import json
from pathlib import Path

from . import cases as C
from .fmu import ROOT

PRESET_JSON = ROOT / "docs" / "calibration.json"
NAME = "twin"


def load_preset(path: Path | None = None) -> dict | None:
    """The preset {"values": {role: {FMU variable: value}}, "formulation", ...}, or None when no
    calibration has been committed."""
    p = Path(path) if path else PRESET_JSON
    if not p.is_file():
        return None
    return json.loads(p.read_text()).get("twin")


def preset_param_args(path: Path | None = None) -> list[str]:
    """The preset as role-qualified --param items ("plant.friction_coulomb1=0.3", ...)."""
    tw = load_preset(path)
    if tw is None:
        raise FileNotFoundError(f"no calibrated preset: {path or PRESET_JSON} is missing; run scripts/calibrate.py")
    return [f"{role}.{k}={v!r}" for role, vals in sorted(tw["values"].items()) for k, v in sorted(vals.items())]


def formulation(path: Path | None = None) -> str:
    tw = load_preset(path)
    return tw["formulation"] if tw else "ode"


def twin_case(cid="twin", law="ABS", task="circle", radius=0.15, frequency=0.1, load=100, path=None):
    """The README loop (ABS, circle r = 0.15 m, f = 0.1 Hz, 100 g) as the calibrated robot, as a case
    of fivebar.cases (None without a committed calibration)."""
    if load_preset(path) is None:
        return None
    if task == "setpoint":
        return C.case(cid, law, task, load=load, settings=dict(C.SET_POINT_EXP, switch_time=C.SWITCH),
                      duration=2 * C.SWITCH, formulation=formulation(path), param=preset_param_args(path),
                      kind="setpoint")
    return C.case(cid, law, task, radius, frequency, load, settings=C.TRACKING_EXP, formulation=formulation(path),
                  param=preset_param_args(path))
